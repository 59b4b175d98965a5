"""The optimiser of a design: seeded random starts in the unit box, then a bounded Nelder-Mead
search from the best of them, within a fixed number of criterion evaluations.

The search may draw from several signal families (:class:`Space`, one per family): the starts
take the families in turn, and the local search refines the best start in its own family, so
the criterion, not a rule, chooses between a family's held levels and another's sines.

The objective of a candidate ``z`` is its separation when its input keeps both rivals within the
limits, and otherwise minus how far the worse prediction leaves them: any feasible candidate beats
every infeasible one, and among infeasible ones the search is drawn back into the limits. The same
seed gives the same starts, and the search itself is deterministic, so the design is too.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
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
    #: The best candidate so far: its space's index, its point and its score.
    best_space: int = 0
    best_z: np.ndarray | None = None
    best: Score | None = None
    stopped: str = ""
    #: Every candidate evaluated, in order: its space's index, its point and its score.
    tried: list[tuple[int, np.ndarray, Score]] = field(default_factory=list)

    def record(self, space: int, z: np.ndarray, score: Score) -> None:
        self.evaluations += 1
        if self.best is None or score.value > self.best.value:
            self.best, self.best_z, self.best_space = score, z.copy(), space
        self.tried.append((space, z.copy(), score))

    def leaders(self, count: int) -> list[tuple[int, np.ndarray]]:
        """The ``count`` distinct feasible candidates of highest score, best first, each with its
        space's index."""
        ranked = sorted((item for item in self.tried if item[2].feasible), key=lambda item: -item[2].value)
        out: list[tuple[int, np.ndarray]] = []
        for space, z, _ in ranked:
            if not any(space == k and np.array_equal(z, other) for k, other in out):
                out.append((space, z))
            if len(out) == count:
                break
        return out


@dataclass(frozen=True)
class Space:
    """One signal family as the search sees it: the criterion and the limits' violation of a point
    of ``[0, 1]^dimension``, and the move of a point towards zero command by a factor."""

    name: str
    dimension: int
    objective: Callable[[np.ndarray], Score]
    violation: Callable[[np.ndarray], float]
    towards_rest: Callable[[np.ndarray, float], np.ndarray]


class BudgetSpent(TrmsError, RuntimeError):
    """The evaluation budget is spent: the search stops (caught in :func:`optimise`)."""


def feasible_start(z: np.ndarray, space: Space) -> np.ndarray:
    """``z`` drawn towards zero command until the space's violation is zero, at most SHRINKS times."""
    for _ in range(SHRINKS):
        if space.violation(z) == 0.0:
            break
        z = space.towards_rest(z, SHRINK)
    return z


def optimise(spaces: Sequence[Space], *, starts: int, evaluations: int, seed: int, progress: Reporter) -> Search:
    """Maximise the spaces' objective within ``evaluations`` calls: random starts made feasible
    (:func:`feasible_start`), taking the spaces in turn, then the local search in the best start's
    space."""
    search = Search()
    rng = np.random.default_rng(seed)
    several = len(spaces) > 1

    def evaluate(k: int, z: np.ndarray) -> Score:
        if search.evaluations >= evaluations:
            raise BudgetSpent()
        z = np.clip(z, 0.0, 1.0)
        score = spaces[k].objective(z)
        search.record(k, z, score)
        assert search.best is not None
        which = f" ({spaces[k].name})" if several else ""
        progress(ProgressEvent(Stage.DESIGN, f"design {search.evaluations}/{evaluations}{which}: "
                                             f"{_describe(score)}; best {_describe(search.best)}"))
        return score

    try:
        for i in range(min(starts, evaluations)):
            space = spaces[i % len(spaces)]
            evaluate(i % len(spaces), feasible_start(rng.random(space.dimension), space))
        assert search.best_z is not None
        k, x0 = search.best_space, search.best_z
        dimension = spaces[k].dimension
        simplex = np.vstack([x0, x0 + SIMPLEX_STEP * np.where(x0 + SIMPLEX_STEP <= 1.0, 1.0, -1.0) * np.eye(dimension)])
        result = minimize(lambda z: -evaluate(k, z).value, x0, method="Nelder-Mead",
                          bounds=[(0.0, 1.0)] * dimension,
                          options={"initial_simplex": simplex, "maxfev": max(evaluations - search.evaluations, 1),
                                   "xatol": 1e-3, "fatol": 1e-2})
        search.stopped = f"local search{f' of the {spaces[k].name}' if several else ''}: {result.message}"
    except BudgetSpent:
        search.stopped = f"evaluation budget of {evaluations} spent"
    logger.info("design search: %d evaluations, %s", search.evaluations, search.stopped)
    return search


def _describe(score: Score) -> str:
    if score.feasible:
        return f"{score.separation:.3g} sigma"
    return f"outside the limits by {score.violation:.3g} rad"
