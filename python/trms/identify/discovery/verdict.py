"""The verdict's evidence: residual diagnostics of the held-out segment, the prediction's
sensitivities to the fitted parameters (the nuisance directions of the tests), the noise
verdicts at the family-wise level VERDICT_ALPHA, the signature of an unexplained residual, and
the generic torque as text."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from scipy import stats

from trms.identify.diagnostics import ChannelDiagnostics, NoiseConsistency, channel_report, is_consistent_with_noise
from trms.identify.discovery.candidates import START_SCALE
from trms.identify.discovery.shooting import sensitivity_model, simulate_log
from trms.identify.fitting import FitResult
from trms.identify.replay import Replay
from trms.model import effects
from trms.runtime import core

#: Family-wise level of the noise-consistency tests behind the verdict (all channels and checks,
#: Bonferroni): a clean log is called ``unexplained_residual`` at most this often.
VERDICT_ALPHA = 0.01


def holdout_reports(replay: Replay, prediction: np.ndarray, sensitivities: np.ndarray | None = None,
                    covariance: np.ndarray | None = None) -> list[ChannelDiagnostics]:
    """Residual diagnostics of every channel on the held-out segment.  The residual is binned
    against the *model's* angles (residual against fitted values): binning by the measured
    angle, which carries the same noise, biases the outer bins (errors in variables).
    ``sensitivities`` (:func:`prediction_sensitivities`) are the nuisance directions of the
    tests (:func:`trms.identify.diagnostics.channel_report`); with the parameters' ``covariance``
    (:func:`estimation_covariance`) they also bound the mean square the estimation error adds to
    each channel's held-out prediction, at the channel's share of VERDICT_ALPHA
    (:func:`estimation_quantile`)."""
    hp = replay.split.holdout
    inputs = {n: replay.u[hp, k] for k, n in enumerate(("u_m", "u_t")) if np.ptp(replay.u[hp, k]) > 0}
    states = {c: prediction[hp, k] for k, c in enumerate(replay.channels)}

    def variance(k: int) -> float:
        if sensitivities is None or covariance is None or sensitivities.shape[-1] == 0:
            return 0.0
        return estimation_quantile(sensitivities[:, k, :], covariance, VERDICT_ALPHA / len(replay.channels))

    return [channel_report(replay.t[hp], replay.measured[hp, k], prediction[hp, k], inputs, states, name=c,
                           nuisance=None if sensitivities is None else sensitivities[:, k, :],
                           estimation_variance=variance(k))
            for k, c in enumerate(replay.channels)]


def estimation_quantile(s: np.ndarray, covariance: np.ndarray, alpha: float) -> float:
    """The upper ``alpha`` quantile of the mean square the estimation error adds to a held-out
    prediction with sensitivities ``s`` (samples x parameters): with ``delta ~ N(0, C)`` it is
    ``delta' M delta``, ``M = s' s / n``, a weighted sum of chi-square(1) variables whose weights are
    the eigenvalues of ``L' M L`` (``C = L L'``), referred to a scaled chi-square of the same mean
    and variance (Satterthwaite). Its mean, ``mean(s C s')``, would be exceeded by one estimation
    error in three when one direction dominates."""
    lam = estimation_weights(s, covariance)
    mean, square = float(np.sum(lam)), float(np.sum(lam * lam))
    if not mean > 0.0:
        return 0.0
    g, h = square / mean, mean * mean / square
    return float(g * stats.chi2.ppf(1.0 - alpha, h))


def estimation_weights(s: np.ndarray, covariance: np.ndarray) -> np.ndarray:
    """The weights ``lam`` of the mean square ``delta' M delta = sum lam_i chi2_1`` that an
    estimation error ``delta ~ N(0, C)`` adds to a prediction with sensitivities ``s`` (samples x
    parameters, ``M = s' s / n``): the eigenvalues of ``L' M L`` with ``C = L L'``. Its mean is
    ``sum lam``, its variance ``2 sum lam^2``."""
    m = s.T @ s / s.shape[0]
    w, v = np.linalg.eigh(0.5 * (covariance + covariance.T))
    root = v * np.sqrt(np.clip(w, 0.0, None))
    return np.clip(np.linalg.eigvalsh(root.T @ m @ root), 0.0, None)


def estimation_mse_variance(replay: Replay, values: Mapping[str, float | int | bool], result: FitResult | None,
                            names: Sequence[str]) -> float:
    """The variance that the estimation error of the fitted ``names`` gives a held-out MSE in
    noise units (all channels pooled, as :func:`trms.identify.discovery.scoring.gap_z` compares
    them): ``2 sum lam^2`` of :func:`estimation_weights` with the sensitivities in noise units. Two
    fits of one log whose held-out MSEs differ by less than its spread differ by how their
    parameters happened to be estimated, not by what the data show of their models."""
    covariance = estimation_covariance(result, names)
    if covariance is None or not names:
        return 0.0
    sens = prediction_sensitivities(replay, values, names) / replay.sigma[None, :, None]
    lam = estimation_weights(sens.reshape(-1, sens.shape[-1]), covariance)
    return float(2.0 * np.sum(lam * lam))


def estimation_covariance(result: FitResult | None, names: Sequence[str]) -> np.ndarray | None:
    """The covariance of the fitted ``names`` that measurement noise alone would give: the fit's
    covariance scaled back from its residual variance to the noise's (the fit is weighted by
    1/sigma, so noise alone gives a normalised variance of one). A residual that carries a
    missing effect would otherwise inflate the allowance it is tested against. Parameters the
    fit did not estimate get zero rows, and so do those it could not (an infinite variance: in
    the null space of its Jacobian, so they do not move the prediction either); an infinite
    entry would otherwise stop the eigendecomposition of :func:`estimation_quantile`."""
    if result is None or not result.residual_variance > 0:
        return None
    idx = {n: i for i, n in enumerate(result.names)}
    c = np.zeros((len(names), len(names)))
    for a, na in enumerate(names):
        for b, nb in enumerate(names):
            if na in idx and nb in idx:
                c[a, b] = result.covariance[idx[na], idx[nb]]
    undetermined = ~np.isfinite(np.diag(c))
    c[undetermined, :] = 0.0
    c[:, undetermined] = 0.0
    if not np.all(np.isfinite(c)):
        return None
    return c / result.residual_variance


#: Forward-difference step of :func:`prediction_sensitivities` for a parameter without an
#: analytic sensitivity, relative to its scale: the step's own error (1e-4 relative) and the
#: solver's (rel_tol 1e-8 over a 1e-4 step) only tilt the directions, whose span is all the
#: tests use.
SENSITIVITY_STEP = 1e-4


def prediction_sensitivities(replay: Replay, values: Mapping[str, float | int | bool],
                             names: Sequence[str], part: slice | None = None) -> np.ndarray:
    """Sensitivities of the prediction at ``values`` to the parameters ``names`` on ``part`` of
    the log (default the held-out segment; samples x channels x parameters): from the core's
    forward sensitivities in one run where it has them (:func:`~trms.identify.discovery.shooting.sensitivity_model`),
    by forward differences for the rest. The parameters were estimated on the fit segment, so
    the held-out prediction carries their estimation error along these directions even when
    the model is right."""
    hp = replay.split.holdout if part is None else part
    stop = hp.stop if hp.stop is not None else replay.split.n
    model = sensitivity_model(replay, values, names, stop)
    analytic: dict[str, np.ndarray] = {}
    if model is not None and len(model[0]) <= core.MAX_SENSITIVITIES:
        covered, run = model
        base_full, jac = run({})
        analytic = {n: jac[hp, :, k] for k, n in enumerate(covered)}
        base = base_full[hp]
    else:
        base = simulate_log(replay, values, stop)[hp]
    columns = []
    for n in names:
        if n in analytic:
            columns.append(analytic[n])
            continue
        x = float(values[n])
        h = SENSITIVITY_STEP * (START_SCALE.get(n) or abs(x) or 1.0)
        columns.append((simulate_log(replay, {**values, n: x + h}, stop)[hp] - base) / h)
    return np.stack(columns, axis=-1) if columns else np.zeros((base.shape[0], base.shape[1], 0))


def noise_verdicts(reports: Sequence[ChannelDiagnostics], logs: int = 1) -> list[NoiseConsistency]:
    """:func:`is_consistent_with_noise` of each channel, the family-wise level VERDICT_ALPHA
    shared by the channels (Bonferroni), and by the ``logs`` of a joint verdict, which asks
    every log to be consistent: without the share, three clean logs would fail it three times
    as often as one."""
    return [is_consistent_with_noise(r, alpha=VERDICT_ALPHA / (len(reports) * logs)) for r in reports]


def noise_consistent(replay: Replay, prediction: np.ndarray, sensitivities: np.ndarray | None = None,
                     covariance: np.ndarray | None = None, logs: int = 1) -> tuple[bool, list[ChannelDiagnostics]]:
    reports = holdout_reports(replay, prediction, sensitivities, covariance)
    return all(noise_verdicts(reports, logs)), reports


def residual_signature(replay: Replay, reports: Sequence) -> str:
    """Dominant frequency, strongest input correlation and state dependence of each channel."""
    parts = []
    for k, rep in enumerate(reports):
        ratio = rep.metrics.rmse / replay.sigma[k]
        bits = [f"{rep.name}: held-out RMSE {rep.metrics.rmse:.3g} ({ratio:.1f} x noise)"]
        if rep.spectrum.peaks:
            top = rep.spectrum.peaks[0]
            bits.append(f"dominant frequency {top.frequency:.3g} Hz (x{top.ratio:.0f} noise floor)")
        ccs = [c for c in rep.cross_correlations.values() if c.applicable and not c.passed]
        if ccs:
            c = max(ccs, key=lambda c: c.max_abs)
            bits.append(f"correlated with {c.name} (max |r| {c.max_abs:.2f} at lag {c.lag_of_max})")
        dep = [b for b in rep.binned.values() if b.applicable and b.state_dependent]
        if dep:
            b = min(dep, key=lambda b: b.p_equal)
            w = b.worst_bin
            bits.append(f"depends on {b.name} (p = {b.p_equal:.2g}; worst bin {b.name} = {b.centres[w]:.3g}: "
                        f"mean residual {b.mean[w]:.3g})")
        if not rep.whiteness.passed:
            bits.append(f"not white (Ljung-Box p = {rep.whiteness.ljung_box.p_value:.2g})")
        parts.append(", ".join(bits))
    return "; ".join(parts)


def generic_expression(values: Mapping[str, float]) -> str:
    """The generic torque as text, e.g. ``+0.012*psi - 0.003*sin(psi)``; per DOF when both."""
    by_dof: dict[str, str] = {}
    for name, v in values.items():
        if v == 0.0:
            continue
        dof = name.split("_")[1]
        sign = "-" if v < 0 else "+"
        term = f"{abs(v):.4g}*{effects.PARAMETERS[name].label}"
        by_dof[dof] = f"{by_dof[dof]} {sign} {term}" if dof in by_dof else f"{sign}{term}"
    if len(by_dof) == 1:
        return next(iter(by_dof.values()))
    return "; ".join(f"tau_{d}: {e}" for d, e in by_dof.items())
