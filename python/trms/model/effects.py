"""The effect catalog: physical effects beyond the paper's model that rig logs may reveal.

Every effect is carried by the FMU (``c_src/trms_core.c`` for torques and the input map,
``c_src/trms_model.c`` for the input delay and the sensor offsets) and by the NumPy reference
(:mod:`trms.model.reference`), and enters through parameters of ``modelDescription.xml`` whose
defaults switch it off, so the default model is the paper's. This registry names the effects
for reports and gives, for each parameter, the range of values that is physically plausible
when the effect is on, for plausibility checks of identified values.

The degrees of freedom are the paper's generalised coordinates q = (psi, phi, rho_m, rho_t);
an effect on the motor commands acts on rho_m, rho_t, a sensor offset on the measured angle.
"""

from __future__ import annotations

from dataclasses import dataclass

from trms.model.description import Values


@dataclass(frozen=True)
class EffectParameter:
    name: str
    off: float | int | bool  #: default in modelDescription.xml
    low: float  #: plausible range of the value when the effect is on
    high: float
    #: False for a shape parameter (a velocity scale) whose value alone does not turn the effect on
    switch: bool = True


@dataclass(frozen=True)
class Effect:
    name: str
    parameters: tuple[EffectParameter, ...]
    description: str
    dof: tuple[str, ...]

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return tuple(q.name for q in self.parameters)

    def off_values(self) -> dict[str, float | int | bool]:
        return {q.name: q.off for q in self.parameters}

    def is_on(self, values: Values) -> bool:
        """True when a switch parameter in ``values`` differs from its off value."""
        return any(q.switch and q.name in values and values[q.name] != q.off for q in self.parameters)

    def implausible(self, values: Values) -> list[str]:
        """One message per parameter of an effect that is on whose value lies outside its range."""
        if not self.is_on(values):
            return []
        return [
            f"{self.name}: {q.name} = {values[q.name]:g} outside the plausible range [{q.low:g}, {q.high:g}]"
            for q in self.parameters
            if q.name in values and values[q.name] != q.off and not q.low <= float(values[q.name]) <= q.high
        ]


def _p(name: str, low: float, high: float, off: float | int | bool = 0.0, switch: bool = True) -> EffectParameter:
    return EffectParameter(name, off, low, high, switch)


# Ranges: orders of magnitude from the rig's geometry (Table 1) and Table 2, generous on both sides.
EFFECTS: tuple[Effect, ...] = (
    Effect("input_delay", (_p("T_d", 1e-3, 0.2), _p("n_delay_max", 2, 1e6, off=1000, switch=False)),
           "transport delay of both motor commands (DAQ, PWM amplifier, communication)", ("rho_m", "rho_t")),
    Effect("input_deadzone", (_p("u_dz_m", 0.01, 0.5), _p("u_dz_t", 0.01, 0.5)),
           "drive dead zone: commands below the amplifier/motor breakaway level do nothing", ("rho_m", "rho_t")),
    Effect("input_saturation", (_p("u_sat_m", 0.5, 2.5), _p("u_sat_t", 0.5, 2.5)),
           "amplifier rail tighter than the control limit u_max (0 = off)", ("rho_m", "rho_t")),
    Effect("sensor_offset", (_p("psi_offset", -0.6, 0.6), _p("phi_offset", -0.6, 0.6)),
           "encoder zero not at the model's zero (zeroed at power-up in a rest pose)", ("psi", "phi")),
    Effect("pitch_quadratic_drag", (_p("c_dpsi", 1e-5, 5e-3),),
           "aerodynamic drag of beam and shields on pitch, ~ 0.5 rho C_d A r^3 psi_dot^2", ("psi",)),
    Effect("yaw_quadratic_drag", (_p("c_dphi", 1e-5, 1e-2),),
           "aerodynamic drag of beam and shields on yaw, ~ 0.5 rho C_d A r^3 phi_dot^2", ("phi",)),
    Effect("cable_cubic_stiffness", (_p("C_c3", 1e-4, 5e-2),),
           "hardening of the flat cable at large yaw deflection", ("phi",)),
    Effect("pitch_cubic_stiffness", (_p("C_psi3", -0.2, 0.2),),
           "amplitude-dependent pitch stiffness about the gravity rest angle (softening when negative), "
           "seen in the measured TRAS free response", ("psi",)),
    Effect("rotor_inflow_thrust_loss", (_p("k_inm", 1e-5, 5e-3), _p("k_int", 1e-6, 2e-3)),
           "thrust loss from the axial velocity of a rotor disc moving with the beam (blade element)",
           ("psi", "phi")),
    Effect("rotor_gyroscopic_coupling", (_p("full_rotor_dynamics", 0.0, 1.0, off=False),),
           "beam-motion terms of the rotor equations (28)-(29) that (30)-(31) drop",
           ("rho_m", "rho_t", "psi", "phi")),
    Effect("rotor_coulomb_friction", (_p("f_cm", 1e-5, 5e-3), _p("f_ct", 1e-5, 5e-3)),
           "brush and bearing Coulomb friction of the motors and rotors", ("rho_m", "rho_t")),
    Effect("stribeck_friction",
           (_p("f_spsi", 5.69e-4, 5e-3), _p("v_spsi", 1e-3, 0.5, off=0.05, switch=False),
            _p("f_sphi", 3e-4, 5e-3), _p("v_sphi", 1e-3, 0.5, off=0.05, switch=False)),
           "static friction above the Coulomb level of the pivot bearings, fading with speed", ("psi", "phi")),
    Effect("generic_term",
           (_p("g_psi_psi", -0.05, 0.05), _p("g_psi_sinpsi", -0.05, 0.05), _p("g_psi_cospsi", -0.05, 0.05),
            _p("g_psi_psidot", -2e-3, 1e-2), _p("g_psi_psidot3", -1e-3, 1e-3), _p("g_psi_phi", -0.02, 0.02),
            _p("g_phi_phi", -0.016, 0.016), _p("g_phi_sinphi", -0.01, 0.01), _p("g_phi_cosphi", -0.01, 0.01),
            _p("g_phi_phidot", -0.02, 0.05), _p("g_phi_phidot3", -1e-3, 1e-3), _p("g_phi_psi", -0.02, 0.02)),
           "sparse library of torques in the states, for structure outside the catalog", ("psi", "phi")),
)

CATALOG: dict[str, Effect] = {e.name: e for e in EFFECTS}


def effect(name: str) -> Effect:
    try:
        return CATALOG[name]
    except KeyError:
        raise KeyError(f"no effect {name!r}; the catalog has {', '.join(CATALOG)}") from None


def off_values() -> dict[str, float | int | bool]:
    """Every catalog parameter at its off value: the paper's model."""
    return {name: value for e in EFFECTS for name, value in e.off_values().items()}


def active(values: Values) -> tuple[str, ...]:
    """Names of the effects that ``values`` (a parameter mapping) turns on."""
    return tuple(e.name for e in EFFECTS if e.is_on(values))


def implausible(values: Values) -> list[str]:
    """Messages for every parameter of an active effect outside its plausible range."""
    return [message for e in EFFECTS for message in e.implausible(values)]
