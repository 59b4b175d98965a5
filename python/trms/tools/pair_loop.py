"""The pairs family: closing the loop through the rig for effects one log cannot tell apart.

Each case is a pair of explanations, one of them the hidden truth, and a seed. The loop is the
one of docs/design.md's measured example, run as a user runs it:

1. log 1 (:func:`first_log`): the truth simulated and measured by :func:`trms.data.synth.synthesize`
   on an input that does not separate the pair (the pair's :attr:`Pair.excitation`; the default
   multisine holds the main command within 1.2 +- 0.5 V, never below a dead zone of 0.12 V);
2. ``trms diagnose`` on log 1 alone (:func:`trms.pipeline.diagnose.diagnose`), classified by
   :func:`classify`;
3. ``trms design`` on log 1 (:func:`design_context`): from the report with ``--between`` when its
   alternatives hold both sides, else from the log with ``--between`` (both sides fitted to it);
   the design sees log 1 and its report only, never the truth;
4. log 2 (:func:`second_log`): the designed ``next_run.csv`` played with the same truth and a
   fresh noise seed (``trms synth --input``), when the design separates the pair (at least
   :func:`~trms.pipeline.design.plan.threshold` noise sigmas, what the joint diagnosis can tell
   apart on the run's held-out segment);
5. ``trms diagnose LOG1 LOG2`` (:func:`trms.pipeline.multilog.diagnose_logs`), classified by
   :func:`classify`.

Pairs (:data:`PAIRS`), each with both sides as the truth:

``deadzone_coulomb``
    ``input_deadzone`` (``u_dz_m = 0.12`` V) against ``rotor_coulomb_friction`` (``f_cm = 2.6e-3``
    N m): on a main command that stays above the dead zone both lower the main rotor's speed by
    about a constant.
``offset_cable_rest``
    ``sensor_offset`` on the yaw encoder (``phi_offset = 0.08`` rad) against a cable rest angle
    ``phi_0`` moved by the same 0.08 rad (a nominal parameter, :data:`trms.identify.discovery.nominal.PRIORS`,
    not a catalog effect). With the cable's linear spring ``-C_c (phi - phi_0)`` they are the same
    model under every input: in ``phi' = phi + d`` the yaw equation with rest ``phi_0`` and an
    offset ``d`` is the one with rest ``phi_0 + d`` and no offset (no other yaw or pitch term
    depends on ``phi`` itself while the end stops and the generic ``phi`` terms are off, and the
    initial yaw is fitted per log). The design's rivals are fitted to log 1
    (:func:`offset_rest_context`): the offset with the nominal rest angle, and the rest angle
    refitted without an offset. A design below its threshold is recorded as ``cannot_separate``
    without a joint diagnosis; the table is followed by the pair's equivalence note
    (:attr:`Pair.equivalent`). The design finds no separation (about 1e-10 sigmas): its refit
    frees the rival's start angles, so the rival rests where its own model rests.
``quadratic_stribeck``
    ``pitch_quadratic_drag`` (``c_dpsi = 3e-3``) against pitch ``stribeck_friction``
    (``f_spsi = 2e-3``, ``v_spsi = 0.05``): both extra pitch damping.

    python -m trms sweep --family pairs [--seeds N] [--jobs N] [--effects PAIR ...]

Every case runs in its own temporary folder, removed afterwards; its seeds are its own (log 1's
noise and excitation from the seed, log 2's from ``seed + SECOND_SEED``), so the table is the
same for any ``--jobs``. A case that raises is an ``error`` outcome with the reason. A log 1 on
which neither effect changes the fit (``trms design`` says "nothing to separate", exit 2) is
``cannot_separate`` at 0 sigmas, without a design: rivals that are both the baseline are one model
on every input.
"""

from __future__ import annotations

import dataclasses
import functools
import logging
import math
import statistics
import tempfile
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from trms.data.synth import SynthSpec, input_grid, synthesize, write_log
from trms.identify.discovery import select_nominal
from trms.identify.discovery.candidates import log_setting, nominal_param, nuisance_names
from trms.identify.discovery.shooting import converged_fit
from trms.identify.replay import make_replay
from trms.model.description import Value, default_parameters
from trms.model.rigs import DEFAULT_RIG, resolve_inputs
from trms.parallel import Engine, map_tasks

logger = logging.getLogger(__name__)

#: Log 1: 20 s at the rig's 100 Hz, as docs/design.md's measured example.
DURATION = 20.0
#: Log 2's seed is the case's seed plus this: fresh noise, never log 1's.
SECOND_SEED = 1000
#: Outcomes of a diagnosis (:func:`classify`).
TRUTH, RIVAL, AMBIGUOUS_TRUTH, AMBIGUOUS_RIVAL, OTHER = "truth", "rival", "ambiguous_truth", "ambiguous_rival", "other"
#: Joint outcomes when there is no joint diagnosis.
CANNOT_SEPARATE, ERROR = "cannot_separate", "error"
#: The rig's nominal cable rest angle [rad] (modelDescription.xml ``phi_0``).
PHI_0 = float(default_parameters()["phi_0"])
CABLE_SHIFT = 0.08  # rad


@dataclass(frozen=True)
class Side:
    """One explanation as the truth: a catalog ``effect`` with its parameter ``values``, or (``effect``
    None) a change of nominal parameters ``values`` (modelDescription.xml names)."""

    name: str
    effect: str | None
    values: Mapping[str, float]

    def spec_fields(self) -> dict[str, object]:
        """The :class:`SynthSpec` fields that simulate this truth."""
        if self.effect is None:
            return {"parameters": dict(self.values)}
        return {"effects": {self.effect: dict(self.values)}}


@dataclass(frozen=True)
class Pair:
    """Two explanations that one log on ``excitation`` cannot separate."""

    name: str
    sides: tuple[Side, Side]
    excitation: str = "multisine"
    duration: float = DURATION
    #: Why no input separates the pair, when none can (printed under the table: a joint answer
    #: is then a preference between equal fits, not a measurement).
    equivalent: str = ""

    def side(self, name: str) -> Side:
        return next(s for s in self.sides if s.name == name)

    def rival(self, name: str) -> Side:
        return next(s for s in self.sides if s.name != name)

    @property
    def effects(self) -> tuple[str, ...]:
        """The catalog effects of the pair (both, or one for a nominal rival)."""
        return tuple(s.effect for s in self.sides if s.effect is not None)


PAIRS: dict[str, Pair] = {p.name: p for p in (
    Pair("deadzone_coulomb", (Side("input_deadzone", "input_deadzone", {"u_dz_m": 0.12}),
                              Side("rotor_coulomb_friction", "rotor_coulomb_friction", {"f_cm": 2.6e-3}))),
    Pair("offset_cable_rest", (Side("sensor_offset", "sensor_offset", {"phi_offset": CABLE_SHIFT}),
                               Side("phi_0", None, {"phi_0": PHI_0 + CABLE_SHIFT})),
         equivalent="a yaw offset d with the cable at rest at phi_0 is the rest at phi_0 + d under every input "
                    "(linear cable, no other term in phi itself): no input separates them, "
                    "and no_significant_effect (the nominal phi_0 refitted) is the parsimonious reading of equal fits"),
    Pair("quadratic_stribeck", (Side("pitch_quadratic_drag", "pitch_quadratic_drag", {"c_dpsi": 3e-3}),
                                Side("stribeck_friction", "stribeck_friction", {"f_spsi": 2e-3, "v_spsi": 0.05}))),
)}
#: The sweep's cases: pair name -> pair (each case is a pair, a truth side and a seed).
CASES = PAIRS


@dataclass(frozen=True)
class PairTask:
    """One case: the pair, which side is the truth, the seed."""

    pair: str
    truth: str
    seed: int


@dataclass(frozen=True)
class PairOutcome:
    """What one case gave: log 1's verdict and its class, where the design's rivals came from,
    its separation [noise sigmas] (nan without a design) and signal family, the joint verdict
    and its class."""

    pair: str
    truth: str
    seed: int
    first_verdict: str
    first: str
    design_from: str
    separation: float
    useful: bool
    joint_verdict: str
    joint: str
    seconds: float
    error: str = ""
    stage_seconds: Mapping[str, float] = field(default_factory=dict)
    #: The designed run's signal family (``-`` without a design).
    family: str = "-"

    @property
    def answer(self) -> str:
        """What the loop leaves the user with: the joint diagnosis where a run was designed, else
        log 1's own (no run within the limits separates the pair further, so log 1's verdict
        stands, right or wrong)."""
        return self.first if self.joint == CANNOT_SEPARATE else self.joint

    def result(self) -> PairOutcome:
        """The outcome without its wall times: what must not depend on where it ran."""
        return dataclasses.replace(self, seconds=0.0, stage_seconds={})

    def describe(self) -> str:
        sep = "-" if math.isnan(self.separation) else f"{self.separation:.3g} sigma"
        sep += f" ({self.family})" if self.family != "-" else ""
        text = (f"{self.pair} truth {self.truth} seed {self.seed}: log 1 {self.first_verdict} ({self.first}); "
                f"design from {self.design_from} {sep}; joint {self.joint_verdict} ({self.joint}), "
                f"{self.seconds:.0f} s")
        return text + (f"; failed: {self.error}" if self.error else "")


def _named(report: Mapping[str, object]) -> list[str]:
    return [str(e["name"]) for e in report.get("effects") or []]  # type: ignore[union-attr]


def _sets(report: Mapping[str, object]) -> list[tuple[str, ...]]:
    return [tuple(a["names"]) for a in report.get("alternatives") or []]  # type: ignore[union-attr]


def classify(report: Mapping[str, object], truth: Side, rival: Side) -> str:
    """A diagnosis (report.json of ``trms diagnose``, one log or several) against the truth:

    * ``ambiguous_truth``: verdict ``ambiguous`` and the truth's effect in one of its sets
      (``alternatives``); ``ambiguous_rival``: ambiguous, the rival's effect in a set, not the truth's;
    * ``truth``: the truth named alone (its effect the only one; for a nominal change, verdict
      ``no_significant_effect``: the nominal refit explains the log); ``rival``: the rival so;
    * ``other``: anything else (another effect, several, ``unexplained_residual``)."""
    verdict = report.get("verdict")
    if verdict == "ambiguous":
        sets = _sets(report)
        if truth.effect is not None and any(truth.effect in s for s in sets):
            return AMBIGUOUS_TRUTH
        if rival.effect is not None and any(rival.effect in s for s in sets):
            return AMBIGUOUS_RIVAL
        return OTHER
    named = _named(report)
    for side, outcome in ((truth, TRUTH), (rival, RIVAL)):
        if side.effect is None and verdict == "no_significant_effect" and not named:
            return outcome
        if side.effect is not None and verdict == "effect_found" and named == [side.effect]:
            return outcome
    return OTHER


def _spec(pair: Pair, truth: Side, **fields: object) -> SynthSpec:
    return SynthSpec(**{"rig": DEFAULT_RIG, **truth.spec_fields(), **fields})  # type: ignore[arg-type]


def first_log(pair: Pair, truth: Side, seed: int, folder: Path) -> Path:
    """Log 1: ``truth`` on the pair's excitation, ``pair.duration`` s at the rig's rate (``trms synth``)."""
    spec = _spec(pair, truth, duration=pair.duration, excitation=pair.excitation, seed=seed)
    return write_log(synthesize(spec), folder / "log1.csv").log


def second_log(pair: Pair, truth: Side, seed: int, commands: Path, folder: Path) -> Path:
    """Log 2: the commands file played with the same ``truth`` and a fresh seed (``trms synth --input``)."""
    spec = _spec(pair, truth, excitation="input", input=str(commands), seed=seed + SECOND_SEED,
                 **input_grid(commands))
    return write_log(synthesize(spec), folder / "log2.csv").log


def offset_rest_context(path: Path):  # -> trms.pipeline.design.rivals.Context
    """The rivals of ``offset_cable_rest`` fitted to the log as ``design LOG --between`` fits two
    effects (:func:`trms.pipeline.design.rivals.from_log`): ``sensor_offset`` with the nominal
    parameters the log determines except ``phi_0`` (held at the rig's), and the nominal model
    with ``phi_0`` refitted in its place (the rival's "effect" parameter), without an offset."""
    from trms.pipeline.design.criterion import Rival
    from trms.pipeline.design.rivals import Context, _fit_effect, _load
    from trms.pipeline.diagnose import nominal_pool

    lg, log_dt = _load(path, DEFAULT_RIG)
    replay = make_replay(lg)
    nuisance = nuisance_names(log_setting(replay))
    chosen = [n for n in select_nominal(replay, replay.base, nominal_pool(replay), nuisance).chosen if n != "phi_0"]
    nominal = [nominal_param(n, float(replay.base[n])) for n in (*chosen, *nuisance)]
    baseline = converged_fit(replay, dict(replay.base), nominal)
    offset, _ = _fit_effect(replay, baseline.values, "sensor_offset", nominal, chosen)
    rest = converged_fit(replay, dict(baseline.values), [*nominal, nominal_param("phi_0", PHI_0)])
    values: dict[str, Value] = dict(rest.values)
    cable = Rival(("phi_0",), values, (nominal_param("phi_0", float(values["phi_0"])),),
                  tuple(nominal_param(n, float(values[n])) for n in chosen))
    logger.info("offset_cable_rest rivals: phi_offset %.4g, psi_offset %.4g; phi_0 %.4g",
                float(offset.values["phi_offset"]), float(offset.values["psi_offset"]), float(values["phi_0"]))
    return Context(replay.log, (offset, cable), replay.channels, replay.sigma,  # type: ignore[arg-type]
                   lg.config.multi_turn_yaw, str(path), log_dt)


def design_context(pair: Pair, log1: Path, report_dir: Path, report: Mapping[str, object]):
    """The design's rivals from what a user has after step 2, never the truth: the report with
    ``--between`` when its alternatives hold both effects, else the log with ``--between``
    (:func:`offset_rest_context` for a pair with a nominal side). Returns (context, where from)."""
    from trms.pipeline.design.rivals import from_log, from_report

    if len(pair.effects) < 2:
        return offset_rest_context(log1), "fitted rivals"
    sets = _sets(report)
    holders = [next((k for k, s in enumerate(sets) if e in s), None) for e in pair.effects]
    if report.get("verdict") == "ambiguous" and None not in holders and holders[0] != holders[1]:
        return from_report(report_dir, pair.effects), "report"
    return from_log(log1, pair.effects, resolve_inputs(DEFAULT_RIG)), "log"


def write_plan(plan, folder: Path) -> Path | None:  # (Design, Path)
    """``next_run.csv`` and design.json as ``trms design --out FOLDER/next_run.csv`` writes them
    (without design.png, which nothing here reads); the CSV only for a useful design (None otherwise)."""
    from trms.model import scenarios
    from trms.pipeline.design import files
    from trms.pipeline.design.plan import record

    folder.mkdir(parents=True, exist_ok=True)
    targets = files.check_targets(folder / "next_run.csv", [Path(plan.context.source)])
    if not plan.useful:
        files.write(targets, record(plan), None, None)
        return None
    dt = plan.context.log_dt
    commands = plan.family.sampled(plan.best.z, dt)
    files.write(targets, record(plan), files.csv_bytes(scenarios.grid(plan.family.duration, dt), commands), None)
    return targets.csv


def run_case(task: PairTask) -> PairOutcome:
    """The loop of the module's description for one case, in a temporary folder removed after it;
    a step that raises makes an ``error`` outcome that keeps what the steps before it found."""
    clock = time.perf_counter()
    seen: dict[str, object] = {}
    try:
        with tempfile.TemporaryDirectory(prefix=f"trms-pairs-{task.pair}-") as tmp:
            return _loop(task, Path(tmp), clock, seen)
    except Exception as exc:  # noqa: BLE001 -- recorded, logged with its traceback and counted
        return failed_outcome(task, clock, exc, seen)


def _loop(task: PairTask, folder: Path, clock: float, seen: dict[str, object]) -> PairOutcome:
    """Steps 1-5; ``seen`` receives each step's result as it comes (the outcome's fields)."""
    from trms.pipeline.design.plan import Options, default_limits, design
    from trms.pipeline.design.rivals import NothingToSeparate
    from trms.pipeline.diagnose import diagnose
    from trms.pipeline.multilog import diagnose_logs

    pair = PAIRS[task.pair]
    truth, rival = pair.side(task.truth), pair.rival(task.truth)
    stages: dict[str, float] = {}
    seen["stage_seconds"] = stages

    def lap(name: str, started: float) -> float:
        now = time.perf_counter()
        stages[name] = now - started
        return now

    log1 = first_log(pair, truth, task.seed, folder)
    started = time.perf_counter()
    first = diagnose(log1, folder / "report1", jobs=1).summary
    seen.update(first_verdict=str(first["verdict"]), first=classify(first, truth, rival))
    started = lap("diagnose", started)
    try:
        ctx, seen["design_from"] = design_context(pair, log1, folder / "report1", first)
    except NothingToSeparate as exc:  # neither effect shows on log 1: no design, as trms design says (exit 2)
        logger.info("%s truth %s seed %d: %s", task.pair, task.truth, task.seed, exc)
        seen.update(design_from="log", separation=0.0, useful=False, joint_verdict="-", joint=CANNOT_SEPARATE)
        return PairOutcome(task.pair, task.truth, task.seed, seconds=time.perf_counter() - clock,
                           **seen)  # type: ignore[arg-type]
    plan = design(ctx, default_limits(ctx), Options())  # type: ignore[arg-type]
    next_run = write_plan(plan, folder / "plan")
    started = lap("design", started)
    seen.update(separation=plan.separation if plan.best.score.feasible else math.nan, useful=plan.useful,
                family=plan.family.name)
    if next_run is None:
        seen.update(joint_verdict="-", joint=CANNOT_SEPARATE)
    else:
        log2 = second_log(pair, truth, task.seed, next_run, folder)
        joint = diagnose_logs([log1, log2], folder / "joint", jobs=1).summary
        seen.update(joint_verdict=str(joint["verdict"]), joint=classify(joint, truth, rival))
        lap("joint", started)
    return PairOutcome(task.pair, task.truth, task.seed, seconds=time.perf_counter() - clock,
                       **seen)  # type: ignore[arg-type]


def failed_outcome(task: PairTask, clock: float, exc: Exception,
                   seen: Mapping[str, object] | None = None) -> PairOutcome:
    """A case that raised, as an ``error`` outcome with the reason (counted, never the sweep's end),
    with the results of the steps that ran before (``seen``)."""
    logger.warning("%s truth %s seed %d failed: %s", task.pair, task.truth, task.seed, exc, exc_info=exc)
    fields: dict[str, object] = {"first_verdict": ERROR, "first": ERROR, "design_from": "-", "separation": math.nan,
                                 "useful": False, **(seen or {}), "joint_verdict": ERROR, "joint": ERROR}
    return PairOutcome(task.pair, task.truth, task.seed, seconds=time.perf_counter() - clock,
                       error=f"{type(exc).__name__}: {exc}", **fields)  # type: ignore[arg-type]


def tasks(names: Sequence[str] | None, seeds: int) -> list[PairTask]:
    """Every case of the chosen pairs, both sides as the truth, in the table's order."""
    chosen = [n for n in PAIRS if names is None or n in names]
    return [PairTask(n, side.name, s) for n in chosen for side in PAIRS[n].sides for s in range(seeds)]


def _percent(count: int, n: int) -> str:
    return f"{count} ({100 * count / n:.0f} %)"


def _count(group: Sequence[PairOutcome], field_name: str, *kinds: str) -> str:
    """How many of ``group`` have ``field_name`` among ``kinds``, and the percentage."""
    return _percent(sum(getattr(o, field_name) in kinds for o in group), len(group))


def outcome_table(outcomes: Sequence[PairOutcome]) -> str:
    """Per pair and truth side: cases; log 1 ambiguous with the truth in the set, and the truth
    named alone; the designed separation (median, min) and the designs below their threshold; the joint
    diagnosis naming the truth alone, the rival, staying ambiguous, other; failed cases; the loop's
    answer (:attr:`PairOutcome.answer`) naming the truth alone; the median time."""
    head = ("| pair | truth | n | log 1 ambiguous, truth in set | log 1 truth alone | separation median (min) "
            "[sigma] | cannot separate | joint: truth alone | joint: rival | joint: ambiguous | joint: other "
            "| failed | answer: truth alone | median time [s] |")
    lines = [head, "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for key in dict.fromkeys((o.pair, o.truth) for o in outcomes):
        group = [o for o in outcomes if (o.pair, o.truth) == key]
        n = len(group)
        seps = [o.separation for o in group if not math.isnan(o.separation)]
        sep = f"{statistics.median(seps):.3g} ({min(seps):.3g})" if seps else "-"

        count = functools.partial(_count, group)
        lines.append(f"| {key[0]} | {key[1]} | {n} | {count('first', AMBIGUOUS_TRUTH)} | {count('first', TRUTH)} | "
                     f"{sep} | {count('joint', CANNOT_SEPARATE)} | {count('joint', TRUTH)} | {count('joint', RIVAL)} | "
                     f"{count('joint', AMBIGUOUS_TRUTH, AMBIGUOUS_RIVAL)} | {count('joint', OTHER)} | "
                     f"{count('joint', ERROR)} | {count('answer', TRUTH)} | "
                     f"{statistics.median(o.seconds for o in group):.0f} |")
    return "\n".join(lines)


def run(names: Sequence[str] | None, seeds: int, engine: Engine) -> int:
    """The pairs family over ``seeds`` seeds per pair and truth side on ``engine``; prints the table."""
    outcomes = map_tasks(run_case, tasks(names, seeds), engine, label="pairs sweep", describe=PairOutcome.describe)
    for o in outcomes:
        logger.info("%s", o.describe())
    print(outcome_table(outcomes))
    notes = equivalence_notes(outcomes)
    if notes:
        print("\n" + notes)
    return 0


def equivalence_notes(outcomes: Sequence[PairOutcome]) -> str:
    """One line per pair of the outcomes that no input can separate (:attr:`Pair.equivalent`)."""
    names = [n for n in dict.fromkeys(o.pair for o in outcomes) if n in PAIRS and PAIRS[n].equivalent]
    return "\n".join(f"- {n}: equivalent in the model: {PAIRS[n].equivalent}" for n in names)
