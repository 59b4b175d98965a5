"""The outputs of ``trms diagnose``: metrics tables, ``report.json``, ``report.md`` with PNG plots.

The folder is written through :func:`trms.outputs.atomic_folder` (complete or absent, never
half-written, and never in place of something trms did not write). Text from the log (its path,
column names, notes) reaches Markdown only through :mod:`trms.markup`.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from trms.identify.diagnostics import autocorrelation, confidence_band, fit_percent, rmse
from trms.markup import md_cell, md_code, md_text

Metrics = dict[str, dict[str, dict[str, float]]]  # segment -> channel -> {rmse, fit_percent}
SEGMENTS = ("held_out", "whole")


def metrics(measured: np.ndarray, predicted: np.ndarray, channels: Sequence[str], holdout: slice) -> Metrics:
    """RMSE and NRMSE fit % (MATLAB ``compare``) per channel, on the held-out part and the whole log."""
    out: Metrics = {}
    for segment, sl in (("held_out", holdout), ("whole", slice(None))):
        out[segment] = {}
        for k, name in enumerate(channels):
            y, yhat = measured[sl, k], predicted[sl, k]
            out[segment][name] = {"rmse": rmse(y, yhat), "fit_percent": float(fit_percent(y, yhat))}
    return out


def table(baseline: Metrics, augmented: Metrics) -> str:
    """The before/after table printed on the terminal and written into report.md."""
    head = f"{'channel':8s} {'segment':9s} {'RMSE before':>12s} {'RMSE after':>12s} {'fit% before':>11s} {'fit% after':>10s}"
    lines = [head, "-" * len(head)]
    for segment in SEGMENTS:
        for name, before in baseline[segment].items():
            after = augmented[segment][name]
            lines.append(f"{name:8s} {segment:9s} {before['rmse']:12.4g} {after['rmse']:12.4g} "
                         f"{before['fit_percent']:11.1f} {after['fit_percent']:10.1f}")
    return "\n".join(lines)


def _finite(obj: object) -> object:
    """JSON has no NaN/Inf: write them as null rather than emit invalid JSON."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, Mapping):
        return {str(k): _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    if isinstance(obj, (np.floating, np.integer)):
        return _finite(obj.item())
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def write_json(path: Path, data: Mapping[str, object]) -> None:
    path.write_text(json.dumps(_finite(data), indent=2) + "\n")


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_traces(path: Path, t: np.ndarray, channels: Sequence[str], measured: np.ndarray,
                baseline: np.ndarray, augmented: np.ndarray, boundary: float) -> None:
    plt = _pyplot()
    fig, axes = plt.subplots(len(channels), 1, figsize=(9, 2.6 * len(channels)), sharex=True,
                             constrained_layout=True, squeeze=False)
    for k, (ax, name) in enumerate(zip(axes[:, 0], channels)):
        ax.plot(t, measured[:, k], "k", lw=0.8, label="measured")
        ax.plot(t, baseline[:, k], lw=0.9, label="baseline")
        ax.plot(t, augmented[:, k], lw=0.9, label="augmented")
        ax.axvline(boundary, color="grey", ls="--", lw=0.8)
        ax.set_ylabel(name)
        ax.legend(loc="upper right", fontsize="small")
    axes[-1, 0].set_xlabel("time [s]  (dashed: start of the held-out segment)")
    fig.savefig(path, dpi=90)
    plt.close(fig)


def plot_residuals(path: Path, t: np.ndarray, channels: Sequence[str], before: np.ndarray,
                   after: np.ndarray) -> None:
    plt = _pyplot()
    fig, axes = plt.subplots(len(channels), 1, figsize=(9, 2.4 * len(channels)), sharex=True,
                             constrained_layout=True, squeeze=False)
    for k, (ax, name) in enumerate(zip(axes[:, 0], channels)):
        ax.plot(t, before[:, k], lw=0.8, label="before")
        ax.plot(t, after[:, k], lw=0.8, label="after")
        ax.set_ylabel(f"residual {name}")
        ax.legend(loc="upper right", fontsize="small")
    axes[-1, 0].set_xlabel("time [s]")
    fig.savefig(path, dpi=90)
    plt.close(fig)


def plot_autocorrelation(path: Path, channels: Sequence[str], before: np.ndarray, after: np.ndarray,
                         max_lag: int) -> None:
    plt = _pyplot()
    fig, axes = plt.subplots(len(channels), 1, figsize=(9, 2.4 * len(channels)), constrained_layout=True,
                             squeeze=False)
    band = confidence_band(before.shape[0])
    for k, (ax, name) in enumerate(zip(axes[:, 0], channels)):
        lags = np.arange(max_lag + 1)
        for label, res in (("before", before[:, k]), ("after", after[:, k])):
            ax.plot(lags, autocorrelation(res - res.mean(), max_lag), lw=0.9, label=label)
        ax.axhspan(-band, band, color="grey", alpha=0.25, label="95 % band of white noise")
        ax.set_ylabel(f"acf {name}")
        ax.legend(loc="upper right", fontsize="small")
    axes[-1, 0].set_xlabel("lag [samples]")
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _with_se(values: Mapping[str, float], errors: Mapping[str, float]) -> str:
    return ", ".join(f"{md_code(n)} = {v:.4g}" + (f" ± {errors[n]:.2g}" if n in errors else "")
                     for n, v in values.items())


def alternatives_md(summary: Mapping[str, object]) -> list[str]:
    """The explanations the held-out evidence cannot tell apart, as a table (empty without)."""
    alternatives = summary.get("alternatives") or []
    if not alternatives:
        return []
    lines = ["## Alternatives", "",
             "Explanations the held-out evidence cannot tell apart; the first is in the augmented FMU.", "",
             "| effects | parameters | held-out RMSE [x noise] | improvement | best better by [SE] | note |",
             "|---|---|---|---|---|---|"]
    for a in alternatives:  # type: ignore[union-attr]
        sc = a["scores"]
        note = "; ".join(a.get("implausible") or []) or ""
        lines.append(f"| {md_cell(' + '.join(a['names']))} | {md_cell(_with_se(a['parameters'], a['standard_errors']))} "
                     f"| {sc['holdout_rmse']:.3g} | {100 * sc['holdout_improvement']:.1f} % | {sc['z_vs_best']:.2g} "
                     f"| {md_cell(note)} |")
    if summary.get("alternatives_note"):
        lines += ["", f"Where they differ: {md_text(summary['alternatives_note'])}"]
    return [*lines, ""]


def nominal_md(summary: Mapping[str, object]) -> list[str]:
    """The nominal parameters refitted (those the log determines), with standard errors."""
    nominal = summary.get("nominal") or {}
    refitted = nominal.get("refitted") or []  # type: ignore[union-attr]
    if not refitted:
        return []
    refit = summary.get("refit") or {}
    errors = refit.get("standard_errors") or nominal.get("choice", {}).get("baseline_standard_errors") or {}  # type: ignore[union-attr]
    lines = ["## Nominal parameters refitted", "",
             "The log determines these (docs/discovery.md#nominal-refit); the others keep their nominal values.", "",
             "| parameter | nominal refit (baseline) | augmented |",
             "|---|---|---|"]
    for n in refitted:
        se = f" ± {errors[n]:.2g}" if n in errors else ""
        lines.append(f"| {md_code(n)} | {nominal['baseline'][n]:.5g} | {nominal['augmented'][n]:.5g}{se} |")  # type: ignore[index]
    return [*lines, ""]


def markdown(summary: Mapping[str, object], table_text: str, figures: Sequence[str]) -> str:
    lines = [f"# trms diagnose: {md_text(summary['log'])}", "", f"**Verdict: {md_code(summary['verdict'])}**", ""]
    effects = summary.get("effects") or []
    if effects:
        lines.append("Accepted effects, best first:")
        lines.append("")
        for e in effects:
            params = ", ".join(f"{md_code(k)} = {v:.4g}" for k, v in e["parameters"].items())
            lines.append(f"- {md_code(e['name'])}: {params}")
        lines.append("")
    if summary.get("statement"):
        lines += [md_text(summary["statement"]), ""]
    if summary.get("signature"):
        lines += [f"Remaining structure: {md_text(summary['signature'])}", ""]
    lines += alternatives_md(summary)
    lines += ["## Before and after", "", "```", table_text.replace("`", "'"), "```", ""]
    lines += nominal_md(summary)
    candidates = summary.get("candidates") or []
    if candidates:
        lines += ["## Candidates tried", "", "| candidate | kind | held-out improvement | accepted | reason |",
                  "|---|---|---|---|---|"]
        for c in candidates:
            improvement = c["scores"].get("holdout_improvement")
            shown = "" if improvement is None else f"{100 * improvement:.1f} %"
            lines.append(f"| {md_code(c['name'])} | {md_cell(c['kind'])} | {shown} | {c['accepted']} | "
                         f"{md_cell(c.get('summary') or c['reason'])} |")
        lines.append("")
    lines += ["## Plots", ""] + [f"![{md_text(name)}]({name})" for name in figures]
    notes = summary.get("notes") or []
    if notes:
        lines += ["", "## Notes", ""] + [f"- {md_text(n)}" for n in notes]
    return "\n".join(lines) + "\n"
