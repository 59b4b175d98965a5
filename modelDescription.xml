<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="trms" guid="{5a7d2e91-c4b3-4f6a-8e2d-0b1c9f3a7e45}"
  description="Twin Rotor MIMO System: Euler-Lagrange model, eqs. (3), (26)-(31), with Tables 1 and 2 of the paper &quot;Complete dynamic model of the Twin Rotor MIMO System (TRMS) with experimental validation&quot;"
  author="trms developers" version="0.1.0" copyright="Copyright (c) trms developers" license="BSD-3-Clause"
  generationTool="trms" variableNamingConvention="flat" numberOfEventIndicators="0">
  <ModelExchange modelIdentifier="trms" canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true" providesDirectionalDerivative="true">
    <SourceFiles>
      <File name="trms_vars.c"/>
      <File name="trms_core.c"/>
      <File name="trms_jacobian.c"/>
      <File name="trms_solver.c"/>
      <File name="trms_model.c"/>
      <File name="trms_resources.c"/>
      <File name="fmi2Functions.c"/>
    </SourceFiles>
  </ModelExchange>
  <CoSimulation modelIdentifier="trms" canHandleVariableCommunicationStepSize="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true" providesDirectionalDerivative="true">
    <SourceFiles>
      <File name="trms_vars.c"/>
      <File name="trms_core.c"/>
      <File name="trms_jacobian.c"/>
      <File name="trms_solver.c"/>
      <File name="trms_model.c"/>
      <File name="trms_resources.c"/>
      <File name="fmi2Functions.c"/>
    </SourceFiles>
  </CoSimulation>
  <UnitDefinitions>
    <Unit name="1">
      <BaseUnit />
    </Unit>
    <Unit name="A">
      <BaseUnit A="1"/>
    </Unit>
    <Unit name="N.m">
      <BaseUnit kg="1" m="2" s="-2"/>
    </Unit>
    <Unit name="N.m.s/rad">
      <BaseUnit kg="1" m="2" s="-1" rad="-1"/>
    </Unit>
    <Unit name="N.m.s2/rad2">
      <BaseUnit kg="1" m="2" rad="-2"/>
    </Unit>
    <Unit name="N.m.s3/rad3">
      <BaseUnit kg="1" m="2" s="1" rad="-3"/>
    </Unit>
    <Unit name="N.m/A">
      <BaseUnit kg="1" m="2" s="-2" A="-1"/>
    </Unit>
    <Unit name="N.m/rad">
      <BaseUnit kg="1" m="2" s="-2" rad="-1"/>
    </Unit>
    <Unit name="N.m/rad3">
      <BaseUnit kg="1" m="2" s="-2" rad="-3"/>
    </Unit>
    <Unit name="N.s2/(m.rad)">
      <BaseUnit kg="1" rad="-1"/>
    </Unit>
    <Unit name="N.s2/rad2">
      <BaseUnit kg="1" m="1" rad="-2"/>
    </Unit>
    <Unit name="Ohm">
      <BaseUnit kg="1" m="2" s="-3" A="-2"/>
    </Unit>
    <Unit name="V">
      <BaseUnit kg="1" m="2" s="-3" A="-1"/>
    </Unit>
    <Unit name="V.s/rad">
      <BaseUnit kg="1" m="2" s="-2" A="-1" rad="-1"/>
    </Unit>
    <Unit name="kg.m2">
      <BaseUnit kg="1" m="2"/>
    </Unit>
    <Unit name="m">
      <BaseUnit m="1"/>
    </Unit>
    <Unit name="rad">
      <BaseUnit rad="1"/>
      <DisplayUnit name="deg" factor="57.29577951308232"/>
    </Unit>
    <Unit name="rad/s">
      <BaseUnit s="-1" rad="1"/>
      <DisplayUnit name="deg/s" factor="57.29577951308232"/>
      <DisplayUnit name="rpm" factor="9.549296585513721"/>
    </Unit>
    <Unit name="rad/s2">
      <BaseUnit s="-2" rad="1"/>
      <DisplayUnit name="deg/s2" factor="57.29577951308232"/>
    </Unit>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
    <Unit name="s/rad">
      <BaseUnit s="1" rad="-1"/>
    </Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logEvents" description="Lifecycle and state-machine events"/>
    <Category name="logStatusWarning" description="Warnings"/>
    <Category name="logStatusDiscard" description="Discarded steps: a communication step the solver could not complete, why, and the last successful time"/>
    <Category name="logStatusError" description="Errors: illegal calls, rejected values and FMU states"/>
    <Category name="logSolver" description="Solver statistics per communication step (off unless named in fmi2SetDebugLogging)"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="120" tolerance="1e-08" stepSize="0.01"/>
  <ModelVariables>
    <!-- index 1 -->
    <ScalarVariable name="u_m" valueReference="0" causality="input" variability="continuous"
      description="Main motor control signal u_m (motor voltage v = k_um*u), clipped to [-u_max, u_max]">
      <Real unit="V" start="0.0"/>
    </ScalarVariable>
    <!-- index 2 -->
    <ScalarVariable name="u_t" valueReference="1" causality="input" variability="continuous"
      description="Tail motor control signal u_t (motor voltage v = k_ut*u), clipped to [-u_max, u_max]">
      <Real unit="V" start="0.0"/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="psi" valueReference="2" causality="output" variability="continuous"
      description="Pitch angle psi, positive nose up, 0 = horizontal">
      <Real unit="rad" displayUnit="deg"/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="phi" valueReference="3" causality="output" variability="continuous"
      description="Yaw angle phi (model sign convention)">
      <Real unit="rad" displayUnit="deg"/>
    </ScalarVariable>
    <!-- index 5 -->
    <ScalarVariable name="psi_dot" valueReference="4" causality="output" variability="continuous"
      description="Pitch rate">
      <Real unit="rad/s" displayUnit="deg/s" derivative="3"/>
    </ScalarVariable>
    <!-- index 6 -->
    <ScalarVariable name="phi_dot" valueReference="5" causality="output" variability="continuous"
      description="Yaw rate">
      <Real unit="rad/s" displayUnit="deg/s" derivative="4"/>
    </ScalarVariable>
    <!-- index 7 -->
    <ScalarVariable name="omega_m" valueReference="6" causality="output" variability="continuous"
      description="Main rotor speed omega_m = d(rho_m)/dt">
      <Real unit="rad/s" displayUnit="rpm"/>
    </ScalarVariable>
    <!-- index 8 -->
    <ScalarVariable name="omega_t" valueReference="7" causality="output" variability="continuous"
      description="Tail rotor speed omega_t = d(rho_t)/dt">
      <Real unit="rad/s" displayUnit="rpm"/>
    </ScalarVariable>
    <!-- index 9 -->
    <ScalarVariable name="i_m" valueReference="8" causality="output" variability="continuous"
      description="Main motor current, eq. (3)">
      <Real unit="A"/>
    </ScalarVariable>
    <!-- index 10 -->
    <ScalarVariable name="i_t" valueReference="9" causality="output" variability="continuous"
      description="Tail motor current, eq. (3)">
      <Real unit="A"/>
    </ScalarVariable>
    <!-- index 11 -->
    <ScalarVariable name="psi_start" valueReference="10" causality="parameter" variability="fixed" initial="exact"
      description="Initial pitch angle">
      <Real unit="rad" displayUnit="deg" min="-6.283185307179586" max="6.283185307179586" start="0.0"/>
      <Annotations><Tool name="trms"><Provenance source="design choice: horizontal"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 12 -->
    <ScalarVariable name="phi_start" valueReference="11" causality="parameter" variability="fixed" initial="exact"
      description="Initial yaw angle">
      <Real unit="rad" displayUnit="deg" min="-6.283185307179586" max="6.283185307179586" start="0.0"/>
      <Annotations><Tool name="trms"><Provenance source="design choice"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 13 -->
    <ScalarVariable name="psi_dot_start" valueReference="12" causality="parameter" variability="fixed" initial="exact"
      description="Initial pitch rate">
      <Real unit="rad/s" displayUnit="deg/s" start="0.0"/>
      <Annotations><Tool name="trms"><Provenance source="design choice"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 14 -->
    <ScalarVariable name="phi_dot_start" valueReference="13" causality="parameter" variability="fixed" initial="exact"
      description="Initial yaw rate">
      <Real unit="rad/s" displayUnit="deg/s" start="0.0"/>
      <Annotations><Tool name="trms"><Provenance source="design choice"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 15 -->
    <ScalarVariable name="omega_m_start" valueReference="14" causality="parameter" variability="fixed" initial="exact"
      description="Initial main rotor speed">
      <Real unit="rad/s" displayUnit="rpm" start="0.0"/>
      <Annotations><Tool name="trms"><Provenance source="design choice"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 16 -->
    <ScalarVariable name="omega_t_start" valueReference="15" causality="parameter" variability="fixed" initial="exact"
      description="Initial tail rotor speed">
      <Real unit="rad/s" displayUnit="rpm" start="0.0"/>
      <Annotations><Tool name="trms"><Provenance source="design choice"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 17 -->
    <ScalarVariable name="I_m1" valueReference="16" causality="parameter" variability="fixed" initial="exact"
      description="Main rotor moment of inertia about its spin axis">
      <Real unit="kg.m2" min="0" start="0.000172"/>
      <Annotations><Tool name="trms"><Provenance source="Table 2 tuned"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 18 -->
    <ScalarVariable name="I_t1" valueReference="17" causality="parameter" variability="fixed" initial="exact"
      description="Tail rotor moment of inertia about its spin axis">
      <Real unit="kg.m2" min="0" start="3.24e-05"/>
      <Annotations><Tool name="trms"><Provenance source="Table 2 tuned"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 19 -->
    <ScalarVariable name="I_psi" valueReference="18" causality="parameter" variability="fixed" initial="exact"
      description="Pitch moment of inertia, eq. (21h)">
      <Real unit="kg.m2" min="0" start="0.0656"/>
      <Annotations><Tool name="trms"><Provenance source="Table 2 tuned"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 20 -->
    <ScalarVariable name="I_phi" valueReference="19" causality="parameter" variability="fixed" initial="exact"
      description="Yaw moment of inertia, constant part, eq. (21f)">
      <Real unit="kg.m2" min="0" start="0.0113"/>
      <Annotations><Tool name="trms"><Provenance source="Table 2 tuned"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 21 -->
    <ScalarVariable name="I_c" valueReference="20" causality="parameter" variability="fixed" initial="exact"
      description="Yaw moment of inertia, cos^2(psi) part, eq. (21g)">
      <Real unit="kg.m2" start="0.0537"/>
      <Annotations><Tool name="trms"><Provenance source="Table 2 estimated"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 22 -->
    <ScalarVariable name="f_vpsi" valueReference="21" causality="parameter" variability="fixed" initial="exact"
      description="Pitch viscous friction coefficient">
      <Real unit="N.m.s/rad" min="0" start="0.0024"/>
      <Annotations><Tool name="trms"><Provenance source="Table 2 tuned"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 23 -->
    <ScalarVariable name="f_cpsi" valueReference="22" causality="parameter" variability="fixed" initial="exact"
      description="Pitch Coulomb friction torque">
      <Real unit="N.m" min="0" start="0.000569"/>
      <Annotations><Tool name="trms"><Provenance source="Table 2 tuned"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 24 -->
    <ScalarVariable name="f_vphi" valueReference="23" causality="parameter" variability="fixed" initial="exact"
      description="Yaw viscous friction coefficient">
      <Real unit="N.m.s/rad" min="0" start="0.03"/>
      <Annotations><Tool name="trms"><Provenance source="Table 2 tuned"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 25 -->
    <ScalarVariable name="f_cphi" valueReference="24" causality="parameter" variability="fixed" initial="exact"
      description="Yaw Coulomb friction torque">
      <Real unit="N.m" min="0" start="0.0003"/>
      <Annotations><Tool name="trms"><Provenance source="Table 2 tuned"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 26 -->
    <ScalarVariable name="f_vm" valueReference="25" causality="parameter" variability="fixed" initial="exact"
      description="Main rotor viscous friction coefficient">
      <Real unit="N.m.s/rad" min="0" start="3.89e-06"/>
      <Annotations><Tool name="trms"><Provenance source="Table 2 tuned"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 27 -->
    <ScalarVariable name="f_vt" valueReference="26" causality="parameter" variability="fixed" initial="exact"
      description="Tail rotor viscous friction coefficient">
      <Real unit="N.m.s/rad" min="0" start="3.43e-06"/>
      <Annotations><Tool name="trms"><Provenance source="Table 2 tuned"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 28 -->
    <ScalarVariable name="C_Tm_pos" valueReference="27" causality="parameter" variability="fixed" initial="exact"
      description="Main rotor thrust coefficient, omega_m &gt;= 0">
      <Real unit="N.s2/rad2" min="0" start="1.53e-05"/>
      <Annotations><Tool name="trms"><Provenance source="Table 2 estimated"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 29 -->
    <ScalarVariable name="C_Tm_neg" valueReference="28" causality="parameter" variability="fixed" initial="exact"
      description="Main rotor thrust coefficient, omega_m &lt; 0">
      <Real unit="N.s2/rad2" min="0" start="8.8e-06"/>
      <Annotations><Tool name="trms"><Provenance source="Table 2 estimated"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 30 -->
    <ScalarVariable name="C_Rm_pos" valueReference="29" causality="parameter" variability="fixed" initial="exact"
      description="Main rotor reaction torque coefficient on yaw, omega_m &gt;= 0">
      <Real unit="N.m.s2/rad2" min="0" start="4.9e-07"/>
      <Annotations><Tool name="trms"><Provenance source="Table 2 estimated"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 31 -->
    <ScalarVariable name="C_Rm_neg" valueReference="30" causality="parameter" variability="fixed" initial="exact"
      description="Main rotor reaction torque coefficient on yaw, omega_m &lt; 0">
      <Real unit="N.m.s2/rad2" min="0" start="4.1e-07"/>
      <Annotations><Tool name="trms"><Provenance source="Table 2 estimated"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 32 -->
    <ScalarVariable name="C_Qm_pos" valueReference="31" causality="parameter" variability="fixed" initial="exact"
      description="Main rotor aerodynamic drag torque coefficient, omega_m &gt;= 0">
      <Real unit="N.m.s2/rad2" min="0" start="4.9e-07"/>
      <Annotations><Tool name="trms"><Provenance source="Table 2 estimated"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 33 -->
    <ScalarVariable name="C_Qm_neg" valueReference="32" causality="parameter" variability="fixed" initial="exact"
      description="Main rotor aerodynamic drag torque coefficient, omega_m &lt; 0">
      <Real unit="N.m.s2/rad2" min="0" start="4.1e-07"/>
      <Annotations><Tool name="trms"><Provenance source="Table 2 estimated"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 34 -->
    <ScalarVariable name="C_Tt_pos" valueReference="33" causality="parameter" variability="fixed" initial="exact"
      description="Tail rotor thrust coefficient, omega_t &gt;= 0">
      <Real unit="N.s2/rad2" min="0" start="3.25e-06"/>
      <Annotations><Tool name="trms"><Provenance source="Table 2 estimated"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 35 -->
    <ScalarVariable name="C_Tt_neg" valueReference="34" causality="parameter" variability="fixed" initial="exact"
      description="Tail rotor thrust coefficient, omega_t &lt; 0">
      <Real unit="N.s2/rad2" min="0" start="1.72e-06"/>
      <Annotations><Tool name="trms"><Provenance source="Table 2 estimated"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 36 -->
    <ScalarVariable name="C_Rt" valueReference="35" causality="parameter" variability="fixed" initial="exact"
      description="Tail rotor reaction torque coefficient on pitch">
      <Real unit="N.m.s2/rad2" min="0" start="9.7e-08"/>
      <Annotations><Tool name="trms"><Provenance source="Table 2 estimated"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 37 -->
    <ScalarVariable name="C_Qt" valueReference="36" causality="parameter" variability="fixed" initial="exact"
      description="Tail rotor aerodynamic drag torque coefficient">
      <Real unit="N.m.s2/rad2" min="0" start="9.7e-08"/>
      <Annotations><Tool name="trms"><Provenance source="Table 2 estimated"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 38 -->
    <ScalarVariable name="C_c" valueReference="37" causality="parameter" variability="fixed" initial="exact"
      description="Flat-cable spring constant on yaw">
      <Real unit="N.m/rad" min="0" start="0.016"/>
      <Annotations><Tool name="trms"><Provenance source="Table 2 estimated (section 3.3 cable experiment)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 39 -->
    <ScalarVariable name="phi_0" valueReference="38" causality="parameter" variability="fixed" initial="exact"
      description="Cable rest yaw angle">
      <Real unit="rad" displayUnit="deg" min="-6.283185307179586" max="6.283185307179586" start="-0.4602"/>
      <Annotations><Tool name="trms"><Provenance source="Table 2 estimated (section 3.3)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 40 -->
    <ScalarVariable name="G_c" valueReference="39" causality="parameter" variability="fixed" initial="exact"
      description="Gravity torque coefficient M_a*g*z_Ga, eq. (21b)">
      <Real unit="N.m" start="-0.275"/>
      <Annotations><Tool name="trms"><Provenance source="Table 2 tuned (section 3.5, from psi_0 = -0.5093 rad)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 41 -->
    <ScalarVariable name="G_s" valueReference="40" causality="parameter" variability="fixed" initial="exact"
      description="Gravity torque coefficient M_a*g*y_Ga, eq. (21c)">
      <Real unit="N.m" start="0.1536"/>
      <Annotations><Tool name="trms"><Provenance source="Table 2 estimated"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 42 -->
    <ScalarVariable name="H_c" valueReference="41" causality="parameter" variability="fixed" initial="exact"
      description="Pitch-yaw coupling inertia M_b*h*z_Gb, eq. (21d)">
      <Real unit="kg.m2" start="-0.0012"/>
      <Annotations><Tool name="trms"><Provenance source="Table 2 estimated"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 43 -->
    <ScalarVariable name="H_s" valueReference="42" causality="parameter" variability="fixed" initial="exact"
      description="Pitch-yaw coupling inertia M_b*h*y_Gb, eq. (21e)">
      <Real unit="kg.m2" start="0.0012"/>
      <Annotations><Tool name="trms"><Provenance source="Table 2 estimated"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 44 -->
    <ScalarVariable name="l_m" valueReference="43" causality="parameter" variability="fixed" initial="exact"
      description="Main beam length (pivot to main rotor)">
      <Real unit="m" min="0" start="0.246"/>
      <Annotations><Tool name="trms"><Provenance source="Table 1"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 45 -->
    <ScalarVariable name="l_t" valueReference="44" causality="parameter" variability="fixed" initial="exact"
      description="Tail beam length (pivot to tail rotor)">
      <Real unit="m" min="0" start="0.282"/>
      <Annotations><Tool name="trms"><Provenance source="Table 1"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 46 -->
    <ScalarVariable name="R_m" valueReference="45" causality="parameter" variability="fixed" initial="exact"
      description="Main motor armature resistance">
      <Real unit="Ohm" min="0" start="8.0"/>
      <Annotations><Tool name="trms"><Provenance source="Table 1"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 47 -->
    <ScalarVariable name="R_t" valueReference="46" causality="parameter" variability="fixed" initial="exact"
      description="Tail motor armature resistance">
      <Real unit="Ohm" min="0" start="8.0"/>
      <Annotations><Tool name="trms"><Provenance source="Table 1"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 48 -->
    <ScalarVariable name="k_vm" valueReference="47" causality="parameter" variability="fixed" initial="exact"
      description="Main motor back-EMF constant">
      <Real unit="V.s/rad" min="0" start="0.0202"/>
      <Annotations><Tool name="trms"><Provenance source="Table 1"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 49 -->
    <ScalarVariable name="k_vt" valueReference="48" causality="parameter" variability="fixed" initial="exact"
      description="Tail motor back-EMF constant">
      <Real unit="V.s/rad" min="0" start="0.0202"/>
      <Annotations><Tool name="trms"><Provenance source="Table 1"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 50 -->
    <ScalarVariable name="k_tm" valueReference="49" causality="parameter" variability="fixed" initial="exact"
      description="Main motor torque constant">
      <Real unit="N.m/A" min="0" start="0.0202"/>
      <Annotations><Tool name="trms"><Provenance source="Table 1"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 51 -->
    <ScalarVariable name="k_tt" valueReference="50" causality="parameter" variability="fixed" initial="exact"
      description="Tail motor torque constant">
      <Real unit="N.m/A" min="0" start="0.0202"/>
      <Annotations><Tool name="trms"><Provenance source="Table 1"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 52 -->
    <ScalarVariable name="k_um" valueReference="51" causality="parameter" variability="fixed" initial="exact"
      description="Main drive gain from control signal to motor voltage">
      <Real unit="1" start="8.5"/>
      <Annotations><Tool name="trms"><Provenance source="Table 1"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 53 -->
    <ScalarVariable name="k_ut" valueReference="52" causality="parameter" variability="fixed" initial="exact"
      description="Tail drive gain from control signal to motor voltage">
      <Real unit="1" start="6.5"/>
      <Annotations><Tool name="trms"><Provenance source="Table 1"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 54 -->
    <ScalarVariable name="u_max" valueReference="53" causality="parameter" variability="fixed" initial="exact"
      description="Control signal limit; inputs are clipped to [-u_max, u_max]">
      <Real unit="V" min="0" start="2.5"/>
      <Annotations><Tool name="trms"><Provenance source="rig control range"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 55 -->
    <ScalarVariable name="v_c" valueReference="54" causality="parameter" variability="fixed" initial="exact"
      description="Velocity scale of the smoothed Coulomb friction of pitch and yaw f_c*tanh(q_dot/v_c)">
      <Real unit="rad/s" min="0" start="0.001"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (friction treatment)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 56 -->
    <ScalarVariable name="rel_tol" valueReference="55" causality="parameter" variability="fixed" initial="exact"
      description="Relative tolerance of the adaptive Dormand-Prince 5(4) solver">
      <Real unit="1" min="0" max="1" start="1e-08"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (solver)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 57 -->
    <ScalarVariable name="abs_tol" valueReference="56" causality="parameter" variability="fixed" initial="exact"
      description="Absolute tolerance of the adaptive Dormand-Prince 5(4) solver">
      <Real unit="1" min="0" start="1e-10"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (solver)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 58 -->
    <ScalarVariable name="h_fixed" valueReference="57" causality="parameter" variability="fixed" initial="exact"
      description="Largest sub-step of the fixed-step RK4 solver (solver = 1)">
      <Real unit="s" min="0" start="0.001"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (solver)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 59 -->
    <ScalarVariable name="solver" valueReference="58" causality="parameter" variability="fixed" initial="exact"
      description="0 = adaptive Dormand-Prince 5(4), 1 = fixed-step RK4">
      <Integer min="0" max="1" start="0"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (solver)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 60 -->
    <ScalarVariable name="max_steps" valueReference="59" causality="parameter" variability="fixed" initial="exact"
      description="Most solver steps allowed in one communication step">
      <Integer min="1" start="100000"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (solver)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 61 -->
    <ScalarVariable name="full_rotor_dynamics" valueReference="60" causality="parameter" variability="fixed" initial="exact"
      description="Use the full rotor equations (28)-(29) instead of (30)-(31)">
      <Boolean start="false"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (paper default: off)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 62 -->
    <ScalarVariable name="T_d" valueReference="61" causality="parameter" variability="fixed" initial="exact"
      description="Input delay (effect input_delay): transport delay of both motor commands u_m, u_t; 0 = off">
      <Real unit="s" min="0" start="0.0"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (effect catalog, off by default)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 63 -->
    <ScalarVariable name="n_delay_max" valueReference="62" causality="parameter" variability="fixed" initial="exact"
      description="Input delay: capacity of the input history, the most held input samples within T_d (needs T_d/communication step + 2)">
      <Integer min="1" max="1000000" start="1000"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (effect catalog, off by default)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 64 -->
    <ScalarVariable name="u_dz_m" valueReference="63" causality="parameter" variability="fixed" initial="exact"
      description="Input dead zone (effect input_deadzone) of the main motor command, applied after the clip to u_max; 0 = off">
      <Real unit="V" min="0" start="0.0"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (effect catalog, off by default)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 65 -->
    <ScalarVariable name="u_dz_t" valueReference="64" causality="parameter" variability="fixed" initial="exact"
      description="Input dead zone (effect input_deadzone) of the tail motor command, applied after the clip to u_max; 0 = off">
      <Real unit="V" min="0" start="0.0"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (effect catalog, off by default)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 66 -->
    <ScalarVariable name="u_sat_m" valueReference="65" causality="parameter" variability="fixed" initial="exact"
      description="Input saturation (effect input_saturation) of the main motor command after the dead zone, abs(u) &lt;= u_sat_m; 0 = off">
      <Real unit="V" min="0" start="0.0"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (effect catalog, off by default)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 67 -->
    <ScalarVariable name="u_sat_t" valueReference="66" causality="parameter" variability="fixed" initial="exact"
      description="Input saturation (effect input_saturation) of the tail motor command after the dead zone, abs(u) &lt;= u_sat_t; 0 = off">
      <Real unit="V" min="0" start="0.0"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (effect catalog, off by default)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 68 -->
    <ScalarVariable name="psi_offset" valueReference="67" causality="parameter" variability="fixed" initial="exact"
      description="Sensor offset (effect sensor_offset): output psi = pitch state + psi_offset">
      <Real unit="rad" displayUnit="deg" min="-6.283185307179586" max="6.283185307179586" start="0.0"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (effect catalog, off by default)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 69 -->
    <ScalarVariable name="phi_offset" valueReference="68" causality="parameter" variability="fixed" initial="exact"
      description="Sensor offset (effect sensor_offset): output phi = yaw state + phi_offset">
      <Real unit="rad" displayUnit="deg" min="-6.283185307179586" max="6.283185307179586" start="0.0"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (effect catalog, off by default)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 70 -->
    <ScalarVariable name="c_dpsi" valueReference="69" causality="parameter" variability="fixed" initial="exact"
      description="Pitch quadratic drag (effect pitch_quadratic_drag): torque -c_dpsi*psi_dot*abs(psi_dot)">
      <Real unit="N.m.s2/rad2" min="0" start="0.0"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (effect catalog, off by default)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 71 -->
    <ScalarVariable name="c_dphi" valueReference="70" causality="parameter" variability="fixed" initial="exact"
      description="Yaw quadratic drag (effect yaw_quadratic_drag): torque -c_dphi*phi_dot*abs(phi_dot)">
      <Real unit="N.m.s2/rad2" min="0" start="0.0"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (effect catalog, off by default)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 72 -->
    <ScalarVariable name="C_c3" valueReference="71" causality="parameter" variability="fixed" initial="exact"
      description="Cable cubic stiffness (effect cable_cubic_stiffness): yaw torque -C_c3*(phi - phi_0)^3">
      <Real unit="N.m/rad3" min="0" start="0.0"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (effect catalog, off by default)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 73 -->
    <ScalarVariable name="k_inm" valueReference="72" causality="parameter" variability="fixed" initial="exact"
      description="Main rotor inflow thrust loss (effect rotor_inflow_thrust_loss): T_m = C_Tm*omega_m*abs(omega_m) - k_inm*abs(omega_m)*l_m*psi_dot">
      <Real unit="N.s2/(m.rad)" min="0" start="0.0"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (effect catalog, off by default)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 74 -->
    <ScalarVariable name="k_int" valueReference="73" causality="parameter" variability="fixed" initial="exact"
      description="Tail rotor inflow thrust loss (effect rotor_inflow_thrust_loss): T_t = C_Tt*omega_t*abs(omega_t) - k_int*abs(omega_t)*l_t*phi_dot*cos(psi)">
      <Real unit="N.s2/(m.rad)" min="0" start="0.0"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (effect catalog, off by default)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 75 -->
    <ScalarVariable name="f_cm" valueReference="74" causality="parameter" variability="fixed" initial="exact"
      description="Main rotor Coulomb friction (effect rotor_coulomb_friction): torque -f_cm*tanh(omega_m/v_cr)">
      <Real unit="N.m" min="0" start="0.0"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (effect catalog, off by default)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 76 -->
    <ScalarVariable name="f_ct" valueReference="75" causality="parameter" variability="fixed" initial="exact"
      description="Tail rotor Coulomb friction (effect rotor_coulomb_friction): torque -f_ct*tanh(omega_t/v_cr)">
      <Real unit="N.m" min="0" start="0.0"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (effect catalog, off by default)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 77 -->
    <ScalarVariable name="f_spsi" valueReference="76" causality="parameter" variability="fixed" initial="exact"
      description="Pitch static friction (effect stribeck_friction): peak (f_spsi - f_cpsi)*exp(-(psi_dot/v_spsi)^2) over the Coulomb level; 0 = off, else &gt;= f_cpsi">
      <Real unit="N.m" min="0" start="0.0"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (effect catalog, off by default)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 78 -->
    <ScalarVariable name="v_spsi" valueReference="77" causality="parameter" variability="fixed" initial="exact"
      description="Pitch Stribeck velocity (effect stribeck_friction): the static peak fades over |psi_dot| ~ v_spsi">
      <Real unit="rad/s" min="0" start="0.05"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (effect catalog, off by default)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 79 -->
    <ScalarVariable name="f_sphi" valueReference="78" causality="parameter" variability="fixed" initial="exact"
      description="Yaw static friction (effect stribeck_friction): peak (f_sphi - f_cphi)*exp(-(phi_dot/v_sphi)^2) over the Coulomb level; 0 = off, else &gt;= f_cphi">
      <Real unit="N.m" min="0" start="0.0"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (effect catalog, off by default)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 80 -->
    <ScalarVariable name="v_sphi" valueReference="79" causality="parameter" variability="fixed" initial="exact"
      description="Yaw Stribeck velocity (effect stribeck_friction): the static peak fades over |phi_dot| ~ v_sphi">
      <Real unit="rad/s" min="0" start="0.05"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (effect catalog, off by default)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 81 -->
    <ScalarVariable name="g_psi_psi" valueReference="80" causality="parameter" variability="fixed" initial="exact"
      description="Generic pitch torque (effect generic_term): coefficient of psi (linear stiffness)">
      <Real unit="N.m/rad" start="0.0"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (effect catalog, off by default)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 82 -->
    <ScalarVariable name="g_psi_sinpsi" valueReference="81" causality="parameter" variability="fixed" initial="exact"
      description="Generic pitch torque (effect generic_term): coefficient of sin(psi) (gravity, centre-of-mass height)">
      <Real unit="N.m" start="0.0"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (effect catalog, off by default)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 83 -->
    <ScalarVariable name="g_psi_cospsi" valueReference="82" causality="parameter" variability="fixed" initial="exact"
      description="Generic pitch torque (effect generic_term): coefficient of cos(psi) (gravity, centre-of-mass offset along the beam)">
      <Real unit="N.m" start="0.0"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (effect catalog, off by default)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 84 -->
    <ScalarVariable name="g_psi_psidot" valueReference="83" causality="parameter" variability="fixed" initial="exact"
      description="Generic pitch torque (effect generic_term): coefficient of psi_dot (viscous)">
      <Real unit="N.m.s/rad" start="0.0"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (effect catalog, off by default)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 85 -->
    <ScalarVariable name="g_psi_psidot3" valueReference="84" causality="parameter" variability="fixed" initial="exact"
      description="Generic pitch torque (effect generic_term): coefficient of psi_dot^3 (cubic damping)">
      <Real unit="N.m.s3/rad3" start="0.0"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (effect catalog, off by default)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 86 -->
    <ScalarVariable name="g_psi_phi" valueReference="85" causality="parameter" variability="fixed" initial="exact"
      description="Generic pitch torque (effect generic_term): coefficient of phi (cable twist coupling into pitch)">
      <Real unit="N.m/rad" start="0.0"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (effect catalog, off by default)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 87 -->
    <ScalarVariable name="g_phi_phi" valueReference="86" causality="parameter" variability="fixed" initial="exact"
      description="Generic yaw torque (effect generic_term): coefficient of phi (linear stiffness)">
      <Real unit="N.m/rad" start="0.0"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (effect catalog, off by default)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 88 -->
    <ScalarVariable name="g_phi_sinphi" valueReference="87" causality="parameter" variability="fixed" initial="exact"
      description="Generic yaw torque (effect generic_term): coefficient of sin(phi) (gravity of a tilted base)">
      <Real unit="N.m" start="0.0"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (effect catalog, off by default)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 89 -->
    <ScalarVariable name="g_phi_cosphi" valueReference="88" causality="parameter" variability="fixed" initial="exact"
      description="Generic yaw torque (effect generic_term): coefficient of cos(phi) (gravity of a tilted base)">
      <Real unit="N.m" start="0.0"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (effect catalog, off by default)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 90 -->
    <ScalarVariable name="g_phi_phidot" valueReference="89" causality="parameter" variability="fixed" initial="exact"
      description="Generic yaw torque (effect generic_term): coefficient of phi_dot (viscous)">
      <Real unit="N.m.s/rad" start="0.0"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (effect catalog, off by default)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 91 -->
    <ScalarVariable name="g_phi_phidot3" valueReference="90" causality="parameter" variability="fixed" initial="exact"
      description="Generic yaw torque (effect generic_term): coefficient of phi_dot^3 (cubic damping)">
      <Real unit="N.m.s3/rad3" start="0.0"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (effect catalog, off by default)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 92 -->
    <ScalarVariable name="g_phi_psi" valueReference="91" causality="parameter" variability="fixed" initial="exact"
      description="Generic yaw torque (effect generic_term): coefficient of psi (cable coupling of pitch into yaw)">
      <Real unit="N.m/rad" start="0.0"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (effect catalog, off by default)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 93 -->
    <ScalarVariable name="lock_psi" valueReference="92" causality="parameter" variability="fixed" initial="exact"
      description="Pitch axis held by a clamp: psi stays at psi_start, psi_dot at 0 (1-DOF yaw experiments)">
      <Boolean start="false"/>
      <Annotations><Tool name="trms"><Provenance source="experiment configuration (off: both axes free)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 94 -->
    <ScalarVariable name="lock_phi" valueReference="93" causality="parameter" variability="fixed" initial="exact"
      description="Yaw axis held by a clamp: phi stays at phi_start, phi_dot at 0 (1-DOF pitch experiments, section 3.5)">
      <Boolean start="false"/>
      <Annotations><Tool name="trms"><Provenance source="experiment configuration (off: both axes free)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 95 -->
    <ScalarVariable name="C_psi3" valueReference="94" causality="parameter" variability="fixed" initial="exact"
      description="Pitch cubic stiffness (effect pitch_cubic_stiffness): pitch torque -C_psi3*(psi - psi_g)^3 about the gravity rest angle psi_g = atan2(-G_s, -G_c); negative = softening, as the measured TRAS pitch free response shows">
      <Real unit="N.m/rad3" start="0.0"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (effect catalog, off by default)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 96 -->
    <ScalarVariable name="psi_min" valueReference="95" causality="parameter" variability="fixed" initial="exact"
      description="Lower pitch end stop (effect end_stop): contact below psi_min, active when k_stop_psi &gt; 0">
      <Real unit="rad" displayUnit="deg" min="-6.283185307179586" max="6.283185307179586" start="-1.2217304763960306"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (effect catalog, off by default)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 97 -->
    <ScalarVariable name="psi_max" valueReference="96" causality="parameter" variability="fixed" initial="exact"
      description="Upper pitch end stop (effect end_stop): contact above psi_max, active when k_stop_psi &gt; 0">
      <Real unit="rad" displayUnit="deg" min="-6.283185307179586" max="6.283185307179586" start="1.2217304763960306"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (effect catalog, off by default)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 98 -->
    <ScalarVariable name="k_stop_psi" valueReference="97" causality="parameter" variability="fixed" initial="exact"
      description="Pitch end-stop stiffness (effect end_stop): torque -k_stop_psi*d*max(0, 1 + c_stop*d_dot) at a penetration d past psi_min or psi_max; 0 = no pitch stops">
      <Real unit="N.m/rad" min="0" start="0.0"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (effect catalog, off by default)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 99 -->
    <ScalarVariable name="phi_min" valueReference="98" causality="parameter" variability="fixed" initial="exact"
      description="Lower yaw end stop (effect end_stop): contact below phi_min, active when k_stop_phi &gt; 0">
      <Real unit="rad" displayUnit="deg" min="-6.283185307179586" max="6.283185307179586" start="-2.9670597283903604"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (effect catalog, off by default)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 100 -->
    <ScalarVariable name="phi_max" valueReference="99" causality="parameter" variability="fixed" initial="exact"
      description="Upper yaw end stop (effect end_stop): contact above phi_max, active when k_stop_phi &gt; 0">
      <Real unit="rad" displayUnit="deg" min="-6.283185307179586" max="6.283185307179586" start="2.9670597283903604"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (effect catalog, off by default)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 101 -->
    <ScalarVariable name="k_stop_phi" valueReference="100" causality="parameter" variability="fixed" initial="exact"
      description="Yaw end-stop stiffness (effect end_stop): torque -k_stop_phi*d*max(0, 1 + c_stop*d_dot) at a penetration d past phi_min or phi_max; 0 = no yaw stops (a multi-turn yaw)">
      <Real unit="N.m/rad" min="0" start="0.0"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (effect catalog, off by default)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 102 -->
    <ScalarVariable name="c_stop" valueReference="101" causality="parameter" variability="fixed" initial="exact"
      description="End-stop damping (effect end_stop, Hunt-Crossley): the contact torque k*d scales by 1 + c_stop*d_dot while the stop is compressed at the rate d_dot, so it starts from zero and dissipates more at faster impacts">
      <Real unit="s/rad" min="0" start="1.0"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (effect catalog, off by default)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 103 -->
    <ScalarVariable name="v_cr" valueReference="102" causality="parameter" variability="fixed" initial="exact"
      description="Velocity scale of the rotors' smoothed Coulomb friction f_c*tanh(omega/v_cr) (effect rotor_coulomb_friction)">
      <Real unit="rad/s" min="0" start="1.0"/>
      <Annotations><Tool name="trms"><Provenance source="design choice (friction treatment)"/></Tool></Annotations>
    </ScalarVariable>
    <!-- index 104 -->
    <ScalarVariable name="psi_ddot" valueReference="103" causality="local" variability="continuous"
      description="Pitch acceleration d(psi_dot)/dt: eqs. (26)-(27) solved for psi''">
      <Real unit="rad/s2" displayUnit="deg/s2" derivative="5"/>
    </ScalarVariable>
    <!-- index 105 -->
    <ScalarVariable name="phi_ddot" valueReference="104" causality="local" variability="continuous"
      description="Yaw acceleration d(phi_dot)/dt: eqs. (26)-(27) solved for phi''">
      <Real unit="rad/s2" displayUnit="deg/s2" derivative="6"/>
    </ScalarVariable>
    <!-- index 106 -->
    <ScalarVariable name="omega_m_dot" valueReference="105" causality="local" variability="continuous"
      description="Main rotor acceleration d(omega_m)/dt: eq. (30), or (28) with full_rotor_dynamics">
      <Real unit="rad/s2" displayUnit="deg/s2" derivative="7"/>
    </ScalarVariable>
    <!-- index 107 -->
    <ScalarVariable name="omega_t_dot" valueReference="106" causality="local" variability="continuous"
      description="Tail rotor acceleration d(omega_t)/dt: eq. (31), or (29) with full_rotor_dynamics">
      <Real unit="rad/s2" displayUnit="deg/s2" derivative="8"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="3" dependencies="3" dependenciesKind="constant"/>
      <Unknown index="4" dependencies="4" dependenciesKind="constant"/>
      <Unknown index="5" dependencies="5" dependenciesKind="constant"/>
      <Unknown index="6" dependencies="6" dependenciesKind="constant"/>
      <Unknown index="7" dependencies="7" dependenciesKind="constant"/>
      <Unknown index="8" dependencies="8" dependenciesKind="constant"/>
      <Unknown index="9" dependencies="1 7" dependenciesKind="dependent fixed"/>
      <Unknown index="10" dependencies="2 8" dependenciesKind="dependent fixed"/>
    </Outputs>
    <Derivatives>
      <Unknown index="5" dependencies="5" dependenciesKind="constant"/>
      <Unknown index="6" dependencies="6" dependenciesKind="constant"/>
      <Unknown index="104" dependencies="1 2 3 4 5 6 7 8" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="105" dependencies="1 2 3 4 5 6 7 8" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="106" dependencies="1 2 3 4 5 6 7 8" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="107" dependencies="1 2 3 4 5 6 7 8" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="3"/>
      <Unknown index="4"/>
      <Unknown index="5"/>
      <Unknown index="6"/>
      <Unknown index="7"/>
      <Unknown index="8"/>
      <Unknown index="9"/>
      <Unknown index="10"/>
      <Unknown index="104"/>
      <Unknown index="105"/>
      <Unknown index="106"/>
      <Unknown index="107"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
