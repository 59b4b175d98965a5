"""The effect registry: physical effects beyond the paper's model that rig logs may reveal.

Every effect is carried by the FMU (``c_src/trms_core.c`` for torques and the input map,
``c_src/trms_model.c`` for the input delay and the sensor offsets) and by the NumPy reference
(:mod:`trms.model.reference`), and enters through parameters of ``modelDescription.xml`` whose
defaults switch it off, so the default model is the paper's. Each effect is one declaration
(:mod:`trms.model.effects.catalog`, types in :mod:`trms.model.effects.declaration`) that holds
what the project does with it: its parameters with off values, plausible ranges (for
plausibility checks of identified values), physical signs and discovery's fit (bounds, scale,
start grid, what the log must excite), its kind for discovery (torque, structural, generic),
its description and degrees of freedom, its sweep cases and the terms of the 1-DOF pitch
comparison. Discovery (:mod:`trms.identify.discovery`), the sweep (:mod:`trms.tools.sweep`) and
the pitch comparison read it from here; ``docs/effects-registry.md`` tells how to add an effect.
"""

from __future__ import annotations

from trms.model.description import Value, Values
from trms.model.effects.catalog import EFFECTS, MAX_DELAY, SATURATION_QUANTILES
from trms.model.effects.declaration import (
    EXCITED,
    GENERIC,
    KINDS,
    STRUCTURAL,
    TORQUE,
    Effect,
    EffectParameter,
    Fit,
    LogSetting,
    PitchTerm,
    PitchVariant,
    SweepCase,
)

__all__ = [
    "CATALOG", "EFFECTS", "EXCITED", "GENERIC", "KINDS", "MAX_DELAY", "PARAMETERS", "SATURATION_QUANTILES",
    "STRUCTURAL", "TORQUE", "Effect", "EffectParameter", "Fit", "LogSetting", "PitchTerm", "PitchVariant",
    "SweepCase", "active", "effect", "implausible", "of_kind", "off_values", "parameter", "pitch_bounds",
    "pitch_effects", "pitch_log_space", "pitch_signs", "pitch_starts", "pitch_scales", "pitch_term",
]

CATALOG: dict[str, Effect] = {e.name: e for e in EFFECTS}
#: Every effect parameter by name (a name belongs to one effect).
PARAMETERS: dict[str, EffectParameter] = {q.name: q for e in EFFECTS for q in e.parameters}


def effect(name: str) -> Effect:
    try:
        return CATALOG[name]
    except KeyError:
        raise KeyError(f"no effect {name!r}; the catalog has {', '.join(CATALOG)}") from None


def parameter(name: str) -> EffectParameter | None:
    """The effect parameter ``name``, or None for a parameter of the paper's model."""
    return PARAMETERS.get(name)


def of_kind(kind: str) -> tuple[Effect, ...]:
    """The effects of one discovery kind (:data:`KINDS`), in catalog order."""
    return tuple(e for e in EFFECTS if e.kind == kind)


def off_values() -> dict[str, Value]:
    """Every catalog parameter at its off value: the paper's model."""
    return {name: value for e in EFFECTS for name, value in e.off_values().items()}


def active(values: Values) -> tuple[str, ...]:
    """Names of the effects that ``values`` (a parameter mapping) turns on."""
    return tuple(e.name for e in EFFECTS if e.is_on(values))


def implausible(values: Values) -> list[str]:
    """Messages for every parameter of an active effect outside its plausible range."""
    return [message for e in EFFECTS for message in e.implausible(values)]


# ---- the 1-DOF pitch comparison (paper 3.5, trms.identify.calibrate) ----------------------------

def _pitch_terms() -> tuple[PitchTerm, ...]:
    return tuple(t for e in EFFECTS for v in e.pitch_model for t in v.terms)


def pitch_effects() -> dict[str, tuple[str, ...]]:
    """The pitch comparison's candidate effects and the parameters its fit frees for each."""
    return {v.name: tuple(t.name for t in v.terms) for e in EFFECTS for v in e.pitch_model}


def pitch_term(name: str) -> PitchTerm:
    """The pitch comparison's parameter ``name``."""
    return next(t for t in _pitch_terms() if t.name == name)


def pitch_scales() -> dict[str, float]:
    return {t.name: t.scale for t in _pitch_terms()}


def pitch_bounds() -> dict[str, tuple[float, float]]:
    """The bounded parameters of the pitch comparison (the core's own limits)."""
    return {t.name: t.bounds for t in _pitch_terms() if t.bounds is not None}


def pitch_log_space() -> tuple[str, ...]:
    return tuple(t.name for t in _pitch_terms() if t.log_space)


def pitch_starts() -> dict[str, float]:
    """Starts of the effect parameters when a pitch candidate starts from its sub-model's optimum."""
    return {t.name: t.start for t in _pitch_terms()}


def pitch_signs() -> dict[str, float]:
    """Sign a pitch-comparison parameter must have to be physical (those that have one)."""
    return {t.name: t.sign for t in _pitch_terms() if t.sign is not None}
