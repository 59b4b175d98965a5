"""What an effect declaration holds: the types of the effect registry (:mod:`trms.model.effects`).

An :class:`Effect` names a physical effect beyond the paper's model and holds everything the
project does with it: its parameters (:class:`EffectParameter`: off value, plausible range,
physical sign, how discovery fits it), its kind for discovery, its sweep cases
(:class:`SweepCase`) and, for an effect of the pitch axis, the parameters the 1-DOF pitch
free-response comparison of paper 3.5 frees for it (:class:`PitchVariant`). ``docs/effects-registry.md``
describes the fields and how to add an effect.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass

from trms.model.description import Value, Values

#: Candidate kinds of discovery: a generalised torque on the beam (prescreened by the weak form),
#: a structural hypothesis (input map, sensor, rotor equations: output error only), and the
#: sparse generic library.
TORQUE = "torque"
STRUCTURAL = "structural"
GENERIC = "generic"
KINDS = (TORQUE, STRUCTURAL, GENERIC)

#: What a log can excite: the free axes and the driven rotors (the words of :attr:`Fit.needs`),
#: and ``cable``: a yaw held within one turn by its cable, where a yaw torque that is not
#: 2 pi-periodic in phi (a spring, a cable's stiffening) is physical; on a yaw that turns freely
#: (a rig profile's multi_turn_yaw) every torque of phi must repeat each turn.
EXCITED = ("pitch", "yaw", "main", "tail", "cable")


@dataclass(frozen=True)
class LogSetting:
    """What a log excites (free axes, driven rotors) and its command levels: which parameters of
    an effect it can observe, and the data the log-dependent fits (:attr:`Fit.tailor`) need."""

    pitch: bool
    yaw: bool
    main: bool
    tail: bool
    #: Peak |u| per rotor (main, tail) over the whole log.
    u_abs_max: tuple[float, float]
    #: Quantiles ``trms.model.effects.catalog.SATURATION_QUANTILES`` of |u| per rotor over the fit segment.
    u_abs_quantiles: tuple[tuple[float, ...], tuple[float, ...]]
    #: Peak |u| per rotor over the fit segment.
    u_fit_peak: tuple[float, float]
    dt: float  #: the log's sample step [s]
    #: Where the log's pitch and yaw come to rest against a limit again and again, (lower, upper),
    #: None where they do not (``trms.identify.discovery.candidates.stop_contacts``): the angles at
    #: which an end stop is observable.
    psi_contacts: tuple[float | None, float | None] = (None, None)
    phi_contacts: tuple[float | None, float | None] = (None, None)
    #: The yaw is held within one turn by a cable (False for a multi-turn yaw).
    cable: bool = True

    def excites(self, needs: Iterable[str]) -> bool:
        """True when the log excites every axis and rotor of ``needs`` (words of :data:`EXCITED`)."""
        return all(getattr(self, n) for n in needs)


#: A log-dependent fit: (parameter name, declared fit, log, base values) -> the fit on this log,
#: or None when the log cannot observe the parameter.
Tailor = Callable[[str, "Fit", LogSetting, Values], "Fit | None"]
#: Weak-form evaluation points of a parameter at the current values: (a1, a2, zero), the two
#: values whose torque difference is the regressor and the value at which the torque vanishes.
WeakPoints = Callable[[str, Values], tuple[float, float, float]]


@dataclass(frozen=True)
class Fit:
    """How discovery fits a parameter by output error on a log (:mod:`trms.identify.discovery`).

    ``bounds`` are wider than the plausible range, so that an implausible value shows up instead
    of sticking to a bound. ``starts`` is the start grid. ``scale`` is the linear scale of a
    signed parameter; with None the parameter is fitted in log space (bounds within [0, inf))."""

    bounds: tuple[float, float]
    starts: tuple[float, ...]
    scale: float | None = None
    #: The axes and rotors (:data:`EXCITED`) the log must excite for the parameter to be fitted.
    needs: tuple[str, ...] = ()
    #: Bounds and starts that depend on the log or the base values (the declared ones are the
    #: widest it may give); None: the declared fit as it stands.
    tailor: Tailor | None = None
    #: Weak-form evaluation points when not the default (value, value + first start, value).
    weak_points: WeakPoints | None = None
    #: Generic library: the nominal parameter this basis duplicates exactly (left out when it is refitted).
    omit_with: str | None = None


@dataclass(frozen=True)
class EffectParameter:
    name: str
    off: Value  #: default in modelDescription.xml
    low: float  #: plausible range of the value when the effect is on
    high: float
    #: False for a shape parameter (a velocity scale) whose value alone does not turn the effect on
    switch: bool = True
    #: Sign a value must have to be physical (+1 or -1; None: either).
    sign: float | None = None
    #: Discovery's output-error fit of the parameter; None: not fitted.
    fit: Fit | None = None
    #: Value at which discovery holds an unfitted parameter while it tests the effect (a switch,
    #: or a capacity that depends on the log); None: left at its current value.
    held: Value | Callable[[LogSetting], Value | None] | None = None
    #: Generic library: the basis as text (``sin(psi)``), for the identified torque's expression.
    label: str | None = None

    def held_value(self, setting: LogSetting) -> Value | None:
        return self.held(setting) if callable(self.held) else self.held


@dataclass(frozen=True)
class SweepCase:
    """A synthetic experiment of the detection-rate sweep (:mod:`trms.tools.sweep`): the true
    parameters beyond the defaults (the effect on at a magnitude that shows above the encoder
    quantum), the clamped axis, the input, and the nominal parameters discovery refits."""

    values: Mapping[str, Value]
    locked: str | None = None  # "pitch", "yaw" or "both"
    excitation: str = "multisine"  # a function of trms.model.scenarios
    nominal: tuple[str, ...] = ("f_vpsi", "f_vphi")
    name: str | None = None  #: the case's name; None: the effect's
    #: The discovery should name this effect first; False for structure outside the catalog that
    #: only this effect (the generic library) represents.
    expected: bool = True


@dataclass(frozen=True)
class PitchTerm:
    """A parameter the 1-DOF pitch free-response fit (paper 3.5, :mod:`trms.identify.calibrate`)
    frees for an effect: its scale, its start when a candidate starts from the optimum of its
    sub-model (off, or just inside the bound for a bounded one: the trust region starts feasible),
    its bounds (the core's own limits), log space, physical sign."""

    name: str
    scale: float
    start: float
    bounds: tuple[float, float] | None = None
    log_space: bool = False
    sign: float | None = None
    #: A shape parameter (a velocity scale): neither reported as identified nor checked for sign.
    shape: bool = False


@dataclass(frozen=True)
class PitchVariant:
    """A candidate effect of the 1-DOF pitch comparison (a key of ``calibrate.PITCH_EFFECTS``)."""

    name: str
    terms: tuple[PitchTerm, ...]


@dataclass(frozen=True)
class Effect:
    name: str
    parameters: tuple[EffectParameter, ...]
    description: str
    dof: tuple[str, ...]
    kind: str = STRUCTURAL  #: one of :data:`KINDS`
    #: Discovery starts its fit from the full factorial grid of the parameters' starts, and at
    #: the unrefitted nominal values as well as the refitted ones.
    broad_start: bool = False
    #: Discovery fits the log's unmeasured start states again with the effect on, at each start
    #: of its grid: the replay estimated them over the first seconds without it, and an effect
    #: that acts from the first samples (a beam pressed on its stop) biased that estimate.
    starts_with_effect: bool = False
    #: Discovery tests it even where the values already turn it on. The rig's end stops are on
    #: wherever a log reaches them, yet the same log can strike a stop elsewhere (a frame at
    #: 0.1 rad), which only the candidate's fitted positions find.
    tested_while_on: bool = False
    sweep: tuple[SweepCase, ...] = ()
    pitch_model: tuple[PitchVariant, ...] = ()

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return tuple(q.name for q in self.parameters)

    def off_values(self) -> dict[str, Value]:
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
