"""The free 2-DOF sweep family: logs as users make them, and what discovery tells from them.

Each log: both axes free, every nominal parameter of :data:`trms.identify.discovery.nominal.PRIORS`
drawn from its prior (normal, clipped at 2 SD), 40 s at 100 Hz, 1.5 mrad white noise on the
angles and a 4096-count encoder, one of the rig's usual excitations (multisine, squares, PRBS,
a main command through zero) by seed, the rig's end stops in the truth; discovered as ``trms
diagnose`` does (the nominal refit of what the log determines, the rig's stops on in the baseline
where the log reaches them, the whole catalog). Cases:

* ``clean``; each catalog effect at three magnitudes spanning its plausible range (geometric
  quarter points of the range; of 1 % to 100 % of the largest magnitude for a signed one);
* two effects at once; the yaw axis under PI feedback (closed-loop data);
* structure outside the catalog: a yaw tilt torque ``-a*sin(phi - b)`` (a tilted base), a linear
  pitch spring, a periodic pitch disturbance.

Per case the outcome of each log (:func:`classify`) and, per effect, a detection curve: the
rate of right answers (the effect named, or inside an ``ambiguous`` set of at most two) against
the effect size in noise units, the held-out excess of the baseline after the nominal refit over
the noise floor, ``sqrt(max(r^2 - 1, 0))`` with ``r`` the pooled held-out RMSE in noise units.

    python -m trms sweep --family free [--seeds N] [--jobs N] [--scheduler S] [--effects NAME ...]
"""

from __future__ import annotations

import dataclasses
import logging
import math
import statistics
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from trms.data.logs import ExperimentConfig, Log
from trms.data.synth.simulate import simulate_reference
from trms.errors import TrmsError
from trms.identify.discovery import Discovery, discover
from trms.identify.discovery.candidates import log_setting
from trms.identify.discovery.nominal import PRIORS
from trms.identify.discovery.nominal import pool as nominal_pool
from trms.identify.replay import make_replay, steady_rotor_speed
from trms.model import effects, scenarios
from trms.model.description import Value, default_parameters
from trms.model.rigs import DEFAULT_RIG, resolve_inputs, rig
from trms.parallel import Engine, map_tasks
from trms.pipeline.diagnose import stops_reached
from trms.runtime import core

logger = logging.getLogger(__name__)

DURATION = 40.0
DT = 0.01
NOISE = 1.5e-3
CPR = 4096
EXCITATIONS = ("multisine", "squares", "prbs", "through_zero")
#: Quarter points of an effect's plausible range: three magnitudes per effect.
LEVELS = (0.25, 0.5, 0.75)
CLEAN = "clean"
#: The rig of the family's logs: its end stops are in every truth, as in ``trms synth``'s logs (a
#: PRBS on some nominal draws drove the beam over the top, 80 turns in 40 s, without them), and
#: its stops are on in the baseline where the log reaches them, as ``trms diagnose`` has them.
RIG = rig(DEFAULT_RIG)
#: Effect sizes (held-out excess over the noise, in noise units) of the detection curves' bins.
SIZE_BINS = (0.0, 1.0, 3.0, 10.0, math.inf)
#: Draws of a case's truth before its log is given up (:func:`free_log`), and the step between
#: the nominal draws' seeds, beyond any seed a sweep uses (a truth whose simulation fails).
REDRAWS = 10
REDRAW_STRIDE = 100_000


class FreeSweepError(TrmsError, RuntimeError):
    """A case whose log cannot be made (counted as a failed log, never the sweep's end)."""


@dataclass(frozen=True)
class FreeCase:
    """A free 2-DOF case: the true values beyond the drawn nominal ones, the effects discovery
    should name (empty: none; None: structure outside the catalog), and how it is simulated."""

    name: str
    values: Mapping[str, Value] = field(default_factory=dict)
    expected: tuple[str, ...] | None = ()
    closed_loop: bool = False
    disturbance: tuple[float, float] | None = None  #: periodic pitch torque (amplitude N m, Hz)


def _level(q: effects.EffectParameter, level: float, sign: float) -> float:
    if q.low > 0.0:
        return q.low * (q.high / q.low) ** level
    top = max(abs(q.low), abs(q.high))
    return sign * top * 100.0 ** (level - 1.0)


def _effect_cases() -> list[FreeCase]:
    out = []
    for e in effects.EFFECTS:
        if e.kind == effects.GENERIC:
            continue
        sweep = e.sweep[0].values if e.sweep else {}
        fitted = [q for q in e.parameters if q.fit is not None]
        if not fitted or not any(q.switch for q in fitted):
            # a switch, or positions (end stops: where the rig has them, not a magnitude): one case
            out.append(FreeCase(e.name, dict(sweep), (e.name,)))
            continue
        for k, level in enumerate(LEVELS):
            values: dict[str, Value] = {q.name: sweep[q.name] for q in e.parameters if q.fit is None and q.name in sweep}
            for q in fitted:
                sign = math.copysign(1.0, float(sweep.get(q.name, 1.0)) or 1.0)
                values[q.name] = _level(q, level, sign)
            out.append(FreeCase(f"{e.name}@{k + 1}", values, (e.name,)))
    return out


def _cases() -> dict[str, FreeCase]:
    cases = [FreeCase(CLEAN), *_effect_cases(),
             FreeCase("drag+deadzone", {"c_dpsi": 2e-3, "u_dz_m": 0.15, "u_dz_t": 0.15},
                      ("pitch_quadratic_drag", "input_deadzone")),
             FreeCase("offset+cable", {"psi_offset": 0.03, "phi_offset": 0.05, "C_c3": 5e-3},
                      ("sensor_offset", "cable_cubic_stiffness")),
             FreeCase("closed_loop_yaw_drag", {"c_dphi": 5e-3}, ("yaw_quadratic_drag",), closed_loop=True),
             FreeCase("closed_loop_clean", {}, (), closed_loop=True),
             FreeCase("tilt", {"g_phi_sinphi": -1.91e-3, "g_phi_cosphi": 5.9e-4}, None),
             FreeCase("pitch_spring", {"g_psi_psi": -0.02}, None),
             FreeCase("periodic_disturbance", {}, None, disturbance=(0.01, 0.8))]
    return {c.name: c for c in cases}


CASES: dict[str, FreeCase] = _cases()


def draw_nominal(seed: int) -> dict[str, float]:
    """True nominal values: each of PRIORS (the rotor-speed ones excepted: no tachometer) from
    its prior, normal clipped at 2 SD."""
    rng = np.random.default_rng(10_000 + seed)
    d = default_parameters()
    out = {}
    for p in PRIORS:
        if p.measured is not None:
            continue
        v, z = float(d[p.name]), float(np.clip(rng.standard_normal(), -2.0, 2.0))
        out[p.name] = v * (1.0 + p.sd * z) if p.relative else v + p.sd * z
    return out


def _inputs(excitation: str, seed: int) -> tuple[np.ndarray, np.ndarray]:
    if excitation == "squares":
        sc = scenarios.squares(DURATION, DT)
        return sc.t, sc.u
    sc = scenarios.multisine(DURATION, DT, seed=seed + 1)
    u = sc.u.copy()
    if excitation == "prbs":
        rng = np.random.default_rng(seed + 7)
        clocks = np.floor(sc.t / 1.0).astype(int)
        bits = rng.integers(0, 2, size=(clocks.max() + 1, 2))[clocks]
        u = np.column_stack([np.where(bits[:, 0], 1.6, 0.8), np.where(bits[:, 1], 0.8, -0.8)])
    elif excitation == "through_zero":
        u[:, 0] = 0.35 + 1.3 * (u[:, 0] - 1.2)  # the multisine's 0.7..1.7 mapped to -0.3..1.0
    return sc.t, u


def _truth(case: FreeCase, seed: int, u0: np.ndarray, draw: int = 0) -> dict[str, Value]:
    truth: dict[str, Value] = {**RIG.values(), **RIG.stops(), **draw_nominal(seed + REDRAW_STRIDE * draw),
                               **case.values}
    if "f_spsi" in truth:
        truth["f_spsi"] = max(float(truth["f_spsi"]), 1.2 * float(truth["f_cpsi"]))
    if "f_sphi" in truth:
        truth["f_sphi"] = max(float(truth["f_sphi"]), 1.2 * float(truth["f_cphi"]))
    truth["omega_m_start"] = steady_rotor_speed(truth, float(u0[0]), "m")
    truth["omega_t_start"] = steady_rotor_speed(truth, float(u0[1]), "t")
    return truth


def _measure(x: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    q = 2.0 * math.pi / CPR
    return q * np.round((x + NOISE * rng.standard_normal(x.size)) / q)


#: The yaw PI loop of the closed-loop cases: gains [1/rad, 1/(rad s)], reference +-0.5 rad every 20 s.
PI_GAINS = (1.5, 0.4)


def _closed_loop(t: np.ndarray, u: np.ndarray, truth: Mapping[str, Value],
                 rng: np.random.Generator) -> tuple[np.ndarray, dict[str, np.ndarray], np.ndarray]:
    """The tail command from a PI loop on the measured yaw, sample by sample through the C core;
    the states and the measured yaw the loop saw."""
    u = u.copy()
    values = dict(truth)
    state = {"psi": 0.0, "phi": 0.0, "psi_dot": 0.0, "phi_dot": 0.0,
             "omega_m": float(values["omega_m_start"]), "omega_t": float(values["omega_t_start"])}
    out = {k: np.empty(t.size) for k in state}
    measured = np.empty(t.size)
    integral = 0.0
    for k in range(t.size):
        for name in state:
            out[name][k] = state[name]
        measured[k] = _measure(np.array([state["phi"] + float(values.get("phi_offset", 0.0))]), rng)[0]
        error = 0.5 * scenarios.square(t[k:k + 1], 20.0)[0] - measured[k]
        integral += error * DT
        u[k, 1] = float(np.clip(PI_GAINS[0] * error + PI_GAINS[1] * integral, -2.5, 2.5))
        if k + 1 == t.size:
            break
        step = core.simulate(np.array([0.0, DT]), u[k:k + 2], {**values, **{f"{n}_start": v for n, v in state.items()}})
        state = {n: float(step[n][-1]) for n in state}
        state["psi"] -= float(values.get("psi_offset", 0.0))
        state["phi"] -= float(values.get("phi_offset", 0.0))
    return u, out, measured


def free_log(case: FreeCase, seed: int) -> tuple[Log, dict[str, Value]]:
    """The case's log for ``seed`` and its true values. A truth that does not simulate (a large
    cubic stiffness on some drawn nominal values makes the yaw rate run away) is drawn again, at
    most REDRAWS times; the log's source names the draw when it is not the first."""
    excitation = EXCITATIONS[seed % len(EXCITATIONS)]
    t, u = _inputs("multisine" if case.closed_loop else excitation, seed)
    failure: core.CoreError | None = None
    for draw in range(REDRAWS):
        truth = _truth(case, seed, u[0], draw)
        try:
            u_run, channels = _measured(case, seed, t, u, truth)
        except core.CoreError as exc:
            logger.info("%s seed %d draw %d does not simulate (%s): drawn again", case.name, seed, draw, exc)
            failure = exc
            continue
        kind = "closed_loop" if case.closed_loop else excitation
        log = Log(t, {"u_m": u_run[:, 0], "u_t": u_run[:, 1], **channels},
                  f"synthetic:free:{case.name}:seed{seed}{f':draw{draw}' if draw else ''}:{kind}",
                  config=ExperimentConfig())
        return log, truth
    raise FreeSweepError(f"{case.name} seed {seed}: no truth of {REDRAWS} draws simulates: {failure}")


def _measured(case: FreeCase, seed: int, t: np.ndarray, u: np.ndarray,
              truth: Mapping[str, Value]) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The commands played and the encoder channels of the truth's run (noise from ``seed``)."""
    rng = np.random.default_rng(seed)
    if case.closed_loop:
        u, states, phi = _closed_loop(t, u, truth, rng)
        return u, {"psi": _measure(states["psi"] + float(truth.get("psi_offset", 0.0)), rng), "phi": phi}
    if case.disturbance is not None:
        a, f = case.disturbance
        result = simulate_reference(t, u, truth, lambda time, _psi: a * math.sin(2 * math.pi * f * time))
    else:
        result = core.simulate(t, u, truth)  # type: ignore[assignment]
    return u, {"psi": _measure(result["psi"], rng), "phi": _measure(result["phi"], rng)}


@dataclass(frozen=True)
class FreeOutcome:
    case: str
    seed: int
    verdict: str
    named: tuple[str, ...]
    alternatives: tuple[tuple[str, ...], ...]
    size: float  #: held-out excess of the baseline over the noise, in noise units
    outcome: str
    seconds: float

    def result(self) -> FreeOutcome:
        """The outcome without its wall time: what must not depend on where it ran."""
        return dataclasses.replace(self, seconds=0.0)

    def describe(self) -> str:
        return (f"{self.case} seed {self.seed}: {self.verdict} {'+'.join(self.named) or '-'} "
                f"(size {self.size:.1f}; {self.outcome}), {self.seconds:.0f} s")


def classify(case: FreeCase, disc: Discovery) -> str:
    """``right`` (every expected effect named), ``ambiguous_right`` (inside an ambiguous set of
    at most two), ``wrong`` (an effect named that is not in the truth), ``incomplete`` (of two
    true effects one named and nothing false), ``ambiguous_wrong``, ``missed`` (nothing named),
    ``clean_ok`` / ``false_effect`` (clean logs), ``generic`` / ``catalog_name`` (structure
    outside the catalog)."""
    return classify_names(case, disc.verdict, tuple(e.name for e in disc.effects),
                          [set(a.names) for a in disc.alternatives])


def classify_names(case: FreeCase, verdict: str, named: tuple[str, ...], sets: Sequence[set[str]]) -> str:
    """:func:`classify` of a verdict, the effects it names and its alternatives' sets."""
    if case.expected is None:
        catalog = [n for n in named if n != "generic_term"]
        return "catalog_name" if catalog else ("generic" if named else "missed")
    if not case.expected:
        return "clean_ok" if not named else "false_effect"
    if not named:
        return "missed"
    want = set(case.expected)
    if verdict == "ambiguous":
        return "ambiguous_right" if len(sets) <= 2 and any(want <= s for s in sets) else "ambiguous_wrong"
    if want <= set(named):
        return "right"
    return "incomplete" if set(named) < want else "wrong"


def effect_size(disc: Discovery) -> float:
    """The pooled held-out excess of the baseline over the noise, in noise units."""
    ratios = disc.decision.get("baseline_holdout_noise_ratio") or {}
    r2 = statistics.fmean(float(v) ** 2 for v in ratios.values()) if ratios else 1.0  # type: ignore[union-attr]
    return math.sqrt(max(r2 - 1.0, 0.0))


def run_free(name: str, seed: int) -> FreeOutcome:
    case = CASES[name]
    clock = time.perf_counter()
    try:
        log, _ = free_log(case, seed)
        replay = make_replay(log, parameters=stops_reached(log, resolve_inputs()).overrides)
        disc = discover(replay, pool=nominal_pool(replay, log_setting(replay)))
    except Exception as exc:  # noqa: BLE001 -- recorded, logged with its traceback and counted
        return failed_outcome(name, seed, clock, exc)
    return discovery_outcome(name, seed, case, disc, effect_size(disc), clock)


def discovery_outcome(name: str, seed: int, case: FreeCase, disc: Discovery, size: float,
                      clock: float) -> FreeOutcome:
    """The outcome of a log whose diagnosis is ``disc``, begun at ``clock`` (perf_counter), with
    the effect ``size`` its family measures."""
    return FreeOutcome(name, seed, disc.verdict, tuple(e.name for e in disc.effects),
                       tuple(a.names for a in disc.alternatives), size, classify(case, disc),
                       time.perf_counter() - clock)


def failed_outcome(name: str, seed: int, clock: float, exc: Exception) -> FreeOutcome:
    """A log whose diagnosis raised, as an ``error`` outcome counted in the tables: one such
    log (a non-converging eigendecomposition) once ended a sweep of 84."""
    logger.warning("%s seed %d failed: %s", name, seed, exc, exc_info=exc)
    return FreeOutcome(name, seed, "error", (), (), math.nan, "error", time.perf_counter() - clock)


def family(name: str) -> str:
    return name.split("@")[0]


def outcome_table(outcomes: Sequence[FreeOutcome]) -> str:
    """Per case family: logs, right (incl. inside an ambiguous pair), ambiguous, wrong single
    name, missed, and the median time."""
    lines = ["| case | logs | right | of which ambiguous | wrong name | incomplete | missed | median time [s] | failed |",
             "|---|---|---|---|---|---|---|---|---|"]
    for fam in dict.fromkeys(family(o.case) for o in outcomes):
        group = [o for o in outcomes if family(o.case) == fam]
        count = {k: sum(o.outcome == k for o in group) for k in
                 ("right", "ambiguous_right", "wrong", "incomplete", "ambiguous_wrong", "missed", "clean_ok",
                  "false_effect", "generic", "catalog_name")}
        n = len(group)
        right = count["right"] + count["ambiguous_right"] + count["clean_ok"] + count["generic"]
        wrong = count["wrong"] + count["false_effect"] + count["catalog_name"]
        lines.append(f"| {fam} | {n} | {right} ({100 * right / n:.0f} %) | {count['ambiguous_right']} | "
                     f"{wrong} ({100 * wrong / n:.0f} %) | {count['incomplete']} | "
                     f"{count['missed'] + count['ambiguous_wrong']} | "
                     f"{statistics.median(o.seconds for o in group):.0f} | {sum(o.outcome == 'error' for o in group)} |")
    return "\n".join(lines)


def detection_curves(outcomes: Sequence[FreeOutcome]) -> str:
    """Per catalog effect, the right-answer rate in each effect-size bin (logs in the bin)."""
    heads = [f"{lo:g}-{hi:g}" if math.isfinite(hi) else f">= {lo:g}" for lo, hi in zip(SIZE_BINS, SIZE_BINS[1:])]
    lines = ["| effect | " + " | ".join(f"size {h}" for h in heads) + " |", "|---|" + "---|" * len(heads)]
    single = [o for o in outcomes if CASES[o.case].expected and len(CASES[o.case].expected or ()) == 1
              and not CASES[o.case].closed_loop]
    for fam in dict.fromkeys(family(o.case) for o in single):
        cells = []
        for lo, hi in zip(SIZE_BINS, SIZE_BINS[1:]):
            group = [o for o in single if family(o.case) == fam and lo <= o.size < hi]
            ok = sum(o.outcome in ("right", "ambiguous_right") for o in group)
            cells.append(f"{100 * ok / len(group):.0f} % ({len(group)})" if group else "-")
        lines.append(f"| {fam} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def summary_lines(outcomes: Sequence[FreeOutcome]) -> str:
    """The targets' numbers: right answers at effect sizes >= 3 x noise per catalog effect, wrong
    single names, clean logs, structure outside the catalog given a catalog name."""
    effect_logs = [o for o in outcomes if CASES[o.case].expected]
    big = [o for o in effect_logs if o.size >= 3.0 and len(CASES[o.case].expected or ()) == 1]
    clean = [o for o in outcomes if CASES[o.case].expected == ()]
    ooc = [o for o in outcomes if CASES[o.case].expected is None]

    def rate(xs: Sequence[FreeOutcome], *kinds: str) -> str:
        return f"{100 * sum(o.outcome in kinds for o in xs) / len(xs):.1f} % of {len(xs)}" if xs else "-"

    return "\n".join([
        f"- effect size >= 3 x noise, one effect: right or inside an ambiguous pair {rate(big, 'right', 'ambiguous_right')}",
        f"- logs with effects: a wrong single name {rate(effect_logs, 'wrong')}, ambiguous "
        f"{rate(effect_logs, 'ambiguous_right', 'ambiguous_wrong')}, of two effects one named and "
        f"nothing false {rate(effect_logs, 'incomplete')}",
        f"- clean logs: a false effect {rate(clean, 'false_effect')}, no_significant_effect "
        f"{100 * sum(o.verdict == 'no_significant_effect' for o in clean) / max(len(clean), 1):.0f} %",
        f"- outside the catalog: given a catalog name {rate(ooc, 'catalog_name')}",
    ])


def run(names: Sequence[str] | None, seeds: int, engine: Engine) -> int:
    """The free family over ``seeds`` seeds per case on ``engine``; prints the three tables."""
    chosen = [n for n in CASES if names is None or n in names or family(n) in names]
    runs = [(n, s) for n in chosen for s in range(seeds)]
    outcomes = map_tasks(_run_free, runs, engine, label="free sweep", describe=FreeOutcome.describe)
    print(outcome_table(outcomes), detection_curves(outcomes), summary_lines(outcomes), sep="\n\n")
    return 0


def _run_free(item: tuple[str, int]) -> FreeOutcome:
    return run_free(*item)
