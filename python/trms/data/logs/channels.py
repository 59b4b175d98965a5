"""The channel vocabulary of a :class:`~trms.data.logs.Log`: names, quantities, SI units, signs."""

from __future__ import annotations

TIME = "time"
#: Model channels a log may carry (besides ``time``), in the order used for listing.
CHANNELS: tuple[str, ...] = (
    "u_m", "u_t", "psi", "phi", "omega_m", "omega_t", "psi_dot", "phi_dot",
)
#: The command channels (the model's inputs ``u``).
COMMANDS: tuple[str, ...] = ("u_m", "u_t")
_ALL_NAMES: tuple[str, ...] = (TIME, *CHANNELS)

_QUANTITY: dict[str, str] = {
    TIME: "time",
    "u_m": "control", "u_t": "control",
    "psi": "angle", "phi": "angle",
    "psi_dot": "angular_rate", "phi_dot": "angular_rate",
    "omega_m": "angular_rate", "omega_t": "angular_rate",
}
_SI_OF_QUANTITY: dict[str, str] = {
    "time": "s", "angle": "rad", "angular_rate": "rad/s", "control": "V",
}
#: SI unit of every channel of a :class:`Log`.
SI_UNITS: dict[str, str] = {name: _SI_OF_QUANTITY[q] for name, q in _QUANTITY.items()}
_DESCRIPTION: dict[str, str] = {
    TIME: "time", "u_m": "main drive control", "u_t": "tail drive control",
    "psi": "pitch angle", "phi": "yaw angle", "psi_dot": "pitch rate", "phi_dot": "yaw rate",
    "omega_m": "main rotor speed", "omega_t": "tail rotor speed",
}

#: Channels negated when ``ExperimentConfig.rig_sign_convention`` is true (paper, section 4).
SIGN_FLIPPED_CHANNELS: tuple[str, ...] = ("phi", "phi_dot", "omega_t", "u_t")
#: Allowed values of ``ExperimentConfig.locked``.
LOCKED_VALUES: tuple[str | None, ...] = (None, "yaw", "pitch", "both")
