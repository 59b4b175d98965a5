"""The optimiser of a design: seeded random starts in the unit box, then a bounded Nelder-Mead
search from the best of them, within a fixed number of criterion evaluations.

The objective of a candidate ``z`` is its separation when its input keeps both rivals within the
limits, and otherwise minus how far the worse prediction leaves them: any feasible candidate beats
every infeasible one, and among infeasible ones the search is drawn back into the limits. The same
seed gives the same starts, and the search itself is deterministic, so the design is too.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize

from trms.errors import TrmsError
from trms.progress import ProgressEvent, Reporter, Stage

logger = logging.getLogger(__name__)

#: Side of the first Nelder-Mead simplex in the unit box: a level step of 15 % of the range.
SIMPLEX_STEP = 0.15
#: A random start whose input takes a rival out of the limits has its levels drawn towards zero
#: command (the rest, always feasible) by SHRINK, at most SHRINKS times (each try simulates both
#: rivals, without the refits): uniform levels over +-u_max swing the beam beyond its range on
#: most draws (none of 100 on the 20 s example of docs/design.md).
SHRINK = 0.7
SHRINKS = 8


@dataclass(frozen=True)
class Score:
    """A candidate's worth: its separation [noise sigmas] if feasible, else how far [rad] the worse
    prediction leaves the limits."""

    separation: float
    violation: float

    @property
    def feasible(self) -> bool:
        return self.violation == 0.0

    @property
    def value(self) -> float:
        """What the search maximises."""
        return self.separation if self.feasible else -self.violation


@dataclass
class Search:
    """The evaluations made and where the search stopped."""

    evaluations: int = 0
    best_z: np.ndarray | None = None
    best: Score | None = None
    stopped: str = ""
    #: Every candidate evaluated, in order, with its score.
    tried: list[tuple[np.ndarray, Score]] = field(default_factory=list)

    def record(self, z: np.ndarray, score: Score) -> None:
        self.evaluations += 1
        if self.best is None or score.value > self.best.value:
            self.best, self.best_z = score, z.copy()
        self.tried.append((z.copy(), score))

    def leaders(self, count: int) -> list[np.ndarray]:
        """The ``count`` distinct feasible candidates of highest score, best first."""
        ranked = sorted((item for item in self.tried if item[1].feasible), key=lambda item: -item[1].value)
        out: list[np.ndarray] = []
        for z, _ in ranked:
            if not any(np.array_equal(z, other) for other in out):
                out.append(z)
            if len(out) == count:
                break
        return out


class BudgetSpent(TrmsError, RuntimeError):
    """The evaluation budget is spent: the search stops (caught in :func:`optimise`)."""


def feasible_start(z: np.ndarray, levels: int, violation: Callable[[np.ndarray], float]) -> np.ndarray:
    """``z`` with its first ``levels`` coordinates (the command levels, 0.5 = zero command) drawn
    towards 0.5 until ``violation`` is zero, at most SHRINKS times."""
    z = z.copy()
    for _ in range(SHRINKS):
        if violation(z) == 0.0:
            break
        z[:levels] = 0.5 + SHRINK * (z[:levels] - 0.5)
    return z


def optimise(objective: Callable[[np.ndarray], Score], violation: Callable[[np.ndarray], float], dimension: int,
             levels: int, *, starts: int, evaluations: int, seed: int, progress: Reporter) -> Search:
    """Maximise ``objective`` over ``[0, 1]^dimension`` within ``evaluations`` calls, from random
    starts made feasible (:func:`feasible_start`) on the ``levels`` coordinates."""
    search = Search()
    rng = np.random.default_rng(seed)

    def evaluate(z: np.ndarray) -> Score:
        if search.evaluations >= evaluations:
            raise BudgetSpent()
        z = np.clip(z, 0.0, 1.0)
        score = objective(z)
        search.record(z, score)
        assert search.best is not None
        progress(ProgressEvent(Stage.DESIGN, f"design {search.evaluations}/{evaluations}: "
                                             f"{_describe(score)}; best {_describe(search.best)}"))
        return score

    try:
        for z in rng.random((min(starts, evaluations), dimension)):
            evaluate(feasible_start(z, levels, violation))
        assert search.best_z is not None
        x0 = search.best_z
        simplex = np.vstack([x0, x0 + SIMPLEX_STEP * np.where(x0 + SIMPLEX_STEP <= 1.0, 1.0, -1.0) * np.eye(dimension)])
        result = minimize(lambda z: -evaluate(z).value, x0, method="Nelder-Mead",
                          bounds=[(0.0, 1.0)] * dimension,
                          options={"initial_simplex": simplex, "maxfev": max(evaluations - search.evaluations, 1),
                                   "xatol": 1e-3, "fatol": 1e-2})
        search.stopped = f"local search: {result.message}"
    except BudgetSpent:
        search.stopped = f"evaluation budget of {evaluations} spent"
    logger.info("design search: %d evaluations, %s", search.evaluations, search.stopped)
    return search


def _describe(score: Score) -> str:
    if score.feasible:
        return f"{score.separation:.3g} sigma"
    return f"outside the limits by {score.violation:.3g} rad"
