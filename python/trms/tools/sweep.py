"""Detection-rate and false-discovery sweep of :func:`trms.identify.discovery.discover`.

For every catalog effect (and clean logs) and two noise levels, synthetic logs over many seeds
are generated with :func:`synthetic_log` (the C core, encoder quantisation and white noise) and
discovered; the table gives, per effect and noise level, how often the effect is named first
(detection rate), how often a clean log is reported with an effect (false-discovery rate), and
the median relative held-out RMSE improvement of the accepted model.

    python -m trms sweep [--seeds N] [--jobs N] [--scheduler S] [--quick] [--effects NAME ...]
    python -m trms sweep --null-size [--seeds N]
    python -m trms sweep --family free|tras|pairs|rates [--seeds N] [--jobs N] [--effects NAME ...]

The logs run through :func:`trms.parallel.map_tasks`: a process pool by default, ``--scheduler
local`` a Dask LocalCluster, ``--scheduler tcp://HOST:8786`` a Dask cluster. Every log's seed is
its own (the case, seed index and noise level name it), so the table is the same whatever runs it.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import math
import statistics
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from trms.data.logs import ExperimentConfig, Log
from trms.errors import TrmsError
from trms.identify.discovery import VERDICT_ALPHA, Discovery, discover, holdout_reports, noise_verdicts
from trms.identify.replay import Replay, make_replay, steady_rotor_speed
from trms.model import effects, scenarios
from trms.parallel import Engine, engine_from, map_tasks
from trms.parallel import add_arguments as engine_arguments
from trms.runtime import core
from trms.tools import free_sweep, tras_family

log = logging.getLogger(__name__)

#: Encoder resolution of the synthetic logs (counts per revolution) and the two noise levels [rad].
CPR = 4096
NOISE_LEVELS = (2e-4, 1e-3)
#: Length of the synthetic logs [s].
DURATION = 30.0
CLEAN = "clean"


@dataclass(frozen=True)
class Case:
    """A synthetic experiment: the true parameters beyond the defaults, the clamp, the input."""

    name: str
    values: Mapping[str, float | int | bool]
    locked: str | None = None
    excitation: str = "multisine"
    nominal: tuple[str, ...] = ("f_vpsi", "f_vphi")
    expected: str | None = None  # effect the discovery should name first
    extra: Mapping[str, float] = field(default_factory=dict)


def _declared_cases() -> tuple[Case, ...]:
    """The sweep cases of the effect registry: one observable configuration per catalog effect
    (axis, input and magnitude chosen so that the effect shows above the encoder quantum), and the
    generic term's structure outside the catalog, which no catalog name is expected to explain."""
    return tuple(Case(c.name or e.name, dict(c.values), c.locked, c.excitation, c.nominal,
                      e.name if c.expected else None)
                 for e in effects.EFFECTS for c in e.sweep)


#: A clean log, then the registry's cases in catalog order.
CASES: dict[str, Case] = {c.name: c for c in (Case(CLEAN, {}), *_declared_cases())}
#: The structure outside the catalog (a linear pitch spring: only the generic term g_psi_psi represents it).
OUT_OF_CATALOG = next(c.name for c in CASES.values() if c.name != CLEAN and c.expected is None)


class SweepError(TrmsError, ValueError):
    """A sweep option is invalid."""


def _inputs(excitation: str, duration: float, dt: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    if excitation == "multisine":
        sc = scenarios.multisine(duration, dt, seed=seed + 1)
    else:
        sc = getattr(scenarios, excitation)(duration, dt)
    return sc.t, sc.u


def true_run(case: Case, seed: int, duration: float = DURATION,
             dt: float = 0.01) -> tuple[np.ndarray, core.CoreResult]:
    """The inputs and the noise-free C-core simulation behind :func:`synthetic_log` (rotors at
    steady state for the first command, as the replay assumes)."""
    t, u = _inputs(case.excitation, duration, dt, seed)
    return u, simulate_truth(case, t, u)


def simulate_truth(case: Case, t: np.ndarray, u: np.ndarray) -> core.CoreResult:
    """The case's true model on the inputs ``u`` held on the grid ``t``."""
    locks = {"lock_psi": case.locked in ("pitch", "both"), "lock_phi": case.locked in ("yaw", "both")}
    truth: dict[str, float | int | bool] = {**locks, **case.values}
    truth["omega_m_start"] = steady_rotor_speed(truth, float(u[0, 0]), "m")
    truth["omega_t_start"] = steady_rotor_speed(truth, float(u[0, 1]), "t")
    return core.simulate(t, u, truth)


def synthetic_log(case: Case, seed: int, noise: float, duration: float = DURATION, dt: float = 0.01) -> Log:
    """A log of ``case``: C-core simulation, white noise of ``noise`` rad, CPR quantisation."""
    return measured_log(case, seed, noise, *true_run(case, seed, duration, dt))


def measured_log(case: Case, seed: int, noise: float, u: np.ndarray, result: core.CoreResult) -> Log:
    """The log a rig would record of the run ``true_run`` gave: noise, then the encoder."""
    t = result.t
    rng = np.random.default_rng(seed)
    q = 2.0 * math.pi / CPR
    channels: dict[str, np.ndarray] = {"u_m": u[:, 0].copy(), "u_t": u[:, 1].copy()}
    for angle, held in (("psi", "pitch"), ("phi", "yaw")):
        if case.locked in (held, "both"):
            continue
        channels[angle] = q * np.round((result[angle] + noise * rng.standard_normal(t.size)) / q)
    return Log(t, channels, f"synthetic:{case.name}:seed{seed}:noise{noise:g}",
               config=ExperimentConfig(locked=case.locked))


def synthetic_replay(case: Case, seed: int, noise: float, duration: float = DURATION) -> Replay:
    return make_replay(synthetic_log(case, seed, noise, duration))


NULL_LEVELS = (0.05, 0.01, 0.001)


def null_size(seeds: int, noise: float, duration: float = DURATION) -> dict[str, list[float]]:
    """How often each residual test rejects a residual that *is* measurement error: clean logs
    diagnosed with their true model (no fit), so every rejection is a false alarm.  Per test,
    the fraction of p-values below each of NULL_LEVELS over all channels; under "verdict", the
    fraction of logs the family-wise verdict test (``discovery.VERDICT_ALPHA``) calls
    inconsistent."""
    case = CASES[CLEAN]
    p_values: dict[str, list[float]] = {}
    inconsistent = 0
    for seed in range(seeds):
        u, result = true_run(case, seed, duration)
        replay = make_replay(measured_log(case, seed, noise, u, result))
        reports = holdout_reports(replay, np.column_stack([result[c] for c in replay.channels]))
        inconsistent += not all(noise_verdicts(reports))
        for rep in reports:
            p_values.setdefault("whiteness", []).append(rep.whiteness.p_value)
            for c in rep.cross_correlations.values():
                p_values.setdefault(f"cross-correlation with {c.name}", []).append(c.p_value)
            for b in rep.binned.values():
                p_values.setdefault(f"binned vs {b.name}", []).append(b.p_zero)
    out = {name: [float(np.mean(np.array(ps) < a)) for a in NULL_LEVELS] for name, ps in p_values.items()}
    out["verdict"] = [inconsistent / seeds]
    return out


def null_table(sizes: Mapping[float, Mapping[str, Sequence[float]]], seeds: int) -> str:
    head = " | ".join(f"p < {a:g}" for a in NULL_LEVELS)
    lines = [f"| test | noise [rad] | logs | {head} |", "|---|---|---|" + "---|" * len(NULL_LEVELS)]
    for noise, rows in sizes.items():
        for name, fractions in rows.items():
            if name == "verdict":
                name = f"verdict test (family-wise {100 * VERDICT_ALPHA:g} %)"
            cells = " | ".join([f"{100 * f:.1f} %" for f in fractions] + ["-"] * (len(NULL_LEVELS) - len(fractions)))
            lines.append(f"| {name} | {noise:g} | {seeds} | {cells} |")
    return "\n".join(lines)


@dataclass(frozen=True)
class Outcome:
    case: str
    noise: float
    seed: int
    verdict: str
    first: str | None
    improvement: float
    seconds: float

    def result(self) -> Outcome:
        """The outcome without its wall time: what must not depend on where it ran."""
        return dataclasses.replace(self, seconds=0.0)

    def describe(self) -> str:
        return (f"{self.case} noise {self.noise:g} seed {self.seed}: {self.verdict}"
                f"{' (' + self.first + ')' if self.first else ''}, {self.seconds:.1f} s")


def run_case(case: Case, seed: int, noise: float, duration: float = DURATION) -> tuple[Outcome, Discovery]:
    replay = synthetic_replay(case, seed, noise, duration)
    clock = time.perf_counter()
    disc = discover(replay, nominal=case.nominal)
    seconds = time.perf_counter() - clock
    first = disc.effects[0].name if disc.effects else None
    improvement = _improvement(disc)
    return Outcome(case.name, noise, seed, disc.verdict, first, improvement, seconds), disc


def _improvement(disc: Discovery) -> float:
    """Relative held-out RMSE improvement of the refitted model over the baseline (pooled)."""
    before = disc.refit.get("holdout_rmse_baseline")
    after = disc.refit.get("holdout_rmse")
    if not isinstance(before, Mapping) or not isinstance(after, Mapping):
        return 0.0
    b = math.sqrt(sum(v * v for v in before.values()))
    a = math.sqrt(sum(v * v for v in after.values()))
    return 1.0 - a / b if b > 0 else 0.0


@dataclass(frozen=True)
class Row:
    effect: str
    noise: float
    runs: int
    detection_rate: float | None
    false_discovery_rate: float
    median_improvement: float
    median_seconds: float


def summarise(outcomes: Sequence[Outcome]) -> list[Row]:
    rows = []
    keys = sorted({(o.case, o.noise) for o in outcomes}, key=lambda k: (list(CASES).index(k[0]), k[1]))
    for name, noise in keys:
        group = [o for o in outcomes if o.case == name and o.noise == noise]
        expected = CASES[name].expected
        detection = (sum(o.first == expected for o in group) / len(group)) if expected else None
        false = sum(_false_discovery(CASES[name], o) for o in group) / len(group)
        rows.append(Row(name, noise, len(group), detection, false,
                        statistics.median(o.improvement for o in group),
                        statistics.median(o.seconds for o in group)))
    return rows


def _false_discovery(case: Case, o: Outcome) -> bool:
    """A clean log reported with an effect; an out-of-catalog log reported as a catalog effect;
    a catalog log whose first effect is another catalog name."""
    if case.name == CLEAN:
        return o.verdict != "no_significant_effect"
    if case.expected is None:
        return o.first is not None and o.first != "generic_term"
    return o.first is not None and o.first != case.expected


def table(rows: Sequence[Row], timed: bool = True) -> str:
    """The sweep's table; ``timed=False`` leaves out the wall times (what two runs must share)."""
    lines = ["| effect | noise [rad] | runs | detection rate | false-discovery rate "
             "| median held-out improvement |" + (" median time [s] |" if timed else ""),
             "|---|---|---|---|---|---|" + ("---|" if timed else "")]
    for r in rows:
        det = "-" if r.detection_rate is None else f"{100 * r.detection_rate:.0f} %"
        lines.append(f"| {r.effect} | {r.noise:g} | {r.runs} | {det} | {100 * r.false_discovery_rate:.0f} % | "
                     f"{100 * r.median_improvement:.0f} % |" + (f" {r.median_seconds:.1f} |" if timed else ""))
    return "\n".join(lines)


def add_arguments(ap: argparse.ArgumentParser) -> None:
    """The sweep's options, for ``python -m trms sweep`` (see :func:`run`)."""
    ap.add_argument("--seeds", type=int, default=20, help="seeds per effect and noise level (default 20)")
    ap.add_argument("--effects", nargs="*", default=None, help=f"cases (default all): {', '.join(CASES)}")
    ap.add_argument("--noise", type=float, nargs="*", default=list(NOISE_LEVELS), help="noise levels [rad]")
    ap.add_argument("--duration", type=float, default=DURATION, help=f"log length [s] (default {DURATION:g})")
    engine_arguments(ap, "worker processes of the pool or the LocalCluster (default: one per core)")
    ap.add_argument("--null-size", action="store_true",
                    help="instead: how often each residual test rejects clean logs against their true model")
    ap.add_argument("--quick", action="store_true",
                    help="tiny run: 2 seeds, clean and one 1-DOF effect, one noise level, 20 s logs")
    ap.add_argument("--family", choices=("registry", "free", "tras", "pairs", "rates"), default="registry",
                    help="registry: the effect registry's 1-DOF-style cases (default); free: free 2-DOF logs "
                         "with every nominal parameter uncertain (trms.tools.free_sweep); tras: short 1 kHz "
                         "tail-step yaw logs of an Inteco TRAS, diagnosed with --rig tras (trms.tools.tras_family); pairs: "
                         "effects one log cannot separate, each side the truth, through diagnose, design, the "
                         "designed run and the joint diagnosis (trms.tools.pair_loop); rates: clean 60 s logs at "
                         "200, 500 and 1000 Hz through the whole diagnosis (trms.tools.rate_family)")


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="trms sweep", description=__doc__.split("\n\n")[0])
    add_arguments(ap)
    return ap


def run(args: argparse.Namespace) -> int:
    """Run the sweep the options describe and print the table; 0 on success."""
    if args.family in ("free", "tras", "pairs", "rates"):
        from trms.tools import pair_loop, rate_family

        module = {"free": free_sweep, "tras": tras_family, "pairs": pair_loop, "rates": rate_family}[args.family]
        unknown = [n for n in args.effects or () if n not in module.CASES
                   and n not in {free_sweep.family(c) for c in module.CASES}]
        if unknown:
            raise SweepError(f"unknown {args.family} case {unknown[0]!r}; cases: {', '.join(module.CASES)}")
        if args.seeds < 1:
            raise SweepError("--seeds must be >= 1")
        return module.run(args.effects, args.seeds, engine_from(args))
    names = args.effects or list(CASES)
    seeds, noises, duration = args.seeds, args.noise, args.duration
    if args.quick:
        names, seeds, noises, duration = [CLEAN, "stribeck_friction"], 2, noises[:1], 20.0
    unknown = [n for n in names if n not in CASES]
    if unknown:
        raise SweepError(f"unknown case {unknown[0]!r}; cases: {', '.join(CASES)}")
    if seeds < 1:
        raise SweepError(f"--seeds must be >= 1, got {seeds}")
    if args.null_size:
        print(null_table({noise: null_size(seeds, noise, duration) for noise in noises}, seeds))
        return 0
    engine = engine_from(args)
    print(table(summarise(sweep(tasks(names, seeds, noises, duration), engine))))
    return 0


#: One log of the sweep: case name, seed, noise level [rad], duration [s].
Task = tuple[str, int, float, float]


def tasks(names: Sequence[str], seeds: int, noises: Sequence[float], duration: float = DURATION) -> list[Task]:
    """The sweep's logs, in the table's order."""
    return [(name, seed, noise, duration) for name in names for noise in noises for seed in range(seeds)]


def sweep(runs: Sequence[Task], engine: Engine, task: Callable[[Task], Outcome] | None = None) -> list[Outcome]:
    """The outcome of every log of ``runs`` on ``engine``, in the order of ``runs`` (``task``
    replaces :func:`outcome`, e.g. to wrap it)."""
    return map_tasks(task or outcome, runs, engine, label="sweep", describe=Outcome.describe)


def outcome(run: Task) -> Outcome:
    """The outcome of one log of the sweep."""
    name, seed, noise, duration = run
    return run_case(CASES[name], seed, noise, duration)[0]


def main(argv: Sequence[str] | None = None) -> int:
    return run(parser().parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
