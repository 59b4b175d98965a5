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

from trms.identify.diagnostics import DEFAULT_RMSE_RATIO
from trms.identify.discovery.results import AcceptedEffect, Alternative
from trms.identify.discovery.scoring import Scored, gap_z, implausible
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
    z = 0.0 if s is best else gap_z(replay, best, s)
    scores = {"holdout_rmse": s.scores["holdout_rmse"], "holdout_improvement": s.scores["holdout_improvement"],
              "holdout_z": s.scores["holdout_z"], "z_vs_best": z, "round": s.scores["round"]}
    return Alternative(tuple(names), s.effect_values, _stderr(s), scores,
                       tuple(implausible(s.candidate, s.effect_values, s.fitted.result)))


#: Where two explanations differ: the samples where their predictions differ most (this top
#: fraction of the largest difference), described by the variable whose values there are the
#: most concentrated relative to its range.
DIFFER_TOP = 0.1
#: Below this many noise sigmas on every output the log cannot show the difference, and the two
#: models are compared on a probe instead (:func:`_probe`).
SAME_ON_LOG = 0.5
#: The probe: both axes locked, each command swept slowly over the control range in turn.
PROBE_SECONDS = 40.0


def _concentrated(top: np.ndarray, variables: Mapping[str, np.ndarray]) -> tuple[str, float, float] | None:
    """The variable whose values on the ``top`` samples span the smallest part of its range
    (at most half of it), with that span (5-95 % quantiles)."""
    best: tuple[str, float, float] | None = None
    best_fraction = 0.5
    for name, x in variables.items():
        span = float(np.ptp(x))
        if span <= 0:
            continue
        lo, hi = np.quantile(x[top], (0.05, 0.95))
        fraction = float(hi - lo) / span
        if fraction < best_fraction:
            best, best_fraction = (name, float(lo), float(hi)), fraction
    return best


def _probe(a: Mapping[str, Value], b: Mapping[str, Value]) -> str | None:
    """Where two models differ off the log: with both axes locked, each command swept slowly
    over [-u_max, u_max] in turn; compared by the rotor speeds."""
    u_max = float(a.get("u_max", 2.5))  # type: ignore[arg-type]
    t = np.arange(0.0, 2 * PROBE_SECONDS, 0.01)
    ramp = u_max * (2.0 * np.abs(((t % PROBE_SECONDS) / PROBE_SECONDS) * 2.0 - 1.0) - 1.0)
    first = t < PROBE_SECONDS
    u = np.column_stack([np.where(first, ramp, 0.0), np.where(first, 0.0, ramp)])
    locked = {"lock_psi": True, "lock_phi": True, "omega_m_start": 0.0, "omega_t_start": 0.0}
    try:
        ra, rb = core.simulate(t, u, {**a, **locked}), core.simulate(t, u, {**b, **locked})  # type: ignore[arg-type]
    except core.CoreError:
        return None
    gaps = [np.abs(ra[w] - rb[w]) / max(float(np.ptp(ra[w])), 1e-12) for w in ("omega_m", "omega_t")]
    gap = np.maximum(*gaps)
    if not np.max(gap) > 1e-3:
        return None
    where = _concentrated(gap >= np.quantile(gap, 1.0 - DIFFER_TOP), {"u_m": u[:, 0], "u_t": u[:, 1]})
    if where is None:
        return None
    return f"while {where[0]} is between {where[1]:.3g} and {where[2]:.3g} (rotor speeds on a slow sweep of the commands)"


def where_they_differ(replay: Replay, a: Mapping[str, Value], b: Mapping[str, Value]) -> str | None:
    """A sentence on where the models with parameter values ``a`` and ``b`` differ: how much on
    the log (in noise units, per output) and while which input or state is in which range; when
    the log cannot show a difference, where they differ on a probe of the commands."""
    try:
        ra = core_run(replay, a)
        pa, pb = outputs(replay, ra), simulate_log(replay, b)
    except core.CoreError:
        return None
    gap = np.abs(pa - pb) / replay.sigma
    largest = {c: float(np.max(gap[:, k])) for k, c in enumerate(replay.channels)}
    size = ", ".join(f"{c} by up to {v:.2g} x noise" for c, v in largest.items())
    score = np.max(gap, axis=1)
    if max(largest.values()) < SAME_ON_LOG:
        off_log = _probe(a, b)
        return (f"on this log their predictions differ {size}: the log cannot tell them apart"
                + (f"; they differ {off_log}" if off_log else ""))
    variables = {"u_m": replay.u[:, 0], "u_t": replay.u[:, 1],
                 **{s: ra[s] for s in ("psi", "phi", "psi_dot", "phi_dot", "omega_m", "omega_t")}}
    where = _concentrated(score >= np.quantile(score, 1.0 - DIFFER_TOP), variables)
    if where is None:
        return f"their predictions differ {size}, spread over the log"
    return f"their predictions differ {size}, most while {where[0]} is between {where[1]:.3g} and {where[2]:.3g}"


def _fmt(values: Mapping[str, float], stderr: Mapping[str, float]) -> str:
    return ", ".join(f"{n} = {v:.4g}" + (f" ± {stderr[n]:.2g}" if n in stderr else "") for n, v in values.items())


def statement(verdict_name: str, effects: Sequence[AcceptedEffect], alternatives: Sequence[Alternative],
              improvement: float, noise_ratio: Mapping[str, float], signature: str | None,
              advice: Sequence[str], note: str | None) -> str:
    """The verdict as one sentence (a few clauses), with the numbers behind it."""
    ratio = ", ".join(f"{c} {r:.1f} x noise" for c, r in noise_ratio.items())
    if not effects:
        if verdict_name == "no_significant_effect":
            if max(noise_ratio.values(), default=0.0) <= DEFAULT_RMSE_RATIO:
                return (f"The residual is consistent with the measurement noise (held-out RMSE {ratio}): "
                        "no effect is needed.")
            # above the plain bound only the estimation allowance makes it consistent: say so
            return (f"The residual is consistent with the measurement noise and the nominal parameters' "
                    f"uncertainty: the refitted ones' estimation error, and the prior spread of those left at "
                    f"their nominal values (held-out RMSE {ratio}). The log cannot show an effect beyond "
                    "what the nominal model's uncertainty already explains.")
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
