"""What the final fit cannot vouch for: parameters on a fit bound, parameters the log does not
determine, and fitted start states that no rig run could have had.

A refitted value that sits on its bound, or whose standard error exceeds it, is the fit's
artefact, not a property of the rig; a rotor started at +28 rad/s before a negative step is one
too.  Each is listed (report.json ``cautions``, the report's notes, the terminal summary) so that
nobody reads them as measured.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from trms.identify.discovery.candidates import Param
from trms.identify.discovery.results import Caution
from trms.identify.discovery.shooting import Fitted
from trms.identify.replay import Replay, steady_rotor_speed

#: A value within this relative distance of a finite fit bound is on it (the fit's own
#: tolerance is far finer; 1 % also catches a solver that stopped just inside the bound).
ON_BOUND = 0.01
#: A standard error above this multiple of the value: the log does not fix even its size.
NOT_DETERMINED_REL_SE = 1.0
#: A fitted rotor start speed may lie this fraction of the full-command speed outside the range
#: from rest to the steady speed of the first command (the two starts a rig run can have):
#: a rotor still spinning down from an earlier run is within it.
START_SPEED_SLACK = 0.05

def _on_bound(value: float, bound: float) -> bool:
    if not math.isfinite(bound):
        return False
    if bound > 0.0 and value > 0.0:
        return abs(math.log(value / bound)) < ON_BOUND
    return abs(value - bound) <= ON_BOUND * max(abs(bound), 1e-12)


def at_bound(fitted: Fitted, params: Sequence[Param]) -> list[Caution]:
    out = []
    for p in params:
        value = float(fitted.values[p.name])
        for side, bound in (("lower", p.bounds[0]), ("upper", p.bounds[1])):
            if _on_bound(value, bound):
                out.append(Caution("at_bound", p.name, value,
                                   f"on its {side} fit bound ({bound:.4g}): the log pushes it beyond the range "
                                   f"the fit allows, so the value is the bound's, not the rig's"))
    return out


def not_determined(fitted: Fitted, names: Sequence[str]) -> list[Caution]:
    result = fitted.result
    if result is None:
        return []
    out = []
    for n in names:
        flag = result.flags.get(n, "")
        rel = result.relative_stderr.get(n, math.nan)
        if "null space" in flag or "zero Jacobian" in flag:
            out.append(Caution("not_determined", n, float(fitted.values[n]), f"not identifiable from this log ({flag})"))
        elif not rel <= NOT_DETERMINED_REL_SE:
            out.append(Caution("not_determined", n, float(fitted.values[n]),
                               f"standard error {100 * rel:.3g} % of the value: the log does not determine it"))
    return out


def implausible_starts(replay: Replay, fitted: Fitted) -> list[Caution]:
    out = []
    p = fitted.values
    for rotor, column in (("m", 0), ("t", 1)):
        name = f"omega_{rotor}_start"
        if name not in fitted.fitted:
            continue
        steady = steady_rotor_speed(p, float(replay.u[0, column]), rotor)
        full = abs(steady_rotor_speed(p, float(p["u_max"]), rotor))
        lo, hi = min(0.0, steady), max(0.0, steady)
        slack = START_SPEED_SLACK * full
        value = float(p[name])
        if not lo - slack <= value <= hi + slack:
            out.append(Caution("implausible_start", name, value,
                               f"a rotor at rest or running steadily on its first command (u_{rotor} = "
                               f"{replay.u[0, column]:.3g}) starts between {lo:.3g} and {hi:.3g} rad/s; the fit "
                               f"traded this start against other parameters"))
    return out


def cautions(replay: Replay, fitted: Fitted, params: Sequence[Param]) -> tuple[Caution, ...]:
    """Every caution on a final fit of ``params``: bounds, determination, start states."""
    names = [p.name for p in params]
    return (*at_bound(fitted, params), *not_determined(fitted, names), *implausible_starts(replay, fitted))
