"""The conclusion of discovery in words and numbers: the verdict from the evidence, the
alternatives the held-out evidence cannot tell from the accepted set, where they differ, and the
verdict as one sentence.

Verdicts (docs/discovery.md#verdicts): with accepted effects, ``ambiguous`` when an accepted
effect has an equivalent, else ``effect_found`` when the augmented held-out residual passes the
noise tests and ``partially_explained`` when structure remains; without, ``no_significant_effect``
or ``unexplained_residual`` by the same tests on the baseline.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from trms.identify.discovery.results import AcceptedEffect, Alternative
from trms.identify.discovery.scoring import Scored, implausible, improvement_z
from trms.identify.discovery.shooting import core_run, outputs, simulate_log
from trms.identify.replay import Replay
from trms.model.description import Value
from trms.runtime import core


def verdict(accepted: bool, ambiguous: bool, consistent: bool) -> str:
    if not accepted:
        return "no_significant_effect" if consistent else "unexplained_residual"
    if ambiguous:
        return "ambiguous"
    return "effect_found" if consistent else "partially_explained"


def _stderr(s: Scored) -> dict[str, float]:
    result = s.fitted.result
    return {n: float(result.stderr[n]) for n in s.effect_values if result is not None and n in result.stderr}


def alternative_of(replay: Replay, names: Sequence[str], s: Scored, best: Scored) -> Alternative:
    """The set ``names`` with ``s`` as its member from ``s``'s round, scored against ``best``."""
    hp = replay.split.holdout
    z = 0.0 if s is best else improvement_z(replay.measured[hp] - s.fitted.prediction[hp],
                                            replay.measured[hp] - best.fitted.prediction[hp], replay.sigma)
    scores = {"holdout_rmse": s.scores["holdout_rmse"], "holdout_improvement": s.scores["holdout_improvement"],
              "holdout_z": s.scores["holdout_z"], "z_vs_best": z, "round": s.scores["round"]}
    return Alternative(tuple(names), s.effect_values, _stderr(s), scores,
                       tuple(implausible(s.candidate, s.effect_values, s.fitted.result)))


#: Where two explanations differ: the samples where their predictions differ most (this top
#: fraction of the largest |difference|), described by the variable whose values there are the
#: most concentrated relative to its range over the log.
DIFFER_TOP = 0.1


def where_they_differ(replay: Replay, a: Mapping[str, Value], b: Mapping[str, Value]) -> str | None:
    """A sentence on where the models with parameter values ``a`` and ``b`` differ: how much
    (in noise units, per output) and while which input or state is in which range."""
    try:
        ra = core_run(replay, a)
        pa, pb = outputs(replay, ra), simulate_log(replay, b)
    except core.CoreError:
        return None
    gap = np.abs(pa - pb) / replay.sigma
    largest = {c: float(np.max(gap[:, k])) for k, c in enumerate(replay.channels)}
    score = np.max(gap, axis=1)
    if not np.any(score > 0):
        return "their predictions are the same on this log"
    top = score >= np.quantile(score, 1.0 - DIFFER_TOP)
    candidates = {"u_m": replay.u[:, 0], "u_t": replay.u[:, 1]}
    for state in ("psi", "phi", "psi_dot", "phi_dot", "omega_m", "omega_t"):
        candidates[state] = ra[state]
    best_name, best_fraction, best_range = None, 1.0, (0.0, 0.0)
    for name, x in candidates.items():
        span = float(np.ptp(x))
        if span <= 0:
            continue
        lo, hi = np.quantile(x[top], (0.05, 0.95))
        fraction = float(hi - lo) / span
        if fraction < best_fraction:
            best_name, best_fraction, best_range = name, fraction, (float(lo), float(hi))
    size = ", ".join(f"{c} by up to {v:.2g} x noise" for c, v in largest.items())
    if best_name is None or best_fraction > 0.5:
        return f"their predictions differ {size}, spread over the log"
    return (f"their predictions differ {size}, most while {best_name} is between {best_range[0]:.3g} and "
            f"{best_range[1]:.3g}")


def _fmt(values: Mapping[str, float], stderr: Mapping[str, float]) -> str:
    return ", ".join(f"{n} = {v:.4g}" + (f" ± {stderr[n]:.2g}" if n in stderr else "") for n, v in values.items())


def statement(verdict_name: str, effects: Sequence[AcceptedEffect], alternatives: Sequence[Alternative],
              improvement: float, noise_ratio: Mapping[str, float], signature: str | None,
              advice: Sequence[str], note: str | None) -> str:
    """The verdict as one sentence (a few clauses), with the numbers behind it."""
    ratio = ", ".join(f"{c} {r:.1f} x noise" for c, r in noise_ratio.items())
    if not effects:
        if verdict_name == "no_significant_effect":
            return f"The residual is consistent with the measurement noise (held-out RMSE {ratio}): no effect is needed."
        return f"No candidate explains the residual (held-out RMSE {ratio}): {signature}."
    named = "; ".join(f"{e.name} ({_fmt(e.parameters, e.evidence.get('standard_errors', {}))})"  # type: ignore[arg-type]
                      for e in effects)
    gain = f"held-out RMSE -{100 * improvement:.0f} %, now {ratio}"
    if verdict_name == "effect_found":
        text = (f"{named} explains the residual ({gain}; what remains is consistent with the noise and the "
                "fitted parameters' estimation error).")
    elif verdict_name == "partially_explained":
        text = f"{named} explains part of the residual ({gain}), but structure remains: {signature}."
    else:
        others = " or ".join(" + ".join(a.names) for a in alternatives[1:])
        text = (f"{named} and {others} explain the log equally well ({gain}; the best is "
                f"{max(a.scores['z_vs_best'] for a in alternatives[1:]):.1f} standard errors better at most)"
                + (f": {note}" if note else "") + ".")
    if advice:
        text += " Implausible magnitude: " + "; ".join(advice) + "."
    return text
