"""The fast-log family: clean logs at the rates rigs record, through the whole diagnosis.

Each log is what ``trms synth --rate R --excitation E --seed S --duration 60`` writes: the
paper's rig with its end stops on, nothing hidden, 1.5 mrad noise on a 4096-count encoder, at
200, 500 or 1000 Hz. Seed ``k`` plays excitation ``EXCITATIONS[k % 3]`` (PRBS, multisine, squares)
with the synth seed ``k // 3``. Each log goes through ``trms diagnose``'s whole loop
(:func:`trms.pipeline.diagnose.analyse`: thinning to 200 Hz, the rig's stops where the log reaches
them, the nominal refit, discovery), which should find nothing. A PRBS drives the beam onto the
pitch stops at -70 deg on some seeds (docs/measured-data.md, "End stops").

    python -m trms sweep --family rates [--seeds N] [--effects clean_200hz ...]
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

from trms.data.logs import Log
from trms.data.synth import SynthSpec, synthesize
from trms.identify.replay import DEFAULT_FIT_FRACTION
from trms.parallel import Engine, map_tasks
from trms.progress import silent
from trms.tools.free_sweep import (FreeCase, FreeOutcome, discovery_outcome, effect_size, failed_outcome,
                                   outcome_table)

RATES = (200.0, 500.0, 1000.0)
EXCITATIONS = ("prbs", "multisine", "squares")
DURATION = 60.0  # s
CASES: dict[str, FreeCase] = {f"clean_{rate:.0f}hz": FreeCase(f"clean_{rate:.0f}hz") for rate in RATES}


@dataclass(frozen=True)
class RateTask:
    case: str
    seed: int

    @property
    def rate(self) -> float:
        return RATES[list(CASES).index(self.case)]

    @property
    def excitation(self) -> str:
        return EXCITATIONS[self.seed % len(EXCITATIONS)]

    @property
    def synth_seed(self) -> int:
        return self.seed // len(EXCITATIONS)


def rate_log(task: RateTask) -> Log:
    """The task's log, as the loader makes it of synth's file (SI units, model signs)."""
    log = synthesize(SynthSpec(duration=DURATION, sample_rate=task.rate, excitation=task.excitation,
                               seed=task.synth_seed))
    return log.as_log(f"synthetic:{task.case}:{task.excitation}:seed{task.seed}")


def run_task(task: RateTask) -> FreeOutcome:
    from trms.pipeline.diagnose import StageTimes, analyse

    clock = time.perf_counter()
    try:
        disc = analyse(rate_log(task), DEFAULT_FIT_FRACTION, 3, silent, StageTimes()).discovery
    except Exception as exc:  # noqa: BLE001 -- recorded, logged with its traceback and counted
        return failed_outcome(task.case, task.seed, clock, exc)
    return discovery_outcome(task.case, task.seed, CASES[task.case], disc, effect_size(disc), clock)


def run(names: Sequence[str] | None, seeds: int, engine: Engine) -> int:
    """The family over ``seeds`` seeds per rate; prints the outcome table and, per rate, how
    many logs gave ``no_significant_effect`` and which did not."""
    tasks = [RateTask(n, s) for n in CASES if names is None or n in names for s in range(seeds)]
    outcomes = map_tasks(run_task, tasks, engine, label="rates sweep", describe=FreeOutcome.describe)
    print(outcome_table(outcomes))
    print()
    print(summary_lines(tasks, outcomes))
    return 0


def summary_lines(tasks: Sequence[RateTask], outcomes: Sequence[FreeOutcome]) -> str:
    lines = []
    for case in dict.fromkeys(t.case for t in tasks):
        pairs = [(t, o) for t, o in zip(tasks, outcomes) if t.case == case]
        quiet = sum(o.verdict == "no_significant_effect" for _, o in pairs)
        others = ", ".join(f"{t.excitation} seed {t.synth_seed}: {o.verdict}"
                           for t, o in pairs if o.verdict != "no_significant_effect")
        lines.append(f"- {case}: no_significant_effect {quiet} of {len(pairs)}" + (f" ({others})" if others else ""))
    return "\n".join(lines)
