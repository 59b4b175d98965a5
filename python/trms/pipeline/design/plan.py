"""``trms design``: the next rig run that best tells two explanations apart.

1. the rivals (:mod:`~trms.pipeline.design.rivals`): from a report's alternatives, or two effects fitted to a log;
2. their separation on the log's own input, the reference;
3. the search (:mod:`~trms.pipeline.design.search`) over the held levels and the multisines
   (:mod:`~trms.pipeline.design.signal`, both or one) within the limits
   (:mod:`~trms.pipeline.design.limits`), screening each candidate with a short refit (SCREEN_NFEV
   iterations) of the same parameters as the full criterion's;
4. the full criterion (effects' and nominal parameters refitted, :mod:`~trms.pipeline.design.criterion`)
   on the FINALISTS best candidates, the best of which is the design;
5. the files (:mod:`~trms.pipeline.design.files`): the CSV only when the design separates the
   rivals by at least :func:`threshold` noise sigmas (what the joint diagnosis can tell apart).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from trms.identify.discovery.scoring import ACCEPT_Z
from trms.identify.replay import DEFAULT_FIT_FRACTION
from trms.model import scenarios
from trms.pipeline.design import files
from trms.pipeline.design.criterion import REFIT_NFEV, Refit, log_start, outputs, run, separation
from trms.pipeline.design.figure import Picture, plot
from trms.pipeline.design.limits import Limits, default_ranges
from trms.pipeline.design.rivals import UNSEEN_Z, Context
from trms.pipeline.design.search import Score, Search, Space, optimise
from trms.pipeline.design.signal import Family, chosen, families
from trms.progress import ProgressEvent, Reporter, Stage, silent
from trms.runtime import core
from trms.runtime.rest import rest_state

logger = logging.getLogger(__name__)

#: A design is worth running when the joint diagnosis of the logs and the designed run can tell
#: the rivals apart on the run's held-out segment (:func:`threshold`). Where the two predictions
#: differ by D noise sigmas RMS over N held-out samples and channels, the held-out MSE gap is D^2
#: and its sampling standard error 2 D / sqrt(N) (the cross term 2 e d of the noise e with the
#: difference d; the noise's own mean square cancels between two models of one log), so the gap
#: reaches the discovery's ACCEPT_Z standard errors at D = 2 ACCEPT_Z / sqrt(N). MARGIN doubles
#: that: the fitted parameters' estimation error adds to the standard error
#: (:func:`trms.identify.discovery.scoring.gap_z`), and the refitted difference need not be spread
#: evenly over the run. A 20 s run at 100 Hz on two channels needs 0.3 sigmas.
MARGIN = 2.0


def threshold(samples: int, channels: int, fit_fraction: float = DEFAULT_FIT_FRACTION) -> float:
    """The separation [noise sigmas RMS] a designed run of ``samples`` samples on ``channels``
    channels must reach to be worth running (see MARGIN)."""
    held_out = max((1.0 - fit_fraction) * samples * channels, 1.0)
    return MARGIN * 2.0 * ACCEPT_Z / math.sqrt(held_out)


#: Least-squares iterations of the screening refit, which frees the effects' and the refitted
#: nominal parameters as the full criterion does. A refit of the effects' parameters alone misleads
#: the search where the nominal ones absorb the difference: on the quadratic drag against the
#: Stribeck friction (docs/design.md) it screened 13.1 sigmas on the multisine it chose, where the
#: full criterion found 0.22; screened with the nominal parameters at 5 iterations, the search
#: found 3.1 (both families) and 5.5 (multisines alone), and its screen was within 3 % of the
#: full criterion there (on a dead zone against the Coulomb friction it still overstated the full
#: criterion by up to a factor 1.9: the finalists' full criterion is what design.json reports).
SCREEN_NFEV = 5
#: Candidates of the search given the full criterion.
FINALISTS = 3


@dataclass(frozen=True)
class Options:
    segments: int = 4
    starts: int = 8
    evaluations: int = 40
    seed: int = 0
    #: ``levels``, ``multisine``, or ``auto``: the search draws from both.
    signal: str = "auto"


@dataclass
class Evaluated:
    """A candidate input under both rivals: its family and point, the commands, their predictions,
    the criterion's refits."""

    family: Family
    z: np.ndarray
    u: np.ndarray
    predictions: tuple[np.ndarray, np.ndarray]
    score: Score
    refits: tuple[Refit, Refit] | None = None


@dataclass
class Design:
    """What :func:`design` found; ``useful`` when the best separation reaches :attr:`threshold`."""

    context: Context
    limits: Limits
    options: Options
    on_log: tuple[Refit, Refit]
    best: Evaluated
    search: Search
    seconds: float = 0.0
    finalists: list[float] = field(default_factory=list)

    @property
    def family(self) -> Family:
        """The signal family of the design."""
        return self.best.family

    @property
    def separation(self) -> float:
        return self.best.score.separation

    @property
    def threshold(self) -> float:
        """The separation this run needs to be worth running (:func:`threshold`)."""
        return threshold(len(self.family.t), len(self.context.channels))

    @property
    def useful(self) -> bool:
        return self.best.score.feasible and self.separation >= self.threshold

    @property
    def log_separation(self) -> float:
        return self.context.criterion(self.on_log)


Rests = tuple[Mapping[str, float], Mapping[str, float]]


def rests(ctx: Context) -> Rests:
    """Each rival's state at rest, where a designed run starts when it is the true one."""
    return rest_state(ctx.rivals[0].values), rest_state(ctx.rivals[1].values)


def evaluate(ctx: Context, family: Family, limits: Limits, starts: Rests, z: np.ndarray, *, nominal: bool,
             max_nfev: int, refit: bool = True) -> Evaluated:
    """Both rivals from their ``starts`` (at rest) on the candidate ``z``; the criterion when
    both stay within the limits and ``refit`` is asked for (without it, the score's separation is 0)."""
    a, b = ctx.rivals
    t, u = family.t, family.commands(z)
    try:
        runs = (run(a.values, starts[0], t, u), run(b.values, starts[1], t, u))
    except core.CoreError as exc:
        logger.info("a candidate failed to simulate (%s): infeasible", exc)
        return Evaluated(family, z, u, (np.empty(0), np.empty(0)), Score(0.0, np.inf))
    violation = max(limits.violation(r["psi"], r["phi"]) for r in runs)
    predictions = (outputs(runs[0], ctx.channels), outputs(runs[1], ctx.channels))
    if violation > 0.0 or not refit:
        return Evaluated(family, z, u, predictions, Score(0.0, violation))
    refits = separation(a, b, starts, predictions, t, u, ctx.channels, ctx.sigma, nominal=nominal, max_nfev=max_nfev)
    return Evaluated(family, z, u, predictions, Score(ctx.criterion(refits), 0.0), refits)


def on_log_input(ctx: Context) -> tuple[Refit, Refit]:
    """The criterion on the log's own input, each direction from the true rival's fitted start."""
    a, b = ctx.rivals
    t, u = ctx.log.time, ctx.u
    starts = (log_start(a.values), log_start(b.values))
    predictions = (outputs(run(a.values, starts[0], t, u), ctx.channels),
                   outputs(run(b.values, starts[1], t, u), ctx.channels))
    return separation(a, b, starts, predictions, t, u, ctx.channels, ctx.sigma)


def default_limits(ctx: Context) -> Limits:
    """The limits ``trms design`` takes without options: +-u_max on both commands, the rig's pitch
    and cable ranges less the safety margin, the log's duration."""
    values = ctx.rivals[0].values
    u_max = float(values["u_max"])
    pitch, yaw = default_ranges(values, ctx.multi_turn_yaw)
    return Limits((u_max, u_max), pitch, yaw, float(ctx.log.time[-1] - ctx.log.time[0]))


def design(ctx: Context, limits: Limits, options: Options, progress: Reporter | None = None) -> Design:
    """The input within ``limits`` that maximises the criterion (see the module)."""
    emit = progress or silent
    clock = time.perf_counter()
    drawn = families(options.signal, options.segments, limits.duration, ctx.log.dt, limits.u_max)
    on_log = on_log_input(ctx)
    emit(ProgressEvent(Stage.DESIGN, f"on the log's own input the rivals are {ctx.criterion(on_log):.3g} "
                                     "noise sigmas apart after the refit"))

    starts = rests(ctx)

    search = optimise([space(ctx, family, limits, starts) for family in drawn], starts=options.starts,
                      evaluations=options.evaluations, seed=options.seed, progress=emit)
    leaders = search.leaders(FINALISTS) or [(search.best_space, search.best_z)]
    emit(ProgressEvent(Stage.DESIGN, f"the full criterion (nominal parameters refitted too) on the best "
                                     f"{len(leaders)} candidates"))
    finals = [evaluate(ctx, drawn[k], limits, starts, z, nominal=True, max_nfev=REFIT_NFEV)  # type: ignore[arg-type]
              for k, z in leaders]
    best = max(finals, key=lambda e: e.score.value)
    return Design(ctx, limits, options, on_log, best, search, time.perf_counter() - clock,
                  [e.score.value for e in finals])


def space(ctx: Context, family: Family, limits: Limits, starts: Rests) -> Space:
    """The search's view of one family: screened with a short refit (SCREEN_NFEV)."""

    def screen(z: np.ndarray) -> Score:
        return evaluate(ctx, family, limits, starts, z, nominal=True, max_nfev=SCREEN_NFEV).score

    def violation(z: np.ndarray) -> float:
        return evaluate(ctx, family, limits, starts, z, nominal=False, max_nfev=0, refit=False).score.violation

    return Space(family.name, family.dimension, screen, violation, family.towards_rest)


def _finite(value: float | None) -> float | None:
    """A number for JSON: None for a missing or non-finite one (a candidate that failed to simulate)."""
    return value if value is not None and math.isfinite(value) else None


def _criterion_text(ctx: Context) -> str:
    left = ("the RMS difference, in noise sigmas, left after refitting the other's effect and nominal "
            "parameters to the true one's prediction")
    if ctx.unseen:
        return (f"T-optimal for effects the log does not show: the log shows neither {' nor '.join(ctx.unseen)}, so "
                f"each is taken at the magnitude the log would have shown at {UNSEEN_Z:g} standard errors; the "
                f"criterion is the max over A and B true of {left} (a rival no run shows at its limit would make "
                "the min zero on every input)")
    if ctx.nested is None:
        return f"T-optimal: min over A and B true of {left}"
    nested, larger = ctx.rivals[ctx.nested].label, ctx.rivals[1 - ctx.nested].label
    return (f"T-optimal for nested rivals: {nested} fits the log as the baseline does (its effect adds nothing), "
            f"so it is nested in {larger}, which reproduces it by switching its effect off; the criterion is "
            f"{left}, with {larger} true")


def record(d: Design) -> dict[str, object]:
    """design.json's content (the file hashes are added by :func:`trms.pipeline.design.files.write`)."""
    a, b = d.context.rivals
    best = d.best
    return {
        "source": d.context.source,
        "log": d.context.log.source,
        "useful": d.useful,
        "threshold_sigma": d.threshold,
        "separation_sigma": best.score.separation if best.score.feasible else None,
        "log_input_separation_sigma": _finite(d.log_separation),
        "criterion": _criterion_text(d.context),
        "alternatives": [{"names": list(r.names), "parameters": {p.name: float(r.values[p.name]) for p in r.effect},
                          "nominal": {p.name: float(r.values[p.name]) for p in r.nominal}} for r in (a, b)],
        "channels": list(d.context.channels),
        "noise_sigma": dict(zip(d.context.channels, map(float, d.context.sigma))),
        "refits": [r.to_dict() for r in best.refits] if best.refits else [],
        "log_input_refits": [r.to_dict() for r in d.on_log],
        "limits": d.limits.to_dict(),
        "signal": {**d.family.describe(best.z), "searched": list(chosen(d.options.signal)),
                   "dt": d.family.dt, "file_dt": d.context.log_dt},
        "optimiser": {"method": "seeded random starts taking the families in turn, then bounded Nelder-Mead "
                                "in the best start's family, screened with a short refit; the full criterion "
                                "on the finalists",
                      "seed": d.options.seed, "starts": d.options.starts, "budget": d.options.evaluations,
                      "evaluations": d.search.evaluations, "stopped": d.search.stopped,
                      "screen_best_sigma": _finite(d.search.best.value if d.search.best else None),
                      "finalists_sigma": [_finite(v) for v in d.finalists], "seconds": d.seconds},
    }


def picture(d: Design) -> Picture:
    """design.png's content; B refitted to A is the criterion's first direction, from A's rest."""
    a, b = d.context.rivals
    t, u = d.family.t, d.best.u
    refitted = None
    if d.best.refits is not None:
        values = {**b.values, **d.best.refits[0].values}
        refitted = outputs(run(values, rest_state(a.values), t, u), d.context.channels)
    return Picture(t, u, d.context.channels, d.context.sigma, (a.label, b.label), d.best.predictions, refitted,
                   {"psi": d.limits.pitch, "phi": d.limits.yaw}, d.separation, d.log_separation)


def write(d: Design, targets: files.Targets) -> None:
    """The files of the design; without a useful one, design.json alone."""
    if not d.useful:
        files.write(targets, record(d), None, None)
        return
    dt = d.context.log_dt
    t = scenarios.grid(d.family.duration, dt)
    files.write(targets, record(d), files.csv_bytes(t, d.family.sampled(d.best.z, dt)), plot(picture(d)))
