"""Discovery that says what the data can tell (docs/discovery.md): the nominal refit of what a log
determines, equivalent explanations reported as alternatives, plausibility as advice, the backward
step's rule and the verdict's allowance for estimation error. Free 2-DOF logs of the sweep's free
family (:mod:`trms.tools.free_sweep`: every nominal parameter drawn from its prior, 40 s, 1.5 mrad
noise, 4096-count encoders)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from trms.data import TRAS_LOGS
from trms.data.logs import load_log
from trms.identify.diagnostics import channel_report, is_consistent_with_noise
from trms.identify.discovery import discover, select_nominal
from trms.identify.discovery.baseline import reaches_stop
from trms.identify.discovery.candidates import CONTACT_BAND, Param, log_setting, nominal_param, nuisance_names
from trms.identify.discovery.scoring import set_supports
from trms.identify.discovery.shooting import Fitted, output_error
from trms.identify.replay import Replay, make_replay
from trms.model.rigs import resolve_inputs
from trms.pipeline.diagnose import _trim_to_release, nominal_pool, stops_reached
from trms.tools import free_sweep


def _free(values: dict[str, float], seed: int) -> tuple[Replay, dict]:
    log, truth = free_sweep.free_log(free_sweep.FreeCase("test", values, ()), seed)
    return make_replay(log), truth


def _se(disc, name: str) -> float:
    return float(disc.refit["standard_errors"][name])


def test_a_free_log_determines_every_nominal_parameter_and_the_refit_finds_them() -> None:
    """Every prior parameter drawn 0-2 SD off: the selection takes all 16 and the baseline's
    values are within 4 standard errors of the truth (family-wise about 1e-3 for 16 normal
    estimates), so the residual is noise: no effect."""
    replay, truth = _free({}, 0)
    disc = discover(replay, pool=nominal_pool(replay), candidates=())
    chosen = disc.nominal_choice["chosen"]
    assert set(chosen) == {n for n in truth if n in nominal_pool(replay)}
    errors = disc.nominal_choice["baseline_standard_errors"]
    off = {n: (disc.baseline[n] - truth[n]) / errors[n] for n in chosen}
    assert all(abs(z) <= 4.0 for z in off.values()), off
    assert disc.verdict == "no_significant_effect", disc.statement


def test_a_log_that_bangs_the_stops_gets_its_baseline_from_the_anchored_start() -> None:
    """Seed 10's PRBS throws the beam against both stops. Single shooting from the nominal values
    is trapped far above the noise (89 x on the fit segment), and the selection at the nominal
    values leaves I_psi and k_tm out; the anchored multiple-shooting start
    (identify.discovery.baseline) takes all 16, within 4 standard errors of the truth (as above),
    and the residual is noise."""
    log, truth = free_sweep.free_log(free_sweep.CASES[free_sweep.CLEAN], 10)
    replay = make_replay(log, parameters=stops_reached(log, resolve_inputs()).overrides)
    assert reaches_stop(replay)
    disc = discover(replay, pool=nominal_pool(replay), candidates=())
    assert disc.nominal_choice["baseline_start"] == "anchored multiple shooting"
    chosen = disc.nominal_choice["chosen"]
    assert {"I_psi", "k_tm"} <= set(chosen)
    errors = disc.nominal_choice["baseline_standard_errors"]
    off = {n: (disc.baseline[n] - truth[n]) / errors[n] for n in chosen}
    assert all(abs(z) <= 4.0 for z in off.values()), off
    assert disc.verdict == "no_significant_effect", disc.statement


def test_a_stop_elsewhere_is_tested_while_the_rig_s_stops_are_on() -> None:
    """Squares on seed 5 bring the yaw to the rig's stop (-2.967 rad), so the baseline has the
    rig's stops on, and end_stop is active in it. The beam strikes a frame at 0.1 rad as well,
    which only the end_stop candidate's fitted positions find (Effect.tested_while_on): before,
    an active effect was never a candidate, and the verdict was unexplained_residual. The position
    is asked for within CONTACT_BAND, a stop hit's penetration, not within its standard error: it
    comes out at 0.0968 +- 0.0002, 15 SE short of the truth, and the verdict is
    partially_explained (docs/results.md)."""
    log, truth = free_sweep.free_log(free_sweep.CASES["end_stop"], 5)
    replay = make_replay(log, parameters=stops_reached(log, resolve_inputs()).overrides)
    assert replay.base["k_stop_phi"] > 0.0 and truth["psi_max"] == 0.1
    disc = discover(replay, pool=nominal_pool(replay), candidates=("end_stop",), max_effects=1)
    assert [e.name for e in disc.effects] == ["end_stop"], disc.statement
    assert abs(disc.values["psi_max"] - 0.1) <= CONTACT_BAND, disc.values["psi_max"]


def test_inertia_is_not_refitted_on_a_free_response_with_the_rotors_off() -> None:
    """Every torque scales with I_psi on a free response: its column lies in the others' span,
    and what remains of it is the forward differences' error, not information."""
    replay = make_replay(_trim_to_release(load_log(TRAS_LOGS / "pitch_free_response.mat")))
    choice = select_nominal(replay, replay.base, nominal_pool(replay), nuisance_names(log_setting(replay)))
    assert choice.chosen == ("G_c", "G_s", "f_vpsi", "f_cpsi")
    assert not choice.to_dict()["parameters"]["I_psi"]["refitted"]


def test_dead_zone_with_commands_through_zero_is_found() -> None:
    """Seed 3 drives the main command through zero (-0.3..1.0), so the rotor reverses: the
    factorial start search at both nominal sets and the polished fit find the dead zone."""
    replay, _ = _free({"u_dz_m": 0.12}, 3)
    disc = discover(replay, pool=nominal_pool(replay),
                    candidates=("input_deadzone", "rotor_coulomb_friction"), max_effects=1)
    assert [e.name for e in disc.effects] == ["input_deadzone"], disc.statement
    assert abs(disc.values["u_dz_m"] - 0.12) <= 3.0 * _se(disc, "u_dz_m") + 1e-3, disc.values["u_dz_m"]


def test_equivalent_explanations_are_reported_as_ambiguous() -> None:
    """The main command never goes below 0.7, so a dead zone of 0.12 and a rotor Coulomb
    friction act alike on this log: the verdict says so, with both and where they differ."""
    replay, _ = _free({"u_dz_m": 0.12}, 0)
    assert float(np.min(replay.u[:, 0])) > 0.5
    disc = discover(replay, pool=nominal_pool(replay),
                    candidates=("input_deadzone", "rotor_coulomb_friction"), max_effects=1)
    assert disc.verdict == "ambiguous", disc.statement
    assert {a.names for a in disc.alternatives} == {("input_deadzone",), ("rotor_coulomb_friction",)}
    assert all(a.scores["z_vs_best"] < 3.0 for a in disc.alternatives)
    assert disc.alternatives_note and "u_m" in disc.alternatives_note
    assert all(a.standard_errors for a in disc.alternatives)


def test_a_gap_made_by_the_estimation_error_is_no_evidence(tmp_path) -> None:
    """The pairs family's first log of seed 1 with the dead zone true (20 s, sixteen nominal
    parameters refitted on 12 s): the dead zone's held-out RMSE came out 1.70 x noise against
    the Coulomb friction's 1.09, 36.5 standard errors of the noise alone apart, and the friction
    was named alone; the true model refitted from its true values reaches 1.13. With each fit's
    estimation error in the standard error the two are alternatives."""
    from trms.tools.pair_loop import PAIRS, first_log

    pair = PAIRS["deadzone_coulomb"]
    replay = make_replay(load_log(first_log(pair, pair.side("input_deadzone"), 1, tmp_path)))
    disc = discover(replay, pool=nominal_pool(replay),
                    candidates=("input_deadzone", "rotor_coulomb_friction"), max_effects=1)
    assert disc.verdict == "ambiguous", disc.statement
    assert {a.names for a in disc.alternatives} == {("input_deadzone",), ("rotor_coulomb_friction",)}


def test_an_implausible_magnitude_is_advice_not_a_veto() -> None:
    """A pitch drag of 0.018, outside the registry's plausible range [1e-5, 5e-3]: still the
    best explanation, named, and flagged; not replaced by the worse-fitting Stribeck friction."""
    replay, _ = _free({"c_dpsi": 0.018}, 0)
    disc = discover(replay, pool=nominal_pool(replay),
                    candidates=("pitch_quadratic_drag", "stribeck_friction"), max_effects=1)
    assert [e.name for e in disc.effects] == ["pitch_quadratic_drag"], disc.statement
    assert disc.decision["implausible_magnitude"] and "Implausible magnitude" in disc.statement
    assert abs(disc.values["c_dpsi"] - 0.018) <= 3.0 * _se(disc, "c_dpsi") + 1e-4


def _fitted(prediction: np.ndarray) -> Fitted:
    return Fitted({}, (), None, prediction)


def test_a_set_keeps_a_member_only_when_it_carries_its_gain() -> None:
    """The backward step's rule: the same prediction with and without a member (it adds
    nothing) drops it; a prediction that removes a large systematic error keeps it."""
    replay, _ = _free({}, 0)
    rng = np.random.default_rng(1)
    truth = replay.measured - replay.sigma * rng.standard_normal(replay.measured.shape)
    bias = 20.0 * replay.sigma * np.sin(np.linspace(0, 30, replay.measured.shape[0]))[:, None]
    keep, numbers = set_supports(replay, _fitted(truth + bias), _fitted(truth), 1)
    assert keep and numbers["holdout_improvement"] > 0.9
    keep, numbers = set_supports(replay, _fitted(truth), _fitted(truth), 1)
    assert not keep and numbers["holdout_improvement"] == 0.0


@pytest.mark.parametrize("ratio", [1.3, 2.0])
def test_rmse_check_allows_exactly_the_stated_estimation_variance(ratio: float) -> None:
    """A white residual of ``ratio`` x the measurement noise (the prediction carries its own
    white error): above 1.5 x sigma the RMSE check fails unless the estimation variance covers
    the excess, RMSE^2 <= (1.5 sigma)^2 + variance; the other tests see white noise throughout."""
    rng = np.random.default_rng(4)
    n, sigma = 4000, 1e-3
    t = np.arange(n) * 0.01
    signal = 0.1 * np.sin(t)
    y = signal + sigma * rng.standard_normal(n)
    model = signal + math.sqrt(ratio**2 - 1.0) * sigma * rng.standard_normal(n)
    plain = channel_report(t, y, model, {}, {}, name="psi")
    excess = plain.metrics.rmse ** 2 - (1.5 * plain.noise.sigma) ** 2
    allowed = channel_report(t, y, model, {}, {}, name="psi", estimation_variance=max(excess, 0.0) * 1.01)
    short = channel_report(t, y, model, {}, {}, name="psi", estimation_variance=max(excess, 0.0) * 0.99)
    assert any("RMSE" in r for r in is_consistent_with_noise(plain).reasons) == (ratio > 1.5)
    assert not any("RMSE" in r for r in is_consistent_with_noise(allowed).reasons)
    assert any("RMSE" in r for r in is_consistent_with_noise(short).reasons) == (ratio > 1.5)


def test_free_sweep_runs_a_seeded_case_and_prints_its_tables(capsys: pytest.CaptureFixture[str]) -> None:
    """The CI's quick, seeded subset of the free family: one clean log, its three tables."""
    from trms.tools import sweep

    assert sweep.main(["--family", "free", "--seeds", "1", "--effects", "clean", "--jobs", "1"]) == 0
    out = capsys.readouterr().out
    assert "| clean | 1 | 1 (100 %) |" in out, out
    assert "clean logs: a false effect 0.0 % of 1" in out


def test_free_sweep_classifies_outcomes() -> None:
    """What counts as right: an expected effect named, or inside an ambiguous pair; a single
    other name is wrong; of two true effects, one named and nothing false is incomplete; a catalog
    name for structure outside the catalog is wrong."""
    from trms.identify.discovery import Alternative, Discovery
    from trms.identify.discovery.results import AcceptedEffect

    def disc(verdict: str, named: tuple[str, ...], alts: tuple[tuple[str, ...], ...] = ()) -> Discovery:
        return Discovery(verdict, tuple(AcceptedEffect(n, {}, {}) for n in named), (), {}, None,
                         alternatives=tuple(Alternative(a, {}, {}, {}) for a in alts))

    drag = free_sweep.FreeCase("d", {}, ("pitch_quadratic_drag",))
    assert free_sweep.classify(drag, disc("effect_found", ("pitch_quadratic_drag",))) == "right"
    assert free_sweep.classify(drag, disc("partially_explained", ("stribeck_friction",))) == "wrong"
    assert free_sweep.classify(drag, disc("ambiguous", ("stribeck_friction",),
                                          (("stribeck_friction",), ("pitch_quadratic_drag",)))) == "ambiguous_right"
    three = (("a",), ("b",), ("pitch_quadratic_drag",))
    assert free_sweep.classify(drag, disc("ambiguous", ("a",), three)) == "ambiguous_wrong"
    assert free_sweep.classify(drag, disc("unexplained_residual", ())) == "missed"
    pair = free_sweep.FreeCase("p", {}, ("pitch_quadratic_drag", "input_deadzone"))
    assert free_sweep.classify(pair, disc("effect_found", ("input_deadzone",))) == "incomplete"
    assert free_sweep.classify(pair, disc("effect_found", ("input_deadzone", "sensor_offset"))) == "wrong"
    assert free_sweep.classify(pair, disc("effect_found", ("input_deadzone", "pitch_quadratic_drag"))) == "right"
    outside = free_sweep.FreeCase("o", {}, None)
    assert free_sweep.classify(outside, disc("effect_found", ("generic_term",))) == "generic"
    assert free_sweep.classify(outside, disc("effect_found", ("sensor_offset",))) == "catalog_name"
    assert free_sweep.classify(free_sweep.FreeCase("c"), disc("no_significant_effect", ())) == "clean_ok"


def test_augmented_fmu_description_says_that_alternatives_exist() -> None:
    """The augmented FMU carries the best set; its description names the others (XML-escaped)."""
    import xml.etree.ElementTree as ET

    from trms.identify.discovery import Alternative, Discovery
    from trms.pipeline.diagnose import _fmu_note
    from trms.runtime.augment import model_description_with

    alts = (Alternative(("input_deadzone",), {}, {}, {}), Alternative(("rotor_coulomb_friction",), {}, {}, {}))
    note = _fmu_note(Discovery("ambiguous", (), (), {}, None, alternatives=alts))
    root = ET.fromstring(model_description_with({}, "log<&>.csv", note=note + " <x>"))
    description = root.get("description") or ""
    assert "carries input_deadzone" in description and "rotor_coulomb_friction" in description
    assert description.endswith("<x>")  # the XML writer escaped it; parsing gives the text back


def test_a_truth_that_does_not_simulate_is_drawn_again(monkeypatch: pytest.MonkeyPatch) -> None:
    """A truth whose simulation fails is drawn again: the log comes from the next draw, which its
    source names, and its truth is that draw's. A case that never simulates (a softening pitch
    spring no stop can hold: the yaw rate runs away) is one error."""
    from trms.runtime import core

    measured = free_sweep._measured
    calls: list[int] = []

    def first_fails(*args: object) -> object:
        calls.append(1)
        if len(calls) == 1:
            raise core.CoreError("the first draw does not simulate", 1)
        return measured(*args)  # type: ignore[arg-type]

    case = free_sweep.CASES["clean"]
    monkeypatch.setattr(free_sweep, "_measured", first_fails)
    log, truth = free_sweep.free_log(case, 0)
    assert ":draw1:" in log.source and len(calls) == 2
    assert truth["I_psi"] == free_sweep.draw_nominal(free_sweep.REDRAW_STRIDE)["I_psi"]
    monkeypatch.setattr(free_sweep, "_measured", measured)
    hopeless = free_sweep.FreeCase("escape", {"C_psi3": -1000.0}, ("pitch_cubic_stiffness",))
    with pytest.raises(free_sweep.FreeSweepError, match="no truth of 10 draws simulates"):
        free_sweep.free_log(hopeless, 0)


@pytest.mark.parametrize(("case", "seed", "axis"), [("clean", 10, "psi"), ("clean", 1, "phi"),
                                                    ("pitch_cubic_stiffness@3", 1, "psi")])
def test_the_family_s_logs_stay_within_the_rig_s_stops(case: str, seed: int, axis: str) -> None:
    """The family's truths have the rig's end stops, as ``trms synth``'s logs do: without them
    seed 10's PRBS drove the clean beam over the top (pitch up to 498 rad in 40 s), seed 1's
    squares turned the yaw past the cable's range, and the strongest softening pitch spring threw
    the beam over on most draws. Each log stays within its rig's range but for a hit's
    penetration (STOP_NEAR), and reaches it (these are the logs that did not)."""
    from trms.model.rigs import STOP_NEAR

    log, _ = free_sweep.free_log(free_sweep.CASES[case], seed)
    low, high = free_sweep.RIG.pitch_range if axis == "psi" else free_sweep.RIG.yaw_range
    x = log.channels[axis]
    assert low - STOP_NEAR <= float(x.min()) and float(x.max()) <= high + STOP_NEAR
    assert min(float(x.min()) - low, high - float(x.max())) < STOP_NEAR
    assert ":draw" not in log.source


def test_a_sine_of_an_angle_is_fitted_with_its_cosine() -> None:
    """A tilt torque -a sin(phi - b) needs both bases of phi: the partner the weak form's
    elimination dropped is added, once, and only from the log's library."""
    from trms.identify.discovery.candidates import phase_partners

    library = ("g_phi_sinphi", "g_phi_cosphi", "g_psi_sinpsi", "g_phi_phi")
    assert phase_partners(["g_phi_sinphi", "g_phi_phi"], library) == ("g_phi_cosphi",)
    assert phase_partners(["g_phi_cosphi", "g_phi_sinphi"], library) == ()
    assert phase_partners(["g_psi_sinpsi"], library) == ()  # its cosine is not in this log's library


@pytest.mark.parametrize("seed", [1, 2])
def test_a_strong_cubic_cable_is_found_past_the_distorted_baseline(seed: int) -> None:
    """The free family's largest cubic cable (C_c3 = 0.0106): the linear cable's refit absorbs it
    into a baseline far outside the priors (seed 1: the cable rest angle at +1.07 rad, 30 SDs
    from -0.46; I_phi 80 x below its nominal). Two things bring the fit back:
    - seed 1: a nominal parameter's sign is the physics', not the baseline's, so the rest angle
      can return to -0.45 (it was held positive);
    - seed 2: the contender is also polished from the nominal values (FAR_FROM_PRIOR); from the
      baseline alone its fit stays in the distorted basin and the log is unexplained.
    Then the effect is found and its value is within 4 standard errors of the truth."""
    log, truth = free_sweep.free_log(free_sweep.CASES["cable_cubic_stiffness@3"], seed)
    replay = make_replay(log)
    disc = discover(replay, pool=nominal_pool(replay), candidates=("cable_cubic_stiffness",), max_effects=1)
    assert disc.verdict == "effect_found", disc.statement
    assert abs(disc.values["C_c3"] - truth["C_c3"]) <= 4.0 * _se(disc, "C_c3"), disc.values["C_c3"]
    assert abs(disc.values["phi_0"] - truth["phi_0"]) <= 4.0 * _se(disc, "phi_0"), disc.values["phi_0"]


def test_a_fit_beyond_its_work_budget_fits_only_the_candidates_own_parameters() -> None:
    """Where even MIN_NFEV iterations of the whole fit cost more right-hand-side evaluations than
    its budget (a stiff simulation), the nominal parameters stay as they are and only the
    essential ones (the candidate's) move; within the budget all are fitted."""
    replay, _ = _free({"c_dpsi": 3e-3}, 0)
    drag = Param("c_dpsi", (0.0, 0.05), (1e-3,), 1e-3)
    params = [nominal_param("f_vpsi", float(replay.base["f_vpsi"])), drag]
    hint = {"f_vpsi": float(replay.base["f_vpsi"]), "c_dpsi": 1e-3}
    cut = output_error(replay, replay.base, params, {}, hint, 3, budget=1.0, essential=["c_dpsi"])
    assert cut.fitted == ("c_dpsi",) and cut.values["f_vpsi"] == replay.base["f_vpsi"]
    assert cut.values["c_dpsi"] != 1e-3
    whole = output_error(replay, replay.base, params, {}, hint, 3, essential=["c_dpsi"])
    assert whole.fitted == ("f_vpsi", "c_dpsi") and whole.values["f_vpsi"] != replay.base["f_vpsi"]
