"""The pairs family of the sweep (trms.tools.pair_loop): its cases, the classification of a
diagnosis against the hidden truth, the table, a failing case, and one case end to end."""

from __future__ import annotations

import math

import numpy as np
import pytest

from trms.data.synth import SynthSpec, excitation
from trms.model.description import default_parameters
from trms.pipeline.design.plan import threshold
from trms.tools import pair_loop as pl
from trms.tools import sweep

DZ = pl.PAIRS["deadzone_coulomb"]
OFFSET = pl.PAIRS["offset_cable_rest"]


def test_the_pairs_and_their_sides() -> None:
    assert list(pl.PAIRS) == ["deadzone_coulomb", "offset_cable_rest", "quadratic_stribeck"]
    assert [s.effect for s in DZ.sides] == ["input_deadzone", "rotor_coulomb_friction"]
    assert [s.effect for s in pl.PAIRS["quadratic_stribeck"].sides] == ["pitch_quadratic_drag", "stribeck_friction"]
    # the cable rest side is a nominal change: -0.4602 rad (modelDescription.xml) moved by 0.08 rad
    rest = OFFSET.side("phi_0")
    assert rest.effect is None and rest.values == {"phi_0": pytest.approx(-0.4602 + 0.08)}
    assert OFFSET.side("sensor_offset").values == {"phi_offset": 0.08}
    assert OFFSET.effects == ("sensor_offset",) and OFFSET.rival("phi_0").name == "sensor_offset"
    assert rest.spec_fields() == {"parameters": {"phi_0": pytest.approx(-0.3802)}}
    assert DZ.side("input_deadzone").spec_fields() == {"effects": {"input_deadzone": {"u_dz_m": 0.12}}}


@pytest.mark.parametrize("seed", [0, 7, 19])
def test_log_one_of_the_dead_zone_pair_keeps_the_main_command_above_the_dead_zone(seed: int) -> None:
    """The multisine of log 1 is 1.2 +- 0.5 V on the main motor: never below 0.7 V, so never in
    the 0.12 V dead zone, whatever the seed (the input that does not separate the pair)."""
    _, u = excitation(SynthSpec(duration=DZ.duration, excitation=DZ.excitation, seed=seed))
    assert u[:, 0].min() >= 0.7 - 1e-9 > DZ.side("input_deadzone").values["u_dz_m"]


def test_cases_are_both_sides_of_every_chosen_pair_with_seeds_per_case() -> None:
    got = pl.tasks(["deadzone_coulomb"], 3)
    assert [(t.truth, t.seed) for t in got] == [("input_deadzone", s) for s in range(3)] + \
        [("rotor_coulomb_friction", s) for s in range(3)]
    assert len(pl.tasks(None, 20)) == 120


def _report(verdict: str, named: list[str], sets: list[list[str]] = ()) -> dict[str, object]:  # type: ignore[assignment]
    return {"verdict": verdict, "effects": [{"name": n} for n in named],
            "alternatives": [{"names": s} for s in sets]}


@pytest.mark.parametrize(("report", "truth", "want"), [
    (_report("ambiguous", ["rotor_coulomb_friction"], [["rotor_coulomb_friction"], ["input_deadzone"]]),
     "input_deadzone", pl.AMBIGUOUS_TRUTH),
    (_report("ambiguous", ["rotor_coulomb_friction"], [["rotor_coulomb_friction"], ["input_delay"]]),
     "input_deadzone", pl.AMBIGUOUS_RIVAL),
    (_report("ambiguous", ["input_delay"], [["input_delay"], ["input_saturation"]]), "input_deadzone", pl.OTHER),
    (_report("effect_found", ["input_deadzone"]), "input_deadzone", pl.TRUTH),
    (_report("effect_found", ["input_deadzone"]), "rotor_coulomb_friction", pl.RIVAL),
    (_report("effect_found", ["input_deadzone", "input_delay"]), "input_deadzone", pl.OTHER),
    (_report("unexplained_residual", []), "input_deadzone", pl.OTHER),
    (_report("no_significant_effect", []), "input_deadzone", pl.OTHER),
])
def test_classify_a_diagnosis_of_the_dead_zone_pair(report: dict[str, object], truth: str, want: str) -> None:
    assert pl.classify(report, DZ.side(truth), DZ.rival(truth)) == want


@pytest.mark.parametrize(("report", "truth", "want"), [
    # the nominal refit (phi_0) explains the log: the cable rest named, the offset not
    (_report("no_significant_effect", []), "phi_0", pl.TRUTH),
    (_report("no_significant_effect", []), "sensor_offset", pl.RIVAL),
    (_report("effect_found", ["sensor_offset"]), "sensor_offset", pl.TRUTH),
    (_report("effect_found", ["sensor_offset"]), "phi_0", pl.RIVAL),
    (_report("ambiguous", ["sensor_offset"], [["sensor_offset"], ["cable_cubic_stiffness"]]), "phi_0",
     pl.AMBIGUOUS_RIVAL),
    (_report("unexplained_residual", []), "phi_0", pl.OTHER),
])
def test_classify_with_a_nominal_side(report: dict[str, object], truth: str, want: str) -> None:
    assert pl.classify(report, OFFSET.side(truth), OFFSET.rival(truth)) == want


def _outcome(truth: str, seed: int, first: str, sep: float, joint: str) -> pl.PairOutcome:
    return pl.PairOutcome("deadzone_coulomb", truth, seed, "ambiguous", first, "report", sep, sep >= 3.0,
                          "effect_found", joint, 100.0 + seed)


def test_outcome_table_counts_per_pair_and_truth() -> None:
    rows = [_outcome("input_deadzone", 0, pl.AMBIGUOUS_TRUTH, 12.0, pl.TRUTH),
            _outcome("input_deadzone", 1, pl.AMBIGUOUS_TRUTH, 8.0, pl.TRUTH),
            _outcome("input_deadzone", 2, pl.TRUTH, 2.0, pl.CANNOT_SEPARATE),
            _outcome("input_deadzone", 3, pl.OTHER, 10.0, pl.RIVAL),
            _outcome("rotor_coulomb_friction", 0, pl.AMBIGUOUS_TRUTH, math.nan, pl.ERROR)]
    table = pl.outcome_table(rows).splitlines()
    assert len(table) == 4
    # seed 2: no useful design, so log 1's own answer (the truth alone) stands: 3 of 4 answers
    assert table[2] == ("| deadzone_coulomb | input_deadzone | 4 | 2 (50 %) | 1 (25 %) | 9 (2) | 1 (25 %) | "
                        "2 (50 %) | 1 (25 %) | 0 (0 %) | 0 (0 %) | 0 (0 %) | 3 (75 %) | 102 |")
    assert table[3].startswith("| deadzone_coulomb | rotor_coulomb_friction | 1 | 1 (100 %) | 0 (0 %) | - |")
    assert "| 1 (100 %) | 0 (0 %) | 100 |" in table[3]


def test_a_case_that_raises_is_an_error_outcome_not_the_end() -> None:
    out = pl.run_case(pl.PairTask("no_such_pair", "x", 0))
    assert (out.first, out.joint) == (pl.ERROR, pl.ERROR) and "KeyError" in out.error
    assert math.isnan(out.separation)


def test_a_log_on_which_neither_effect_shows_cannot_separate(monkeypatch: pytest.MonkeyPatch) -> None:
    """design's "nothing to separate" (both rivals the baseline on log 1) is cannot_separate at 0
    sigmas, without a design or a second run, not a failed case."""
    import types

    import trms.pipeline.diagnose as diagnose_module
    from trms.pipeline.design.rivals import NothingToSeparate

    def nothing(*args: object) -> None:
        raise NothingToSeparate("neither effect changes the fit of the log: there is nothing to separate")

    monkeypatch.setattr(pl, "first_log", lambda pair, truth, seed, folder: folder / "log1.csv")
    monkeypatch.setattr(diagnose_module, "diagnose",
                        lambda *a, **k: types.SimpleNamespace(summary={"verdict": "no_significant_effect"}))
    monkeypatch.setattr(pl, "design_context", nothing)
    out = pl.run_case(pl.PairTask("quadratic_stribeck", "stribeck_friction", 0))
    assert out.error == "" and out.first_verdict == "no_significant_effect"
    assert (out.joint, out.separation, out.useful) == (pl.CANNOT_SEPARATE, 0.0, False)
    assert "design" not in out.stage_seconds
    assert out.family == "-" and "(-)" not in out.describe()


def test_sweep_refuses_an_unknown_pair() -> None:
    with pytest.raises(sweep.SweepError, match="unknown pairs case 'nope'"):
        sweep.main(["--family", "pairs", "--effects", "nope", "--seeds", "1"])


def test_the_cable_rest_and_a_yaw_offset_are_one_model() -> None:
    """Why offset_cable_rest cannot be separated: the yaw read through an offset d with the cable
    at rest phi_0 is the yaw with the rest at phi_0 + d, from the start moved by d, on any input."""
    from trms.runtime import core

    t = np.arange(0.0, 10.0, 0.01)
    rng = np.random.default_rng(3)
    u = np.repeat(rng.uniform(-2.0, 2.0, (10, 2)), 100, axis=0)
    phi_0 = float(default_parameters()["phi_0"])
    offset = core.simulate(t, u, {"phi_offset": 0.08, "phi_start": 0.1})
    moved = core.simulate(t, u, {"phi_0": phi_0 + 0.08, "phi_start": 0.18})
    np.testing.assert_allclose(offset["phi"], moved["phi"], atol=1e-9)
    np.testing.assert_allclose(offset["psi"], moved["psi"], atol=1e-9)


@pytest.mark.slow
def test_one_case_end_to_end(monkeypatch: pytest.MonkeyPatch) -> None:
    """One case of the loop on an 8 s log of the offset pair (its fits are the cheapest): every
    step runs, the design's rivals are the fitted offset and cable rest, and the outcome is
    consistent with itself (a joint diagnosis exactly when the design reached its threshold)."""
    short = pl.Pair("offset_cable_rest", OFFSET.sides, duration=8.0, equivalent=OFFSET.equivalent)
    monkeypatch.setitem(pl.PAIRS, "offset_cable_rest", short)
    out = pl.run_case(pl.PairTask("offset_cable_rest", "sensor_offset", 0))
    assert out.error == ""
    assert out.design_from == "fitted rivals"
    assert out.first_verdict in ("effect_found", "ambiguous", "no_significant_effect", "unexplained_residual")
    assert out.useful == (out.separation >= threshold(801, 2))  # 8 s at 100 Hz, psi and phi
    assert (out.joint == pl.CANNOT_SEPARATE) == (not out.useful)
    assert ("joint" in out.stage_seconds) == out.useful
    assert out.family in ("levels", "multisine") and f"({out.family})" in out.describe()


def test_the_equivalent_pair_is_noted_under_the_table() -> None:
    rows = [pl.PairOutcome("offset_cable_rest", "phi_0", 0, "no_significant_effect", pl.TRUTH, "fitted rivals",
                           8.6, True, "no_significant_effect", pl.TRUTH, 45.0),
            _outcome("input_deadzone", 0, pl.AMBIGUOUS_TRUTH, 12.0, pl.TRUTH)]
    notes = pl.equivalence_notes(rows).splitlines()
    assert len(notes) == 1 and notes[0].startswith("- offset_cable_rest: equivalent in the model: ")
    assert pl.equivalence_notes(rows[1:]) == ""
