"""What report.html and report.md say, from synthetic summaries: short candidate reasons, value ±
standard error, units and ranges from the registry and modelDescription.xml, the keys discovery
adds (verdicts, alternatives, a refit's standard errors, a candidate's summary) and their absence,
and text from the log escaped in both writers."""

from __future__ import annotations

import os
import re
from html.parser import HTMLParser
from pathlib import Path

import pytest

from hostile_paths import NAMES
from trms.markup import visible
from trms.pipeline import html_report
from trms.pipeline.document import VERDICTS, content, uncertain
from trms.pipeline.reasons import GENERIC, candidate_reason, short_reason
from trms.pipeline.report import markdown

# ---- short reasons ---------------------------------------------------------------------------

#: Full reasons as discovery writes them (scoring.py, selection.py, fitting.py), and the words
#: their sentence must hold.
REASONS = [
    ("held-out RMSE improvement 3.2 % < 10 %", "its held-out gain (3 %) is below the 10 % threshold"),
    (("BIC does not decrease (+6.84); held-out RMSE improvement 0.3 % < 10 %; held-out MSE decrease 0.99 "
      "standard errors < 3"), "its held-out gain (0.3 %) is below the 10 % threshold"),
    ("held-out MSE decrease 2.3 standard errors < 3", "could be chance (needs 3)"),
    (("output-error fit failed: simulation failed at {'f_vpsi': 0.0024, 'f_cpsi': 0.000569, 'f_sphi': 0.00406}: "
      "parameter f_sphi = 0.00406011 must be 0 (off) or at least the Coulomb level f_cphi"),
     "the model could not be simulated at a trial value"),
    ("output-error fit failed: start value f_cpsi = 1.15695e-10 is outside its bounds [5.69e-06, 0.05]",
     "a start value lies outside the fit's bounds"),
    ("refit of f_vpsi, c_dpsi failed by single and multiple shooting: singular", "did not converge from any start"),
    ("grid prescreen: no start value on its grid lowers the fit cost (168.5 >= baseline 8.294)",
     "no start value on its grid fits better than the baseline"),
    ("weak-form prescreen: t = -3.21 (needs > -2, i.e. not the wrong sign)", "wrong sign"),
    ("not observable in this log (its axis is locked, its input is zero, or it needs a cable the multi-turn yaw lacks)",
     "not observable in this log"),
    ("passes, but pitch_quadratic_drag improves the held-out RMSE more", "pitch_quadratic_drag improves"),
    ("explains no better than the catalog effect yaw_quadratic_drag (catalog preferred)", "yaw_quadratic_drag"),
    (("switching the effect off at the refitted nominal values changes the held-out RMSE by only 0.4 % "
      "(0.86 standard errors): the gain is the nominal refit's"), "refitting the nominal parameters"),
    ("cable_cubic_stiffness: C_c3 = 1.65858e-15 outside the plausible range [0.0001, 0.05]",
     "its fitted C_c3 lies outside the plausible range"),
    ("relative standard error 2.4 >= 0.5", "not determined by the log"),
    ("|corr(c_dpsi, f_vpsi)| = 0.991 > 0.98", "c_dpsi cannot be told apart from the accepted f_vpsi"),
    (("BIC does not decrease (+8.9); held-out MSE decrease -0.83 standard errors < 3; the baseline held-out "
      "residual is already consistent with noise"), "already consistent with noise"),
    ("accepted: held-out RMSE -59 % (28.2 standard errors), BIC -308", "cuts the held-out error by 59 %"),
    ("no library term has a determined weak-form coefficient", "generic library"),
]

#: What a short sentence never shows: dict reprs, bounds, comparisons, long numbers.
RAW = re.compile(r"[{}\[\]<>=]|\d\.\d{3,}|e-\d")


@pytest.mark.parametrize("reason, words", REASONS)
def test_each_known_reason_becomes_one_short_sentence(reason: str, words: str) -> None:
    sentence = short_reason(reason)
    assert words in sentence
    assert not RAW.search(sentence), sentence
    assert len(sentence) <= 100 and ";" not in sentence


def test_an_unknown_reason_falls_back_to_the_generic_sentence() -> None:
    assert short_reason("the moon is in the wrong phase {'x': 1}") == GENERIC
    assert short_reason("") == GENERIC


def test_a_candidates_own_summary_is_shown_as_it_is() -> None:
    own = {"reason": "held-out RMSE improvement 3.2 % < 10 %", "summary": "too small a gain on held-out data"}
    assert candidate_reason(own) == "too small a gain on held-out data"
    assert candidate_reason({**own, "summary": None}) == "its held-out gain (3 %) is below the 10 % threshold"
    assert candidate_reason({}) == GENERIC


# ---- numbers ---------------------------------------------------------------------------------


@pytest.mark.parametrize("value, se, shown", [
    (5.014e-4, 1.7e-4, "(5.0 ± 1.7) × 10⁻⁴"),
    (1.0007484e-3, 9.4527e-6, "(1.0007 ± 0.0095) × 10⁻³"),
    (-0.02959, 3.1e-4, "(-2.959 ± 0.031) × 10⁻²"),
    (12.347, 0.26, "(1.235 ± 0.026) × 10¹"),
    (0.5, None, "0.5"),
    (0.5, float("nan"), "0.5"),
])
def test_value_and_standard_error_share_one_decimal_place(value: float, se: float | None, shown: str) -> None:
    assert uncertain(value, se) == shown


# ---- content from synthetic summaries ------------------------------------------------------


def summary(**extra: object) -> dict[str, object]:
    metrics = {"held_out": {"psi": {"rmse": 3.1e-3, "fit_percent": 99.3}},
               "whole": {"psi": {"rmse": 2.4e-3, "fit_percent": 99.5}}}
    after = {"held_out": {"psi": {"rmse": 4.8e-4, "fit_percent": 99.9}},
             "whole": {"psi": {"rmse": 4.8e-4, "fit_percent": 99.9}}}
    base: dict[str, object] = {
        "log": "run.csv", "verdict": "effect_found", "baseline": metrics, "augmented": after,
        "noise_sigma": {"psi": 4.9e-4},
        "effects": [{"name": "pitch_quadratic_drag", "parameters": {"c_dpsi": 5.014e-4},
                     "evidence": {"standard_errors": {"c_dpsi": 1.7e-4}, "relative_improvement": 0.59,
                                  "holdout_z": 28.2, "bic_delta": -308.0, "plausibility": "plausible"}}],
        "candidates": [{"name": "input_delay", "kind": "structural", "accepted": False, "scores": {"round": 1.0},
                        "reason": "output-error fit failed: start value T_d = 1e-12 is outside its bounds [0, 0.4]"}],
        "nominal": {"refitted": ["f_vpsi"], "baseline": {"f_vpsi": 4.17e-3}, "augmented": {"f_vpsi": 2.4e-3}},
        "refit": {"method": "single_shooting"}, "notes": [], "signature": None,
    }
    return {**base, **extra}


def test_effects_show_units_ranges_meaning_and_standard_errors() -> None:
    c = content(summary())
    (effect,) = c.effects
    (row,) = effect["parameters"]
    assert row == {"name": "c_dpsi", "value": "(5.0 ± 1.7) × 10⁻⁴", "unit": "N.m.s2/rad2", "relative_se": "33.9 %",
                   "plausible": "1e-05 … 0.005"}
    assert "aerodynamic drag" in effect["meaning"]
    assert [r["unit"] for r in c.metrics] == ["rad", "rad"]
    assert c.metrics[0]["change"] == "-84.5 %"
    assert c.refit == [{"name": "f_vpsi", "unit": "N.m.s/rad", "baseline": "0.00417", "augmented": "0.0024",
                        "provenance": "default 0.0024 (Table 2 tuned)"}]
    assert c.candidates[0]["reason"] == "the fit could not start: a start value lies outside the fit's bounds"


def test_refit_standard_errors_and_reasons_are_shown_when_present() -> None:
    s = summary(refit={"method": "multiple_shooting", "standard_errors": {"f_vpsi": 1.2e-4}})
    s["nominal"]["choice"] = {"baseline_standard_errors": {"f_vpsi": 3e-5},  # type: ignore[index]
                              "parameters": {"f_vpsi": {"refitted": True, "reason": "determined: one prior SD changes chi2 by 1.6e+06"}}}
    c = content(s)
    assert c.refit[0]["augmented"] == "(2.40 ± 0.12) × 10⁻³" and c.refit[0]["baseline"] == "(4.170 ± 0.030) × 10⁻³"
    assert c.refit[0]["provenance"] == "default 0.0024 (Table 2 tuned); refitted: the log determines it"
    assert c.refit_method == "multiple shooting"


@pytest.mark.parametrize("verdict", sorted(VERDICTS))
def test_every_verdict_has_its_own_sentence(verdict: str) -> None:
    sentences = {v: content(summary(verdict=v)).sentence for v in VERDICTS}
    assert len(set(sentences.values())) == len(VERDICTS)
    assert "Verdict:" not in sentences[verdict]
    assert content(summary(verdict="something_new")).sentence == "Verdict: something_new."


ALTERNATIVES = [
    {"names": ["pitch_quadratic_drag"], "parameters": {"c_dpsi": 1.0e-3}, "standard_errors": {"c_dpsi": 2e-5},
     "scores": {"holdout_rmse": 1.02, "holdout_improvement": 0.58, "holdout_z": 28.0}, "implausible": []},
    {"names": ["pitch_cubic_stiffness", "stribeck_friction"], "parameters": {"C_psi3": -0.03, "f_spsi": 1e-3},
     "standard_errors": {}, "scores": {"holdout_rmse": 1.10, "holdout_improvement": 0.51, "holdout_z": 25.0, "z_vs_best": 1.24},
     "implausible": ["f_spsi"]},
]


def test_alternatives_are_listed_best_first_with_their_note() -> None:
    c = content(summary(verdict="ambiguous", alternatives=ALTERNATIVES,
                        alternatives_note="they differ in how the pitch damping grows with speed"))
    assert [a["names"] for a in c.alternatives] == ["pitch_quadratic_drag", "pitch_cubic_stiffness + stribeck_friction"]
    assert [a["best"] for a in c.alternatives] == [True, False]
    assert c.alternatives[0]["improvement"] == "58.0 %" and c.alternatives[1]["implausible"] == "f_spsi"
    assert c.alternatives[0]["parameters"][0]["value"] == "(1.000 ± 0.020) × 10⁻³"
    assert [a["z_vs_best"] for a in c.alternatives] == ["", "1.2"]
    page = html_report.render(c, Path("."))
    assert "they differ in how the pitch damping grows with speed" in page
    assert "pitch_cubic_stiffness + stribeck_friction" in page and "best: in the augmented FMU" in page
    assert "they differ in how" in markdown(c)


def test_todays_summaries_without_the_new_keys_render() -> None:
    bare = summary()
    for key in ("noise_sigma", "refit", "nominal", "notes", "signature"):
        bare.pop(key)
    c = content(bare)
    assert c.alternatives == [] and c.refit == [] and c.alternatives_note == ""
    page = html_report.render(c, Path("."))
    assert "This report lists no alternatives." in page and "No nominal parameter was refitted." in page
    assert "This report lists no alternatives." in markdown(c)


# ---- escaping ---------------------------------------------------------------------------------

HOSTILE = "<script>alert('x')</script> \"quoted\" & 'single' Messung_ψ_°\n<img src=x onerror=alert(1)>"


class _Collect(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.tags: list[str] = []
        self.attrs: list[tuple[str, str | None]] = []
        self.text: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.tags.append(tag)
        self.attrs += attrs

    def handle_data(self, data: str) -> None:
        self.text.append(data)


def hostile_content(tmp_path: Path):
    png = tmp_path / "traces.png"
    png.write_bytes(b"\x89PNG\r\n\x1a\n")
    s = summary(log=HOSTILE, notes=[HOSTILE, "column psi[deg] <b>bold</b>"], signature=HOSTILE,
                alternatives_note=HOSTILE, alternatives=ALTERNATIVES)
    s["candidates"] = [{**s["candidates"][0], "name": HOSTILE, "summary": HOSTILE}]  # type: ignore[index]
    return content(s, [{"file": "traces.png", "title": HOSTILE, "caption": HOSTILE}])


def test_html_escapes_every_text_from_the_log(tmp_path: Path) -> None:
    page = html_report.render(hostile_content(tmp_path), tmp_path)
    parsed = _Collect()
    parsed.feed(page)
    assert "script" not in parsed.tags and parsed.tags.count("img") == 1
    assert not any(name.startswith("on") for name, _ in parsed.attrs)
    text = "".join(parsed.text)
    shown = HOSTILE.replace("\n", "\\n")  # a newline in a name is shown as its escape, as on the terminal
    assert text.count(shown) >= 6
    assert "<script" not in page and "<img src=x" not in page and "<b>" not in page


def test_markdown_escapes_every_text_from_the_log(tmp_path: Path) -> None:
    text = markdown(hostile_content(tmp_path))
    assert "<script>" not in text and "<img" not in text and "<b>" not in text
    assert "Messung\\_ψ\\_°" in text and "&lt;script&gt;" in text
    assert not any(line.startswith("<img") for line in text.splitlines())


# ---- hostile log names (tests/hostile_paths.py) ----------------------------------------------


@pytest.mark.parametrize("case", NAMES, ids=[c[0] for c in NAMES])
def test_hostile_log_names_are_the_pages_text_and_nothing_else(case: tuple[str, str | bytes, str]) -> None:
    """diagnose puts ``visible(source)`` into the summary: each hostile name of the loader's corpus
    must come out of the page's parser as that text, one title and one heading, no element of its own."""
    name = visible(os.fsdecode(case[1]))
    page = html_report.render(content(summary(log=name)), Path("."))
    parsed = _Collect()
    parsed.feed(page)
    assert parsed.tags.count("title") == 1 and parsed.tags.count("h1") == 1 and "b" not in parsed.tags
    assert "".join(parsed.text).count(name) == 2  # the title and the heading
    heading = markdown(content(summary(log=name))).splitlines()[0]
    assert "<" not in heading and "\n" not in heading and heading.startswith("# trms diagnose: ")
