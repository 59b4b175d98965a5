/* Generated from modelDescription.xml by `python -m trms codegen`. Do not edit. */

#ifndef TRMS_VARS_H
#define TRMS_VARS_H

#include <stddef.h>

enum { TRMS_N_VARS = 95, TRMS_NU = 2, TRMS_NY = 8 };

/* Value references: the index of the variable in modelDescription.xml. */
typedef enum trms_vr {
    TRMS_VR_u_m = 0,
    TRMS_VR_u_t = 1,
    TRMS_VR_psi = 2,
    TRMS_VR_phi = 3,
    TRMS_VR_psi_dot = 4,
    TRMS_VR_phi_dot = 5,
    TRMS_VR_omega_m = 6,
    TRMS_VR_omega_t = 7,
    TRMS_VR_i_m = 8,
    TRMS_VR_i_t = 9,
    TRMS_VR_psi_start = 10,
    TRMS_VR_phi_start = 11,
    TRMS_VR_psi_dot_start = 12,
    TRMS_VR_phi_dot_start = 13,
    TRMS_VR_omega_m_start = 14,
    TRMS_VR_omega_t_start = 15,
    TRMS_VR_I_m1 = 16,
    TRMS_VR_I_t1 = 17,
    TRMS_VR_I_psi = 18,
    TRMS_VR_I_phi = 19,
    TRMS_VR_I_c = 20,
    TRMS_VR_f_vpsi = 21,
    TRMS_VR_f_cpsi = 22,
    TRMS_VR_f_vphi = 23,
    TRMS_VR_f_cphi = 24,
    TRMS_VR_f_vm = 25,
    TRMS_VR_f_vt = 26,
    TRMS_VR_C_Tm_pos = 27,
    TRMS_VR_C_Tm_neg = 28,
    TRMS_VR_C_Rm_pos = 29,
    TRMS_VR_C_Rm_neg = 30,
    TRMS_VR_C_Qm_pos = 31,
    TRMS_VR_C_Qm_neg = 32,
    TRMS_VR_C_Tt_pos = 33,
    TRMS_VR_C_Tt_neg = 34,
    TRMS_VR_C_Rt = 35,
    TRMS_VR_C_Qt = 36,
    TRMS_VR_C_c = 37,
    TRMS_VR_phi_0 = 38,
    TRMS_VR_G_c = 39,
    TRMS_VR_G_s = 40,
    TRMS_VR_H_c = 41,
    TRMS_VR_H_s = 42,
    TRMS_VR_l_m = 43,
    TRMS_VR_l_t = 44,
    TRMS_VR_R_m = 45,
    TRMS_VR_R_t = 46,
    TRMS_VR_k_vm = 47,
    TRMS_VR_k_vt = 48,
    TRMS_VR_k_tm = 49,
    TRMS_VR_k_tt = 50,
    TRMS_VR_k_um = 51,
    TRMS_VR_k_ut = 52,
    TRMS_VR_u_max = 53,
    TRMS_VR_v_c = 54,
    TRMS_VR_rel_tol = 55,
    TRMS_VR_abs_tol = 56,
    TRMS_VR_h_fixed = 57,
    TRMS_VR_solver = 58,
    TRMS_VR_max_steps = 59,
    TRMS_VR_full_rotor_dynamics = 60,
    TRMS_VR_T_d = 61,
    TRMS_VR_n_delay_max = 62,
    TRMS_VR_u_dz_m = 63,
    TRMS_VR_u_dz_t = 64,
    TRMS_VR_u_sat_m = 65,
    TRMS_VR_u_sat_t = 66,
    TRMS_VR_psi_offset = 67,
    TRMS_VR_phi_offset = 68,
    TRMS_VR_c_dpsi = 69,
    TRMS_VR_c_dphi = 70,
    TRMS_VR_C_c3 = 71,
    TRMS_VR_k_inm = 72,
    TRMS_VR_k_int = 73,
    TRMS_VR_f_cm = 74,
    TRMS_VR_f_ct = 75,
    TRMS_VR_f_spsi = 76,
    TRMS_VR_v_spsi = 77,
    TRMS_VR_f_sphi = 78,
    TRMS_VR_v_sphi = 79,
    TRMS_VR_g_psi_psi = 80,
    TRMS_VR_g_psi_sinpsi = 81,
    TRMS_VR_g_psi_cospsi = 82,
    TRMS_VR_g_psi_psidot = 83,
    TRMS_VR_g_psi_psidot3 = 84,
    TRMS_VR_g_psi_phi = 85,
    TRMS_VR_g_phi_phi = 86,
    TRMS_VR_g_phi_sinphi = 87,
    TRMS_VR_g_phi_cosphi = 88,
    TRMS_VR_g_phi_phidot = 89,
    TRMS_VR_g_phi_phidot3 = 90,
    TRMS_VR_g_phi_psi = 91,
    TRMS_VR_lock_psi = 92,
    TRMS_VR_lock_phi = 93,
    TRMS_VR_C_psi3 = 94,
} trms_vr;

/* Positions in the input vector u[] and the output vector y[]. */
enum {
    TRMS_U_u_m = 0,
    TRMS_U_u_t = 1,
    TRMS_Y_psi = 0,
    TRMS_Y_phi = 1,
    TRMS_Y_psi_dot = 2,
    TRMS_Y_phi_dot = 3,
    TRMS_Y_omega_m = 4,
    TRMS_Y_omega_t = 5,
    TRMS_Y_i_m = 6,
    TRMS_Y_i_t = 7,
};

/* Every parameter of the FMU; defaults in trms_default_params(). */
typedef struct trms_params {
    double psi_start; /* Initial pitch angle [rad] (design choice: horizontal) */
    double phi_start; /* Initial yaw angle [rad] (design choice) */
    double psi_dot_start; /* Initial pitch rate [rad/s] (design choice) */
    double phi_dot_start; /* Initial yaw rate [rad/s] (design choice) */
    double omega_m_start; /* Initial main rotor speed [rad/s] (design choice) */
    double omega_t_start; /* Initial tail rotor speed [rad/s] (design choice) */
    double I_m1; /* Main rotor moment of inertia about its spin axis [kg.m2] (Table 2 tuned) */
    double I_t1; /* Tail rotor moment of inertia about its spin axis [kg.m2] (Table 2 tuned) */
    double I_psi; /* Pitch moment of inertia, eq. (21h) [kg.m2] (Table 2 tuned) */
    double I_phi; /* Yaw moment of inertia, constant part, eq. (21f) [kg.m2] (Table 2 tuned) */
    double I_c; /* Yaw moment of inertia, cos^2(psi) part, eq. (21g) [kg.m2] (Table 2 estimated) */
    double f_vpsi; /* Pitch viscous friction coefficient [N.m.s/rad] (Table 2 tuned) */
    double f_cpsi; /* Pitch Coulomb friction torque [N.m] (Table 2 tuned) */
    double f_vphi; /* Yaw viscous friction coefficient [N.m.s/rad] (Table 2 tuned) */
    double f_cphi; /* Yaw Coulomb friction torque [N.m] (Table 2 tuned) */
    double f_vm; /* Main rotor viscous friction coefficient [N.m.s/rad] (Table 2 tuned) */
    double f_vt; /* Tail rotor viscous friction coefficient [N.m.s/rad] (Table 2 tuned) */
    double C_Tm_pos; /* Main rotor thrust coefficient, omega_m >= 0 [N.s2/rad2] (Table 2 estimated) */
    double C_Tm_neg; /* Main rotor thrust coefficient, omega_m < 0 [N.s2/rad2] (Table 2 estimated) */
    double C_Rm_pos; /* Main rotor reaction torque coefficient on yaw, omega_m >= 0 [N.m.s2/rad2] (Table 2 estimated) */
    double C_Rm_neg; /* Main rotor reaction torque coefficient on yaw, omega_m < 0 [N.m.s2/rad2] (Table 2 estimated) */
    double C_Qm_pos; /* Main rotor aerodynamic drag torque coefficient, omega_m >= 0 [N.m.s2/rad2] (Table 2 estimated) */
    double C_Qm_neg; /* Main rotor aerodynamic drag torque coefficient, omega_m < 0 [N.m.s2/rad2] (Table 2 estimated) */
    double C_Tt_pos; /* Tail rotor thrust coefficient, omega_t >= 0 [N.s2/rad2] (Table 2 estimated) */
    double C_Tt_neg; /* Tail rotor thrust coefficient, omega_t < 0 [N.s2/rad2] (Table 2 estimated) */
    double C_Rt; /* Tail rotor reaction torque coefficient on pitch [N.m.s2/rad2] (Table 2 estimated) */
    double C_Qt; /* Tail rotor aerodynamic drag torque coefficient [N.m.s2/rad2] (Table 2 estimated) */
    double C_c; /* Flat-cable spring constant on yaw [N.m/rad] (Table 2 estimated (section 3.3 cable experiment)) */
    double phi_0; /* Cable rest yaw angle [rad] (Table 2 estimated (section 3.3)) */
    double G_c; /* Gravity torque coefficient M_a*g*z_Ga, eq. (21b) [N.m] (Table 2 tuned (section 3.5, from psi_0 = -0.5093 rad)) */
    double G_s; /* Gravity torque coefficient M_a*g*y_Ga, eq. (21c) [N.m] (Table 2 estimated) */
    double H_c; /* Pitch-yaw coupling inertia M_b*h*z_Gb, eq. (21d) [kg.m2] (Table 2 estimated) */
    double H_s; /* Pitch-yaw coupling inertia M_b*h*y_Gb, eq. (21e) [kg.m2] (Table 2 estimated) */
    double l_m; /* Main beam length (pivot to main rotor) [m] (Table 1) */
    double l_t; /* Tail beam length (pivot to tail rotor) [m] (Table 1) */
    double R_m; /* Main motor armature resistance [Ohm] (Table 1) */
    double R_t; /* Tail motor armature resistance [Ohm] (Table 1) */
    double k_vm; /* Main motor back-EMF constant [V.s/rad] (Table 1) */
    double k_vt; /* Tail motor back-EMF constant [V.s/rad] (Table 1) */
    double k_tm; /* Main motor torque constant [N.m/A] (Table 1) */
    double k_tt; /* Tail motor torque constant [N.m/A] (Table 1) */
    double k_um; /* Main drive gain from control signal to motor voltage [1] (Table 1) */
    double k_ut; /* Tail drive gain from control signal to motor voltage [1] (Table 1) */
    double u_max; /* Control signal limit; inputs are clipped to [-u_max, u_max] [V] (rig control range) */
    double v_c; /* Velocity scale of the smoothed Coulomb friction f_c*tanh(q_dot/v_c) [rad/s] (design choice (friction treatment)) */
    double rel_tol; /* Relative tolerance of the adaptive Dormand-Prince 5(4) solver [1] (design choice (solver)) */
    double abs_tol; /* Absolute tolerance of the adaptive Dormand-Prince 5(4) solver [1] (design choice (solver)) */
    double h_fixed; /* Largest sub-step of the fixed-step RK4 solver (solver = 1) [s] (design choice (solver)) */
    int solver; /* 0 = adaptive Dormand-Prince 5(4), 1 = fixed-step RK4 (design choice (solver)) */
    int max_steps; /* Most solver steps allowed in one communication step (design choice (solver)) */
    int full_rotor_dynamics; /* Use the full rotor equations (28)-(29) instead of (30)-(31) (design choice (paper default: off)) */
    double T_d; /* Input delay (effect input_delay): transport delay of both motor commands u_m, u_t; 0 = off [s] (design choice (effect catalog, off by default)) */
    int n_delay_max; /* Input delay: capacity of the input history, the most held input samples within T_d (needs T_d/communication step + 2) (design choice (effect catalog, off by default)) */
    double u_dz_m; /* Input dead zone (effect input_deadzone) of the main motor command, applied after the clip to u_max; 0 = off [V] (design choice (effect catalog, off by default)) */
    double u_dz_t; /* Input dead zone (effect input_deadzone) of the tail motor command, applied after the clip to u_max; 0 = off [V] (design choice (effect catalog, off by default)) */
    double u_sat_m; /* Input saturation (effect input_saturation) of the main motor command after the dead zone, abs(u) <= u_sat_m; 0 = off [V] (design choice (effect catalog, off by default)) */
    double u_sat_t; /* Input saturation (effect input_saturation) of the tail motor command after the dead zone, abs(u) <= u_sat_t; 0 = off [V] (design choice (effect catalog, off by default)) */
    double psi_offset; /* Sensor offset (effect sensor_offset): output psi = pitch state + psi_offset [rad] (design choice (effect catalog, off by default)) */
    double phi_offset; /* Sensor offset (effect sensor_offset): output phi = yaw state + phi_offset [rad] (design choice (effect catalog, off by default)) */
    double c_dpsi; /* Pitch quadratic drag (effect pitch_quadratic_drag): torque -c_dpsi*psi_dot*abs(psi_dot) [N.m.s2/rad2] (design choice (effect catalog, off by default)) */
    double c_dphi; /* Yaw quadratic drag (effect yaw_quadratic_drag): torque -c_dphi*phi_dot*abs(phi_dot) [N.m.s2/rad2] (design choice (effect catalog, off by default)) */
    double C_c3; /* Cable cubic stiffness (effect cable_cubic_stiffness): yaw torque -C_c3*(phi - phi_0)^3 [N.m/rad3] (design choice (effect catalog, off by default)) */
    double k_inm; /* Main rotor inflow thrust loss (effect rotor_inflow_thrust_loss): T_m = C_Tm*omega_m*abs(omega_m) - k_inm*abs(omega_m)*l_m*psi_dot [N.s2/(m.rad)] (design choice (effect catalog, off by default)) */
    double k_int; /* Tail rotor inflow thrust loss (effect rotor_inflow_thrust_loss): T_t = C_Tt*omega_t*abs(omega_t) - k_int*abs(omega_t)*l_t*phi_dot*cos(psi) [N.s2/(m.rad)] (design choice (effect catalog, off by default)) */
    double f_cm; /* Main rotor Coulomb friction (effect rotor_coulomb_friction): torque -f_cm*tanh(omega_m/v_c) [N.m] (design choice (effect catalog, off by default)) */
    double f_ct; /* Tail rotor Coulomb friction (effect rotor_coulomb_friction): torque -f_ct*tanh(omega_t/v_c) [N.m] (design choice (effect catalog, off by default)) */
    double f_spsi; /* Pitch static friction (effect stribeck_friction): peak (f_spsi - f_cpsi)*exp(-(psi_dot/v_spsi)^2) over the Coulomb level; 0 = off, else >= f_cpsi [N.m] (design choice (effect catalog, off by default)) */
    double v_spsi; /* Pitch Stribeck velocity (effect stribeck_friction): the static peak fades over |psi_dot| ~ v_spsi [rad/s] (design choice (effect catalog, off by default)) */
    double f_sphi; /* Yaw static friction (effect stribeck_friction): peak (f_sphi - f_cphi)*exp(-(phi_dot/v_sphi)^2) over the Coulomb level; 0 = off, else >= f_cphi [N.m] (design choice (effect catalog, off by default)) */
    double v_sphi; /* Yaw Stribeck velocity (effect stribeck_friction): the static peak fades over |phi_dot| ~ v_sphi [rad/s] (design choice (effect catalog, off by default)) */
    double g_psi_psi; /* Generic pitch torque (effect generic_term): coefficient of psi (linear stiffness) [N.m/rad] (design choice (effect catalog, off by default)) */
    double g_psi_sinpsi; /* Generic pitch torque (effect generic_term): coefficient of sin(psi) (gravity, centre-of-mass height) [N.m] (design choice (effect catalog, off by default)) */
    double g_psi_cospsi; /* Generic pitch torque (effect generic_term): coefficient of cos(psi) (gravity, centre-of-mass offset along the beam) [N.m] (design choice (effect catalog, off by default)) */
    double g_psi_psidot; /* Generic pitch torque (effect generic_term): coefficient of psi_dot (viscous) [N.m.s/rad] (design choice (effect catalog, off by default)) */
    double g_psi_psidot3; /* Generic pitch torque (effect generic_term): coefficient of psi_dot^3 (cubic damping) [N.m.s3/rad3] (design choice (effect catalog, off by default)) */
    double g_psi_phi; /* Generic pitch torque (effect generic_term): coefficient of phi (cable twist coupling into pitch) [N.m/rad] (design choice (effect catalog, off by default)) */
    double g_phi_phi; /* Generic yaw torque (effect generic_term): coefficient of phi (linear stiffness) [N.m/rad] (design choice (effect catalog, off by default)) */
    double g_phi_sinphi; /* Generic yaw torque (effect generic_term): coefficient of sin(phi) (gravity of a tilted base) [N.m] (design choice (effect catalog, off by default)) */
    double g_phi_cosphi; /* Generic yaw torque (effect generic_term): coefficient of cos(phi) (gravity of a tilted base) [N.m] (design choice (effect catalog, off by default)) */
    double g_phi_phidot; /* Generic yaw torque (effect generic_term): coefficient of phi_dot (viscous) [N.m.s/rad] (design choice (effect catalog, off by default)) */
    double g_phi_phidot3; /* Generic yaw torque (effect generic_term): coefficient of phi_dot^3 (cubic damping) [N.m.s3/rad3] (design choice (effect catalog, off by default)) */
    double g_phi_psi; /* Generic yaw torque (effect generic_term): coefficient of psi (cable coupling of pitch into yaw) [N.m/rad] (design choice (effect catalog, off by default)) */
    int lock_psi; /* Pitch axis held by a clamp: psi stays at psi_start, psi_dot at 0 (1-DOF yaw experiments) (experiment configuration (off: both axes free)) */
    int lock_phi; /* Yaw axis held by a clamp: phi stays at phi_start, phi_dot at 0 (1-DOF pitch experiments, section 3.5) (experiment configuration (off: both axes free)) */
    double C_psi3; /* Pitch cubic stiffness (effect pitch_cubic_stiffness): pitch torque -C_psi3*(psi - psi_g)^3 about the gravity rest angle psi_g = atan2(-G_s, -G_c); negative = softening, as the measured TRAS pitch free response shows [N.m/rad3] (design choice (effect catalog, off by default)) */
} trms_params;

typedef enum trms_kind { TRMS_REAL = 0, TRMS_INTEGER = 1, TRMS_BOOLEAN = 2 } trms_kind;
typedef enum trms_causality { TRMS_INPUT = 0, TRMS_OUTPUT = 1, TRMS_PARAMETER = 2 } trms_causality;

typedef struct trms_var_info {
    const char *name;
    trms_kind kind;
    trms_causality causality;
    size_t index; /* byte offset in trms_params, or position in u[] / y[] */
} trms_var_info;

extern const trms_var_info trms_vars[TRMS_N_VARS];
extern const char trms_guid[];
void trms_default_params(trms_params *p);

#endif
