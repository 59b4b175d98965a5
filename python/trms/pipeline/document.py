"""What a ``trms diagnose`` report says, as plain text and numbers, from ``report.json``'s summary.

report.html and report.md are both written from :func:`content`, so they say the same things;
this module only formats (units from ``modelDescription.xml``, plausible ranges and meanings from
the effect registry, ``value ± standard error``) and never escapes: the writers do
(:mod:`trms.pipeline.html` through jinja2's autoescape, :mod:`trms.pipeline.report` through
:mod:`trms.markup`). Keys the summary may lack (alternatives, a refit's standard errors, a
candidate's summary sentence) are left out of the content rather than invented.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from trms.model import effects
from trms.model.description import variable
from trms.pipeline.figures import unit
from trms.pipeline.reasons import candidate_reason

Row = dict[str, str]

VERDICTS = {
    "effect_found": "The log calls for {effects}, and with it the residual is explained.",
    "partially_explained": "{effects} explain part of the residual; structure remains that no accepted effect "
                           "explains.",
    "ambiguous": "Several effects explain the log about equally well; the report shows the best, {effects}, "
                 "and its alternatives.",
    "no_significant_effect": "The calibrated paper model explains the log: the residual is consistent with "
                             "measurement noise on every channel.",
    "unexplained_residual": "The residual holds structure that no effect of the catalog explains.",
}

_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def number(value: object, digits: int = 4) -> str:
    """A value with ``digits`` significant digits ('n/a' for None, NaN or a non-number)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return "n/a"
    return f"{value:.{digits}g}"


def uncertain(value: float, se: float | None) -> str:
    """``value ± se`` with the standard error to two significant digits and the value to the same
    decimal place, under one power of ten: ``(5.0 ± 1.7) × 10⁻⁴``."""
    if se is None or not isinstance(se, (int, float)) or not math.isfinite(se) or se <= 0 or not math.isfinite(value):
        return number(value)
    exponent = math.floor(math.log10(abs(value))) if value != 0 else math.floor(math.log10(se))
    places = max(0, exponent - (math.floor(math.log10(se)) - 1))
    scale = 10.0**exponent
    body = f"{value / scale:.{places}f} ± {se / scale:.{places}f}"
    return body if exponent == 0 else f"({body}) × 10{str(exponent).translate(_SUPERSCRIPT)}"


def _count(value: object) -> str:
    """A score such as a z or a BIC difference: one decimal below 10, none above."""
    if number(value) == "n/a":
        return "n/a"
    return f"{value:.1f}" if abs(value) < 10 else f"{value:.0f}"  # type: ignore[arg-type]


def percent(fraction: object) -> str:
    return "n/a" if number(fraction) == "n/a" else f"{100 * float(fraction):.1f} %"  # type: ignore[arg-type]


def _provenance(name: str) -> str:
    try:
        v = variable(name)
    except KeyError:
        return ""
    return f"default {number(v.start)}" + (f" ({v.provenance})" if v.provenance else "")


def _nominal_provenance(summary: Mapping[str, object], name: str) -> str:
    """Where the nominal value of ``name`` comes from: the rig profile or a parameter file that set
    it, else modelDescription.xml's default."""
    entry = ((summary.get("rig") or {}).get("values") or {}).get(name)  # type: ignore[union-attr]
    if not entry:
        return _provenance(name)
    return f"{entry['source']} {number(entry['value'])}" + (f" ({entry['note']})" if entry.get("note") else "")


@dataclass(frozen=True)
class Content:
    """Everything a report shows, formatted."""

    log: str
    verdict: str
    sentence: str
    evidence: list[str]
    metrics: list[Row]
    effects: list[dict[str, object]]
    alternatives: list[dict[str, object]]
    alternatives_note: str
    refit: list[Row]
    refit_method: str
    candidates: list[Row]
    signature: str
    notes: list[str]
    figures: list[Row] = field(default_factory=list)
    #: The rig profile the nominal model is, and the values set beyond the defaults with their sources.
    rig: str = ""
    nominal: list[Row] = field(default_factory=list)


def _effect_names(summary: Mapping[str, object]) -> str:
    names = [str(e["name"]) for e in summary.get("effects") or []]  # type: ignore[union-attr]
    return " + ".join(names) if names else "no effect"


def verdict_sentence(summary: Mapping[str, object]) -> str:
    """Discovery's own statement of the verdict when the summary has one, else the verdict's sentence."""
    statement = summary.get("statement")
    if isinstance(statement, str) and statement.strip():
        return statement.strip()
    verdict = str(summary.get("verdict"))
    template = VERDICTS.get(verdict, "Verdict: {verdict}.")
    text = template.format(effects=_effect_names(summary), verdict=verdict)
    return text[0].upper() + text[1:]


def evidence(summary: Mapping[str, object]) -> list[str]:
    """The facts behind the verdict: the largest held-out change, and how the residual after
    compares with the noise on each channel."""
    out: list[str] = []
    base, aug = summary.get("baseline") or {}, summary.get("augmented") or {}
    held_b, held_a = base.get("held_out") or {}, aug.get("held_out") or {}  # type: ignore[union-attr]
    sigma = summary.get("noise_sigma") or {}
    diag = (summary.get("diagnostics") or {}).get("augmented") or {}  # type: ignore[union-attr]
    for ch, before in held_b.items():
        after = held_a.get(ch)
        if not after:
            continue
        rb, ra = before["rmse"], after["rmse"]
        change = f" ({100 * (ra / rb - 1):+.0f} %)" if rb else ""
        line = f"held-out {ch} RMSE {number(rb)} → {number(ra)} {unit(ch)}{change}"
        if ch in sigma:
            line += f"; measurement noise σ = {number(sigma[ch], 2)} {unit(ch)}"  # type: ignore[index]
        if ch in diag:
            line += "; the residual is consistent with noise" if diag[ch].get("consistent_with_noise") else \
                "; the residual is not consistent with noise"
        out.append(line)
    for e in summary.get("effects") or []:  # type: ignore[union-attr]
        ev = e.get("evidence") or {}
        if "relative_improvement" in ev:
            out.append(f"{e['name']}: held-out error {percent(-ev['relative_improvement'])} "
                       f"({_count(ev.get('holdout_z'))} standard errors), BIC {_count(ev.get('bic_delta'))}")
    return out


def fit_cell(entry: Mapping[str, float]) -> str:
    """fit % where it means something, else RMSE in noise units (a flat channel)."""
    fit = entry.get("fit_percent")
    if fit is not None and math.isfinite(fit):
        return f"{fit:.1f}"
    ratio = entry.get("noise_ratio")
    return f"flat, {ratio:.2f}x noise" if ratio is not None and math.isfinite(ratio) else "n/a"


def metric_rows(summary: Mapping[str, object]) -> list[Row]:
    rows: list[Row] = []
    base, aug = summary.get("baseline") or {}, summary.get("augmented") or {}
    for segment in ("held_out", "whole"):
        for ch, before in (base.get(segment) or {}).items():  # type: ignore[union-attr]
            after = aug[segment][ch]  # type: ignore[index]
            change = after["rmse"] / before["rmse"] - 1 if before["rmse"] else math.nan
            rows.append({"channel": ch, "unit": unit(ch), "segment": segment.replace("_", "-"),
                         "rmse_before": number(before["rmse"]), "rmse_after": number(after["rmse"]),
                         "change": percent(change), "fit_before": fit_cell(before),
                         "fit_after": fit_cell(after)})
    return rows


def _parameter_row(name: str, value: object, se: object) -> Row:
    q = effects.parameter(name)
    shown = uncertain(float(value), se) if isinstance(value, (int, float)) else str(value)  # type: ignore[arg-type]
    rel = f"{100 * float(se) / abs(float(value)):.1f} %" if isinstance(se, (int, float)) and isinstance(
        value, (int, float)) and value and math.isfinite(se) else ""
    plausible = f"{q.low:g} … {q.high:g}" if q is not None else ""
    return {"name": name, "value": shown, "unit": unit(name), "relative_se": rel, "plausible": plausible}


def effect_blocks(summary: Mapping[str, object]) -> list[dict[str, object]]:
    out: list[dict[str, object]] = []
    for e in summary.get("effects") or []:  # type: ignore[union-attr]
        ev = e.get("evidence") or {}
        ses = ev.get("standard_errors") or {}
        declared = effects.CATALOG.get(str(e["name"]))
        meaning = declared.description if declared is not None else ""
        if "expression" in ev:
            meaning = f"{meaning}: torque {ev['expression']}" if meaning else str(ev["expression"])
        out.append({"name": str(e["name"]), "meaning": meaning,
                    "parameters": [_parameter_row(n, v, ses.get(n)) for n, v in e["parameters"].items()],
                    "plausibility": ev.get("plausibility") if isinstance(ev.get("plausibility"), str) else
                    "outside the plausible range"})
    return out


def alternative_blocks(summary: Mapping[str, object]) -> list[dict[str, object]]:
    out: list[dict[str, object]] = []
    for k, alt in enumerate(summary.get("alternatives") or []):  # type: ignore[union-attr]
        scores = alt.get("scores") or {}
        ses = alt.get("standard_errors") or {}
        out.append({"names": " + ".join(map(str, alt.get("names") or [])), "best": k == 0,
                    "parameters": [_parameter_row(n, v, ses.get(n)) for n, v in (alt.get("parameters") or {}).items()],
                    "improvement": percent(scores.get("holdout_improvement")),
                    "z": number(scores.get("holdout_z"), 3),
                    "z_vs_best": "" if k == 0 else number(scores.get("z_vs_best"), 2),
                    "rmse": number(scores.get("holdout_rmse"), 3),
                    "implausible": ", ".join(map(str, alt.get("implausible") or [])) or "none"})
    return out


def refit_rows(summary: Mapping[str, object]) -> list[Row]:
    """The refitted nominal parameters, before and after (± their standard errors when the summary
    has them), the default's source, and whether discovery chose it because the log determines
    it (its numbers stay in report.json)."""
    nominal = summary.get("nominal") or {}
    ses = (summary.get("refit") or {}).get("standard_errors") or {}  # type: ignore[union-attr]
    choice = nominal.get("choice") or {}  # type: ignore[union-attr]
    base_ses = choice.get("baseline_standard_errors") or {}  # type: ignore[union-attr]
    why = choice.get("parameters") or {}  # type: ignore[union-attr]
    rows: list[Row] = []
    for name in nominal.get("refitted") or []:  # type: ignore[union-attr]
        chosen = (why.get(name) or {}).get("refitted")  # type: ignore[union-attr]
        provenance = _nominal_provenance(summary, name) + ("; refitted: the log determines it" if chosen else "")
        rows.append({"name": name, "unit": unit(name),
                     "baseline": uncertain(float(nominal["baseline"][name]), base_ses.get(name)),  # type: ignore[index]
                     "augmented": uncertain(float(nominal["augmented"][name]), ses.get(name)),  # type: ignore[index]
                     "provenance": provenance})
    return rows


def rig_line(summary: Mapping[str, object]) -> str:
    """The rig profile and its structural facts, in one sentence."""
    rig = summary.get("rig") or {}
    if not rig:
        return ""
    facts = rig.get("facts") or {}  # type: ignore[union-attr]
    yaw = "multi-turn yaw" if facts.get("multi_turn_yaw") else "yaw within one turn"
    inputs = "PWM duty inputs" if facts.get("pwm_inputs") else "inputs in volts"
    return (f"Rig profile {rig.get('rig')}: {rig.get('description')}; {yaw}, {inputs}, "  # type: ignore[union-attr]
            f"logs at {number(facts.get('sample_rate'))} Hz.")


def nominal_rows(summary: Mapping[str, object]) -> list[Row]:
    """Each nominal value the rig profile or a parameter file set, and its source; every other
    value is modelDescription.xml's default."""
    values = (summary.get("rig") or {}).get("values") or {}  # type: ignore[union-attr]
    return [{"name": name, "value": number(entry["value"]), "unit": unit(name),
             "source": str(entry["source"]) + (f" ({entry['note']})" if entry.get("note") else "")}
            for name, entry in values.items()]


def candidate_rows(summary: Mapping[str, object]) -> list[Row]:
    rows: list[Row] = []
    for c in summary.get("candidates") or []:  # type: ignore[union-attr]
        scores = c.get("scores") or {}
        rnd = scores.get("round")
        rows.append({"round": "" if number(rnd) == "n/a" else f"{rnd:.0f}", "name": str(c.get("name")),
                     "kind": str(c.get("kind", "")), "improvement": percent(scores.get("holdout_improvement")),
                     "accepted": "yes" if c.get("accepted") else "no", "reason": candidate_reason(c)})
    return rows


def content(summary: Mapping[str, object], figures: Sequence[Row] = ()) -> Content:
    refit = summary.get("refit") or {}
    return Content(
        log=str(summary.get("log", "")), verdict=str(summary.get("verdict")), sentence=verdict_sentence(summary),
        evidence=evidence(summary), metrics=metric_rows(summary), effects=effect_blocks(summary),
        alternatives=alternative_blocks(summary), alternatives_note=str(summary.get("alternatives_note") or ""),
        refit=refit_rows(summary),
        refit_method=str(refit.get("method", "")).replace("_", " "),  # type: ignore[union-attr]
        candidates=candidate_rows(summary), signature=str(summary.get("signature") or ""),
        notes=[str(n) for n in summary.get("notes") or []], figures=list(figures),  # type: ignore[union-attr]
        rig=rig_line(summary), nominal=nominal_rows(summary))
