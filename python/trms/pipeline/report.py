"""The outputs of ``trms diagnose``: metrics tables, ``report.json`` and ``report.md`` (the plots are
:mod:`trms.pipeline.figures`, ``report.html`` is :mod:`trms.pipeline.html_report`).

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

from trms.identify.diagnostics import fit_percent, rmse
from trms.markup import md_cell, md_code, md_text
from trms.pipeline.document import Content, fit_cell

Metrics = dict[str, dict[str, dict[str, float]]]  # segment -> channel -> {rmse, fit_percent}
SEGMENTS = ("held_out", "whole")


#: A channel whose standard deviation over a segment is at most this multiple of its noise is
#: flat there: fit % divides the error by the channel's own variation, which is then mostly noise
#: (at 3 sigma a ninth of its variance), so the score says nothing; RMSE / noise is shown instead.
FLAT_NOISE_RATIO = 3.0


def metrics(measured: np.ndarray, predicted: np.ndarray, channels: Sequence[str], holdout: slice,
            sigma: Sequence[float] | None = None) -> Metrics:
    """RMSE, RMSE / noise and NRMSE fit % (MATLAB ``compare``) per channel, on the held-out part and
    the whole log; fit % is NaN where the channel is flat (:data:`FLAT_NOISE_RATIO`)."""
    out: Metrics = {}
    for segment, sl in (("held_out", holdout), ("whole", slice(None))):
        out[segment] = {}
        for k, name in enumerate(channels):
            y, yhat = measured[sl, k], predicted[sl, k]
            entry = {"rmse": rmse(y, yhat), "fit_percent": float(fit_percent(y, yhat))}
            if sigma is not None:
                entry["noise_ratio"] = entry["rmse"] / float(sigma[k])
                if float(np.std(y)) <= FLAT_NOISE_RATIO * float(sigma[k]):
                    entry["fit_percent"] = math.nan
            out[segment][name] = entry
    return out


def table(baseline: Metrics, augmented: Metrics) -> str:
    """The before/after table printed on the terminal and written into report.md."""
    head = f"{'channel':8s} {'segment':9s} {'RMSE before':>12s} {'RMSE after':>12s} {'fit% before':>20s} {'fit% after':>20s}"
    lines = [head, "-" * len(head)]
    for segment in SEGMENTS:
        for name, before in baseline[segment].items():
            after = augmented[segment][name]
            lines.append(f"{name:8s} {segment:9s} {before['rmse']:12.4g} {after['rmse']:12.4g} "
                         f"{fit_cell(before):>20s} {fit_cell(after):>20s}")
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


def _md_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)] + [
        "| " + " | ".join(md_cell(v) for v in row) + " |" for row in rows]


def _md_parameters(rows: Sequence[Mapping[str, str]]) -> list[str]:
    return _md_table(("parameter", "value ± standard error", "unit", "relative SE", "plausible range"),
                     [(r["name"], r["value"], r["unit"], r["relative_se"], r["plausible"]) for r in rows])


def _md_effects(c: Content) -> list[str]:
    lines = ["## Accepted effects", ""]
    if not c.effects:
        return [*lines, "None.", ""]
    for e in c.effects:
        lines += [f"### {md_code(e['name'])}", "", md_text(e["meaning"]), ""]
        if e["plausibility"] != "plausible":
            lines += [f"**Plausibility: {md_text(e['plausibility'])}**", ""]
        lines += [*_md_parameters(e["parameters"]), ""]  # type: ignore[arg-type]
    return lines


def _md_alternatives(c: Content) -> list[str]:
    lines = ["## Alternatives", ""]
    if not c.alternatives:
        return [*lines, "This report lists no alternatives.", ""]
    lines += ["Explanations the held-out evidence cannot tell apart; the first is in the augmented FMU.", ""]
    if c.alternatives_note:
        lines += [f"Where they differ: {md_text(c.alternatives_note)}", ""]
    rows = [(str(a["names"]) + (" (best: in the augmented FMU)" if a["best"] else ""),
             ", ".join(f"{p['name']} = {p['value']} {p['unit']}".strip() for p in a["parameters"]),  # type: ignore[attr-defined]
             str(a["improvement"]), str(a["z"]), str(a["rmse"]), str(a["z_vs_best"]), str(a["implausible"]))
            for a in c.alternatives]
    return [*lines, *_md_table(("effects", "parameters", "held-out improvement", "held-out z", "held-out RMSE / σ",
                                "best better by [SE]", "implausible"), rows), ""]


def _md_nominal(c: Content) -> list[str]:
    """The nominal model: the rig profile, and the values set beyond modelDescription.xml's defaults."""
    lines = ["## Nominal model", ""]
    if c.rig:
        lines += [md_text(c.rig), ""]
    if not c.nominal:
        return [*lines, "Every parameter at its default (modelDescription.xml).", ""]
    rows = [(r["name"], r["value"], r["unit"], r["source"]) for r in c.nominal]
    return [*lines, ("Set by the rig profile or a parameter file (every other parameter: default, "
                     "modelDescription.xml):"), "",
            *_md_table(("parameter", "value", "unit", "source"), rows), ""]


def _md_refit(c: Content) -> list[str]:
    lines = ["## Nominal parameters refitted", ""]
    if not c.refit:
        return [*lines, "No nominal parameter was refitted.", ""]
    method = f" ({md_text(c.refit_method)})" if c.refit_method else ""
    lines += [(f"Refitted by output error on the fit segment{method}: baseline without, augmented with the "
               "accepted effects. Provenance: the nominal value's source (the rig profile, a parameter file, "
               "or modelDescription.xml's default)."), ""]
    rows = [(r["name"], r["baseline"], r["augmented"], r["unit"], r["provenance"]) for r in c.refit]
    header = ("parameter", "baseline", "augmented", "unit", "provenance of the nominal value")
    return [*lines, *_md_table(header, rows), ""]


def markdown(c: Content) -> str:
    """report.md: the same content as report.html, as Markdown; every text from data through
    :mod:`trms.markup`."""
    lines = [f"# trms diagnose: {md_text(c.log)}", "", f"**{md_text(c.sentence)}** ({md_code(c.verdict)})", ""]
    lines += [f"- {md_text(e)}" for e in c.evidence] + ([""] if c.evidence else [])
    if c.signature:
        lines += [f"Remaining structure: {md_text(c.signature)}", ""]
    lines += ["## Before and after", "",
              *_md_table(("channel", "segment", "RMSE before", "RMSE after", "unit", "change", "fit % before",
                          "fit % after"),
                         [(r["channel"], r["segment"], r["rmse_before"], r["rmse_after"], r["unit"], r["change"],
                           r["fit_before"], r["fit_after"]) for r in c.metrics]), ""]
    lines += _md_effects(c) + _md_alternatives(c) + _md_nominal(c) + _md_refit(c)
    lines += ["## Candidates tried", "", "One reason each; every rule and number is in report.json.", "",
              *_md_table(("round", "candidate", "kind", "held-out improvement", "accepted", "reason"),
                         [(r["round"], r["name"], r["kind"], r["improvement"], r["accepted"], r["reason"])
                          for r in c.candidates]), ""]
    lines += ["## Plots", ""]
    for f in c.figures:
        image = [f"![{md_text(f['title'])}]({f['file']})", ""] if f["file"] else []
        lines += [*image, f"*{md_text(f['title'])}.* {md_text(f['caption'])}", ""]
    lines += ["## Notes", ""] + ([f"- {md_text(n)}" for n in c.notes] or ["None."])
    return "\n".join(lines) + "\n"
