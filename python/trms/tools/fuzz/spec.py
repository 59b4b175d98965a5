"""The FMU's variables as the fuzzer sees them: type, causality, bounds, and the range of start
values that keeps the model well inside its envelope (the *benign* range)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from trms.model.description import MODEL_DESCRIPTION, Variable, variables


@dataclass(frozen=True)
class Var:
    vr: int
    name: str
    type: str
    causality: str
    benign: tuple[float, float]  # start values in this range keep the model well inside its envelope
    bounds: tuple[float, float] = (-math.inf, math.inf)  # min and max of modelDescription.xml

    def within(self, value: float) -> bool:
        """The value the FMU stores lies in [min, max] (Booleans have none)."""
        stored = int(value) if self.type == "Integer" else value
        return self.type == "Boolean" or self.bounds[0] <= stored <= self.bounds[1]


_STARTS = {"psi_start": (-1.2, 1.2), "phi_start": (-2.0, 2.0), "psi_dot_start": (-1.0, 1.0),
           "phi_dot_start": (-1.0, 1.0), "omega_m_start": (-300.0, 300.0), "omega_t_start": (-300.0, 300.0),
           "rel_tol": (1e-10, 1e-4), "abs_tol": (1e-12, 1e-6), "h_fixed": (2e-4, 2e-3), "solver": (0, 1),
           "full_rotor_dynamics": (0, 1), "lock_psi": (0, 1), "lock_phi": (0, 1), "psi_offset": (-0.1, 0.1),
           # an input delay puts its history into the FMU state; n_delay_max = 1000 holds it for
           # every step of at least 1e-3 s
           "T_d": (0.0, 0.05)}


def _benign(v: Variable) -> tuple[float, float]:
    if v.name in _STARTS:
        return _STARTS[v.name]
    start = float(v.start or 0.0)
    if v.type == "Real":  # physical parameters within +-25 % of Table 1/2
        lo, hi = sorted((0.8 * start, 1.25 * start))
        return lo, hi
    return start, start


def _bounds(v: Variable) -> tuple[float, float]:
    return (-math.inf if v.min is None else v.min, math.inf if v.max is None else v.max)


@dataclass(frozen=True)
class Spec:
    vars: tuple[Var, ...]
    interface: str = "CoSimulation"  # or "ModelExchange": the instances the fuzzer makes

    @classmethod
    def load(cls, path: Path = MODEL_DESCRIPTION, interface: str = "CoSimulation") -> Spec:
        """The variables; in Model Exchange an input delay is refused, so T_d = 0 is its benign range."""
        def benign(v: Variable) -> tuple[float, float]:
            if v.causality not in ("parameter", "input"):
                return (0.0, 0.0)
            return (0.0, 0.0) if interface == "ModelExchange" and v.name == "T_d" else _benign(v)

        return cls(tuple(Var(v.value_reference, v.name, v.type, v.causality, benign(v), _bounds(v))
                         for v in variables(path)), interface)

    def by_vr(self, vr: int) -> Var | None:
        return next((v for v in self.vars if v.vr == vr), None)

    def named(self, name: str) -> Var:
        return next(v for v in self.vars if v.name == name)

    @property
    def unknown(self) -> tuple[int, ...]:
        n = max(v.vr for v in self.vars) + 1
        return (n, n + 1, 2**31, 2**32 - 1)

    def of(self, type_: str, causality: str | None = None) -> tuple[Var, ...]:
        return tuple(v for v in self.vars if v.type == type_ and causality in (None, v.causality))
