"""Units a log column may be given in, their registry, and the conversions to SI."""

from __future__ import annotations

import math
import unicodedata
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from trms.data.logs.channels import _QUANTITY, _SI_OF_QUANTITY
from trms.data.logs.errors import LogConfigError


@dataclass(frozen=True)
class Unit:
    """A unit a log column may be expressed in, and how to convert it to the SI unit.

    ``convert`` maps an array in this unit to the SI unit of ``quantity``; it may be non-linear
    (sensor characteristics).  ``note`` is recorded in :attr:`Log.notes` whenever it is used,
    for conversions that a reader of the results should know about.
    """

    name: str
    quantity: str
    convert: Callable[[np.ndarray], np.ndarray]
    note: str = ""

    @property
    def is_identity(self) -> bool:
        """True for the SI unit itself (no conversion)."""
        return _SI_OF_QUANTITY[self.quantity] == self.name


_UNITS: dict[str, Unit] = {}
_UNIT_ALIASES: dict[str, str] = {}


def _scale(factor: float) -> Callable[[np.ndarray], np.ndarray]:
    """A linear conversion; identity returns the array itself to avoid a copy of big logs."""
    if factor == 1.0:
        return lambda x: x
    return lambda x: x * factor


def register_unit(
    name: str,
    quantity: str,
    convert: Callable[[np.ndarray], np.ndarray] | float,
    *,
    aliases: tuple[str, ...] = (),
    note: str = "",
) -> Unit:
    """Make ``name`` usable in headers (``omega_m[name]``) and in ``ExperimentConfig.units``.

    ``convert`` is a factor to the SI unit or a function of an array.  Lookup is
    case-insensitive.  Re-registering a name replaces it (useful for rig-specific sensors).
    """
    if quantity not in _SI_OF_QUANTITY:
        raise LogConfigError(
            f"unknown quantity {quantity!r} for unit {name!r}; use one of {sorted(_SI_OF_QUANTITY)}"
        )
    func = _scale(float(convert)) if isinstance(convert, (int, float)) else convert
    unit = Unit(name=name, quantity=quantity, convert=func, note=note)
    key = _unit_key(name)
    _UNITS[key] = unit
    for alias in aliases:
        _UNIT_ALIASES[_unit_key(alias)] = key
    return unit


def known_units(quantity: str | None = None) -> list[str]:
    """Names of the registered units (of one quantity if given), for messages and docs."""
    return sorted(u.name for u in _UNITS.values() if quantity is None or u.quantity == quantity)


def _unit_key(name: str) -> str:
    """Normalised lookup key: NFKC (so that U+00B5 and U+03BC agree), no blanks, no case."""
    return unicodedata.normalize("NFKC", name).strip().casefold()


def _lookup_unit(name: str) -> Unit | None:
    """Find a unit by name or alias, ignoring case and surrounding blanks."""
    key = _unit_key(name)
    return _UNITS.get(_UNIT_ALIASES.get(key, key))


def tacho_tras_to_rad_s(raw: np.ndarray) -> np.ndarray:
    """Inteco TRAS tacho reading to rotor speed: rpm = 1000/0.52 * (0.1644*raw + 0.0019).

    The formula is the one used by the lab scripts of the shared TRAS logs (see
    ``shared/data/tras/README.md``); it is affine, so a raw zero reads about 3.7 rpm.
    """
    rpm = (1000.0 / 0.52) * (0.1644 * raw + 0.0019)
    return rpm * (math.pi / 30.0)


def _register_default_units() -> None:
    """Units accepted without any configuration."""
    register_unit("s", "time", 1.0, aliases=("sec",))
    register_unit("ms", "time", 1e-3)
    register_unit("us", "time", 1e-6, aliases=("µs", "μs"))
    register_unit("min", "time", 60.0)
    register_unit("rad", "angle", 1.0)
    register_unit("deg", "angle", math.pi / 180.0, aliases=("°", "degree", "degrees"))
    register_unit("rad/s", "angular_rate", 1.0)
    register_unit("deg/s", "angular_rate", math.pi / 180.0, aliases=("°/s",))
    register_unit("rpm", "angular_rate", math.pi / 30.0, aliases=("r/min", "1/min"))
    register_unit(
        "tacho_tras",
        "angular_rate",
        tacho_tras_to_rad_s,
        note="rpm = 1000/0.52*(0.1644*raw+0.0019) (Inteco TRAS tacho)",
    )
    register_unit("V", "control", 1.0)
    register_unit(
        "pwm",
        "control",
        1.0,
        aliases=("duty",),
        note="PWM duty in [-1, 1] used unchanged as the control signal u; "
        "the drive gains k_um/k_ut of this rig must be estimated accordingly",
    )


_register_default_units()


def _unit_for(channel: str, unit_name: Any) -> Unit:
    """Resolve a unit name and check that it measures the channel's quantity."""
    quantity = _QUANTITY[channel]
    if not isinstance(unit_name, str):
        raise LogConfigError(f"unit for {channel} must be a string, got {unit_name!r}")
    unit = _lookup_unit(unit_name)
    if unit is None:
        raise LogConfigError(
            f"unknown unit {unit_name!r} for {channel}; "
            f"known {quantity} units: {', '.join(known_units(quantity))}"
        )
    if unit.quantity != quantity:
        raise LogConfigError(
            f"unit {unit_name!r} is a {unit.quantity} unit but {channel} is an "
            f"{quantity}; use one of {', '.join(known_units(quantity))}"
        )
    return unit
