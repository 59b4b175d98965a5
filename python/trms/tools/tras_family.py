"""The TRAS yaw family: short tail-rotor step logs as an Inteco TRAS records them, diagnosed with
the rig's profile (``--rig tras``).

Each log: the pitch clamped, the main rotor off, a tail PWM step from 0 at 1 s to a level that
turns the yaw several times (no cable, C_c = 0), 1 kHz, 5, 8 or 12 s long; the yaw on a
7200-count encoder (0.05 deg) with 2e-4 rad white noise, the tail speed on a tacho with 1 rad/s.
The truth is the TRAS profile with every nominal parameter of
:data:`trms.identify.discovery.nominal.PRIORS` drawn from its prior around the profile's value,
and a yaw friction an order below the paper's (``TRUE_F_VPHI``; a real TRAS yaw turned 641 deg
where the paper's friction allows a third of a turn). Cases: ``clean``; a once-per-turn yaw
torque ``a*sin(phi) + b*cos(phi)`` (a tilted or unbalanced base; the generic term's, outside the
catalog); quadratic yaw drag; Stribeck yaw friction; a tail rotor's Coulomb friction.

Each log goes through the whole loop of ``trms diagnose --rig tras`` (:func:`trms.pipeline.diagnose.run`:
thinning to 200 Hz, the profile, the PWM drive gain in the nominal pool, the nominal refit of
what the log determines, discovery) and is classified as the free family's
(:func:`trms.tools.free_sweep.classify`).

A TRAS user records several steps of one experiment. So each case is also run as three 8 s logs
of one rig, one step level each (:data:`LEVELS`, every log with its own noise), diagnosed together
as ``trms diagnose LOG LOG LOG --rig tras`` does (:mod:`trms.pipeline.multilog`: each log's own
diagnosis, then the joint fit of what they proposed, with the physical parameters shared), and
classified on the joint verdict (rows ``CASE:3x8s``).

    python -m trms sweep --family tras [--seeds N] [--effects NAME ...]
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from trms.data.logs import ExperimentConfig, Log
from trms.identify.discovery import Discovery
from trms.identify.replay import DEFAULT_FIT_FRACTION
from trms.model.description import Value, default_parameters
from trms.model.rigs import resolve_inputs, rig
from trms.parallel import Engine, map_tasks
from trms.progress import silent
from trms.runtime import core
from trms.tools.free_sweep import (
    FreeCase,
    FreeOutcome,
    classify_names,
    discovery_outcome,
    draw_nominal,
    failed_outcome,
    family,
    outcome_table,
)

RATE = 1000.0
DURATIONS = (5.0, 8.0, 12.0)
STEP_TIME = 1.0  # s
#: Tail PWM step levels by seed: both directions, each turning the yaw at least once in 5 s.
LEVELS = (-0.5, 0.4, -0.3)
CPR = 7200
NOISE = 2e-4  # rad
TACHO_NOISE = 1.0  # rad/s
#: The true yaw viscous friction [N m s/rad]: 15 x below the paper's 0.03, the profile's nominal.
TRUE_F_VPHI = 2e-3

CASES: dict[str, FreeCase] = {c.name: c for c in (
    FreeCase("clean"),
    FreeCase("per_turn", {"g_phi_sinphi": 3e-4, "g_phi_cosphi": 1.5e-4}, None),
    FreeCase("yaw_quadratic_drag", {"c_dphi": 1e-3}, ("yaw_quadratic_drag",)),
    FreeCase("stribeck_friction", {"f_sphi": 2e-3, "v_sphi": 0.1}, ("stribeck_friction",)),
    FreeCase("rotor_coulomb_friction", {"f_ct": 2e-4}, ("rotor_coulomb_friction",)),
)}


#: The several-step experiment: this many logs of STEPS_DURATION s, one level of LEVELS each.
STEPS = 3
STEPS_DURATION = 8.0


@dataclass(frozen=True)
class TrasTask:
    case: str
    seed: int
    duration: float
    #: Which level of LEVELS the step goes to, as an offset from the seed's (the several-step
    #: experiment's logs are 0, 1, 2), and whether the task is that experiment as a whole.
    level: int = 0
    steps: bool = False

    @property
    def name(self) -> str:
        return f"{self.case}:{STEPS}x{self.duration:g}s" if self.steps else f"{self.case}:{self.duration:g}s"


def truth(case: FreeCase, seed: int) -> dict[str, Value]:
    """The profile, its nominal values drawn from their priors (scaled from the paper's
    defaults onto the profile's), the true yaw friction and the case's effect."""
    profile = rig("tras").values()
    paper = default_parameters()
    drawn = {n: v * (float(profile[n]) / float(paper[n])) if n in profile and paper[n] else v
             for n, v in draw_nominal(seed).items()}
    drawn["f_vphi"] = TRUE_F_VPHI * drawn["f_vphi"] / float(paper["f_vphi"])
    return {**paper, **profile, **drawn, "lock_psi": True, **case.values}


def tras_log(task: TrasTask) -> tuple[Log, dict[str, Value]]:
    """The task's log (SI units, model signs: what the loader makes of the rig's file)."""
    case = CASES[task.case]
    values = truth(case, task.seed)
    t = np.arange(0.0, task.duration + 0.5 / RATE, 1.0 / RATE)
    u = np.zeros((t.size, 2))
    u[t >= STEP_TIME, 1] = LEVELS[(task.seed + task.level) % len(LEVELS)]
    result = core.simulate(t, u, values)
    rng = np.random.default_rng(task.seed + 1000 * DURATIONS.index(task.duration) + 100_000 * task.level)
    q = 2.0 * math.pi / CPR
    phi = q * np.round((result["phi"] + NOISE * rng.standard_normal(t.size)) / q)
    omega_t = result["omega_t"] + TACHO_NOISE * rng.standard_normal(t.size)
    config = ExperimentConfig(locked="pitch", multi_turn_yaw=True, units={"u_m": "pwm", "u_t": "pwm"})
    log = Log(t, {"u_m": u[:, 0], "u_t": u[:, 1], "phi": phi, "omega_t": omega_t},
              f"synthetic:tras:{task.case}:seed{task.seed}:{task.duration:g}s", config=config)
    return log, values


def _size(disc: Discovery) -> float:
    """The baseline's held-out excess over the noise on the yaw, in noise units."""
    ratios = disc.decision.get("baseline_holdout_noise_ratio") or {}
    r = float(ratios.get("phi", 1.0))  # type: ignore[union-attr]
    return math.sqrt(max(r * r - 1.0, 0.0))


def run_task(task: TrasTask) -> FreeOutcome:
    from trms.pipeline.diagnose import StageTimes, analyse

    if task.steps:
        return run_steps(task)
    clock = time.perf_counter()
    try:
        log, _ = tras_log(task)
        disc = analyse(log, DEFAULT_FIT_FRACTION, 3, silent, StageTimes(), resolve_inputs("tras")).discovery
    except Exception as exc:  # noqa: BLE001 -- recorded, logged with its traceback and counted
        return failed_outcome(task.name, task.seed, clock, exc)
    return discovery_outcome(task.name, task.seed, CASES[task.case], disc, _size(disc), clock)


def run_steps(task: TrasTask) -> FreeOutcome:
    """The several-step experiment: STEPS logs of one truth, each diagnosed, then decided jointly
    (:func:`trms.identify.joint_choice.choose` on :func:`trms.pipeline.multilog.proposal`)."""
    from trms.identify.joint_choice import choose
    from trms.pipeline.diagnose import StageTimes, analyse
    from trms.pipeline.multilog import proposal

    clock = time.perf_counter()
    try:
        resolved = resolve_inputs("tras")
        logs = [tras_log(TrasTask(task.case, task.seed, task.duration, level))[0] for level in range(STEPS)]
        analyses = [analyse(lg, DEFAULT_FIT_FRACTION, 3, silent, StageTimes(), resolved) for lg in logs]
        choice = choose([a.replay for a in analyses], proposal(analyses, []))
    except Exception as exc:  # noqa: BLE001 -- recorded, logged with its traceback and counted
        return failed_outcome(task.name, task.seed, clock, exc)
    named = choice.chosen.names  # the nominal model's, (), when nothing is accepted
    alternatives = tuple(f.names for f in (choice.chosen, *choice.rivals)) if choice.verdict == "ambiguous" else ()
    return FreeOutcome(task.name, task.seed, choice.verdict, named, alternatives,
                       max(_size(a.discovery) for a in analyses),
                       classify_names(CASES[task.case], choice.verdict, named, [set(x) for x in alternatives]),
                       time.perf_counter() - clock)


def run(names: Sequence[str] | None, seeds: int, engine: Engine) -> int:
    """The family over ``seeds`` seeds per case and duration; prints the outcome table, one row
    per case and duration."""
    chosen = [n for n in CASES if names is None or n in names]
    tasks = [TrasTask(n, s, d) for n in chosen for d in DURATIONS for s in range(seeds)]
    tasks += [TrasTask(n, s, STEPS_DURATION, steps=True) for n in chosen for s in range(seeds)]
    outcomes = map_tasks(run_task, tasks, engine, label="tras sweep", describe=FreeOutcome.describe)
    print(outcome_table(outcomes))
    print()
    print(summary_lines(outcomes))
    return 0


def summary_lines(outcomes: Sequence[FreeOutcome]) -> str:
    """Right answers (the effect named, inside an ambiguous pair, or the generic term for the
    per-turn torque), wrong single names and false effects on clean logs."""
    def count(kinds: tuple[str, ...], fam: str | None = None) -> str:
        xs = [o for o in outcomes if fam is None or family(o.case).startswith(f"{fam}:")]
        return f"{sum(o.outcome in kinds for o in xs)} of {len(xs)}" if xs else "-"

    return "\n".join([
        ("- right (named, inside an ambiguous pair, or generic for per_turn): "
         f"{count(('right', 'ambiguous_right', 'generic', 'clean_ok'))}"),
        f"- a wrong single name or a catalog name for per_turn: {count(('wrong', 'catalog_name'))}",
        f"- clean logs: a false effect {count(('false_effect',), 'clean')}, "
        f"no_significant_effect {_verdicts(outcomes, 'clean', 'no_significant_effect')}",
    ])


def _verdicts(outcomes: Sequence[FreeOutcome], fam: str, verdict: str) -> str:
    xs = [o for o in outcomes if family(o.case).startswith(f"{fam}:")]
    return f"{sum(o.verdict == verdict for o in xs)} of {len(xs)}" if xs else "-"
