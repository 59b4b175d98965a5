"""Discovery of missing effects (trms.identify.discovery) on synthetic logs (trms.tools.sweep.synthetic_log).

Default run: every catalog effect once on a short log against a small rival set (the effect and
the candidates most easily confused with it, plus the generic term), a clean log and a log with
structure outside the catalog against the whole catalog. Marked slow: every effect against the
whole catalog, and a small seed sweep.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from trms.data.logs import load_log
from trms.identify import discovery
from trms.identify.discovery import Discovery, discover
from trms.identify.fitting import CalibrationError, fit, structural_groups
from trms.identify.replay import make_replay
from trms.model import scenarios
from trms.model.effects import CATALOG
from trms.pipeline.diagnose import nominal_pool
from trms.progress import ProgressEvent, Stage
from trms.tools import bench, sweep

#: Short logs keep the default run fast; the effects are sized to show clearly at this length.
DURATION = 30.0
NOISE = 2e-4

#: Rivals of each effect in the default run: what else could explain its residual.
RIVALS = {
    "input_delay": ("input_deadzone", "rotor_coulomb_friction"),
    "input_deadzone": ("input_delay", "rotor_coulomb_friction"),
    "input_saturation": ("input_deadzone", "rotor_inflow_thrust_loss"),
    "sensor_offset": ("input_deadzone",),
    "pitch_quadratic_drag": ("stribeck_friction", "rotor_inflow_thrust_loss"),
    "yaw_quadratic_drag": ("stribeck_friction", "cable_cubic_stiffness"),
    "cable_cubic_stiffness": ("yaw_quadratic_drag", "sensor_offset"),
    "pitch_cubic_stiffness": ("sensor_offset", "pitch_quadratic_drag"),
    "rotor_inflow_thrust_loss": ("pitch_quadratic_drag", "yaw_quadratic_drag"),
    "rotor_gyroscopic_coupling": ("input_delay",),
    "rotor_coulomb_friction": ("input_deadzone", "input_delay"),
    "stribeck_friction": ("yaw_quadratic_drag",),
    "end_stop": ("pitch_cubic_stiffness", "sensor_offset"),
}
@pytest.fixture(scope="module", autouse=True)
def _core(built: object) -> None:
    """The C core library must be built."""


def _run(case: str, candidates: tuple[str, ...] | None, seed: int = 0, max_effects: int = 2) -> Discovery:
    c = sweep.CASES[case]
    replay = sweep.synthetic_replay(c, seed, NOISE, DURATION)
    messages: list[ProgressEvent] = []
    disc = discover(replay, nominal=c.nominal, candidates=candidates, max_effects=max_effects,
                    progress=messages.append)
    assert messages and messages[0].stage is Stage.BASELINE, "progress starts with the baseline refit"
    assert all(isinstance(m, ProgressEvent) for m in messages)
    json.dumps(disc.to_dict())
    return disc


def _check_found(disc: Discovery, name: str) -> None:
    assert disc.verdict == "effect_found", [(c.name, c.reason) for c in disc.candidates]
    first = disc.effects[0]
    assert first.name == name
    before = np.array(list(first.evidence["holdout_rmse_before"].values()))
    after = np.array(list(disc.refit["holdout_rmse"].values()))
    assert np.sqrt(np.sum(after**2)) <= 0.5 * np.sqrt(np.sum(before**2))
    for p, v in first.parameters.items():
        assert p in disc.values and disc.values[p] == v


def test_every_catalog_effect_has_a_test_case() -> None:
    names = set(CATALOG) - {"generic_term"}
    assert names == set(RIVALS) == {c.expected for c in sweep.CASES.values() if c.expected}


@pytest.mark.parametrize("effect", sorted(RIVALS))
def test_effect_is_named_and_held_out_error_halves(effect: str) -> None:
    disc = _run(effect, (effect, *RIVALS[effect], "generic_term"), max_effects=1)
    _check_found(disc, effect)
    assert disc.effects[0].evidence["plausibility"] == "plausible"


def test_yaw_drag_is_named_against_the_whole_catalog() -> None:
    """Under the square-wave yaw input the drag's weak-form regressor is 0.95 correlated with
    viscous yaw friction, so after the baseline refit its weak-form t is near zero; only the
    output-error fit tells them apart."""
    _check_found(_run("yaw_quadratic_drag", None, max_effects=1), "yaw_quadratic_drag")


def test_clean_log_gives_no_significant_effect() -> None:
    disc = _run(sweep.CLEAN, None)
    assert disc.verdict == "no_significant_effect", [(c.name, c.reason) for c in disc.candidates]
    assert disc.effects == () and disc.signature is None
    assert all(not c.accepted for c in disc.candidates)


@pytest.mark.parametrize("seed", [0, 3])
def test_structure_outside_the_catalog_is_not_given_a_catalog_name(seed: int) -> None:
    """Seed 3: no generic term reaches |t| = 3 in the weak form, and a hardening cubic fits the
    spring well enough (held-out RMSE -76 %) to be named if the generic term is not fitted."""
    disc = _run(sweep.OUT_OF_CATALOG, None, seed=seed)
    catalog_names = [e.name for e in disc.effects if e.name != "generic_term"]
    if disc.verdict == "effect_found":
        assert disc.effects[0].name == "generic_term", catalog_names
        expression = disc.effects[0].evidence["expression"]
        assert isinstance(expression, str) and re.match(r"^[+-][0-9.]+(e-?[0-9]+)?\*psi", expression), expression
        assert disc.values["g_psi_psi"] == pytest.approx(-0.03, rel=0.2)
    else:
        assert disc.verdict == "unexplained_residual" and disc.signature


def test_unknown_candidate_is_refused() -> None:
    replay = sweep.synthetic_replay(sweep.CASES[sweep.CLEAN], 0, NOISE, DURATION)
    with pytest.raises(discovery.DiscoveryError, match="unknown candidate"):
        discover(replay, candidates=("not_an_effect",))
    with pytest.raises(discovery.DiscoveryError, match="not a model parameter"):
        discover(replay, nominal=("f_nothing",))


def test_weak_form_t_recovers_a_linear_coefficient() -> None:
    rng = np.random.default_rng(0)
    x = rng.standard_normal((200, 2))
    y = 3.0 * x[:, 0] + 0.01 * rng.standard_normal(200)
    coef, t = discovery.weak_form_t(y, [x[:, 0], x[:, 1]])
    assert coef[0] == pytest.approx(3.0, rel=1e-3) and abs(t[0]) > 100 and abs(t[1]) < 5


def test_multiple_shooting_recovers_a_friction_coefficient() -> None:
    c = sweep.Case("ms", {"f_vphi": 0.036}, locked="pitch", nominal=("f_vphi",))
    replay = sweep.synthetic_replay(c, 0, NOISE, 20.0)
    result = discovery.multiple_shooting_fit(replay, replay.base, ["f_vphi"], {"f_vphi": (1e-3, 1.0)},
                                             interval=4.0, max_nfev=30)
    assert result.values["f_vphi"] == pytest.approx(0.036, rel=0.05)
    assert any(n.startswith("node1_") for n in result.names)


def test_sweep_quick_prints_the_table(capsys: pytest.CaptureFixture[str]) -> None:
    assert sweep.main(["--quick"]) == 0
    out = capsys.readouterr().out
    assert "detection rate" in out and "clean" in out and "stribeck_friction" in out


@pytest.mark.slow
@pytest.mark.parametrize("effect", sorted(RIVALS))
def test_effect_is_named_against_the_whole_catalog(effect: str) -> None:
    _check_found(_run(effect, None, max_effects=3), effect)


@pytest.mark.slow
def test_clean_logs_rarely_report_an_effect() -> None:
    verdicts = [_run(sweep.CLEAN, None, seed=s).verdict for s in range(20)]
    assert verdicts.count("no_significant_effect") >= 19, verdicts


def test_null_size_prints_every_test(capsys: pytest.CaptureFixture[str]) -> None:
    assert sweep.main(["--null-size", "--seeds", "2", "--noise", "2e-4", "--duration", "10"]) == 0
    out = capsys.readouterr().out
    for row in ("whiteness", "binned vs psi", "binned vs u_m", "cross-correlation with u_t", "verdict test"):
        assert f"| {row}" in out, out


def test_structure_no_candidate_explains_is_an_unexplained_residual() -> None:
    """The verdict test still rejects: a pitch spring with only a sensor offset to offer."""
    disc = _run(sweep.OUT_OF_CATALOG, ("sensor_offset",))
    assert disc.verdict == "unexplained_residual" and not disc.effects
    assert "psi: held-out RMSE" in disc.signature


def test_saturation_is_found_when_a_spike_sets_the_command_peak() -> None:
    """A short spike of the tail command to 2.0 sets its peak; the limit 0.5 lies below most of
    the command's swing. Start levels as fractions of the peak (1.0 to 1.9) would clip only
    the spike; the quantiles of |u| over the fit segment clip a known share of the samples."""
    case = sweep.Case("spiked_saturation", {"u_sat_t": 0.5}, expected="input_saturation")
    sc = scenarios.multisine(DURATION, 0.01, seed=1)
    u = sc.u.copy()
    u[500:503, 1] = 2.0
    log = sweep.measured_log(case, 0, NOISE, u, sweep.simulate_truth(case, sc.t, u))
    disc = discover(make_replay(log), nominal=case.nominal,
                    candidates=("input_saturation", "input_deadzone", "generic_term"), max_effects=1)
    _check_found(disc, "input_saturation")
    # 3 standard errors of the fit, or the smallest resolvable limit step: the limit only matters
    # through the samples it clips, and the encoder quantum bounds how well their effect is seen.
    se = disc.effects[0].evidence["standard_errors"]["u_sat_t"]
    assert abs(disc.values["u_sat_t"] - 0.5) <= max(3.0 * se, 0.01), (disc.values["u_sat_t"], se)


def test_measured_rotor_speeds_still_get_fitted_start_values(tmp_path: Path) -> None:
    """A tachometer's first sample is off by its noise (1.8 rad/s on this log). Taken as exact,
    the start error decays over the rotor's 3 s time constant and pulls the fitted start angles
    3 mrad off, which the held-out residual test sees on a clean log."""
    path = tmp_path / "clean.csv"
    bench.write_closed_loop_log(path, 60.0, 100.0, seed=2)
    replay = make_replay(load_log(path))
    disc = discover(replay, pool=nominal_pool(replay), candidates=())
    assert {"omega_m_start", "omega_t_start"} <= set(disc.refit["parameters"])
    # the fitted start is within 3 standard errors (0.055 rad/s) of the true 0; the first sample is not
    assert abs(disc.baseline["omega_m_start"]) < 0.17 < abs(replay.base["omega_m_start"])
    assert disc.verdict == "no_significant_effect", disc.signature


def test_estimation_error_of_the_refitted_parameters_is_not_called_structure(tmp_path: Path) -> None:
    """The nominal parameters the log determines refitted on 21 s of a clean log: on the held-out segment their
    estimation error (about 2 standard errors here) is a smooth residual that the plain residual
    tests call structure (psi depends on psi, not white); the verdict allows for it."""
    path = tmp_path / "clean.csv"
    bench.write_closed_loop_log(path, 30.0, 100.0, seed=0)
    replay = make_replay(load_log(path))
    disc = discover(replay, pool=nominal_pool(replay), candidates=())
    plain = discovery.noise_verdicts(discovery.holdout_reports(replay, replay.simulate(disc.baseline)))
    assert not all(plain)
    assert disc.verdict == "no_significant_effect", disc.signature


def test_grouped_differences_give_the_column_by_column_fit() -> None:
    """Structurally orthogonal columns differenced together (fitting.structural_groups) are the
    same numbers as one column at a time, so the whole fit is the same to the bit, with fewer
    simulations: four offsets on disjoint blocks and one shared gain."""
    t = np.linspace(0.0, 1.0, 40)
    truth = {"g": 1.5, "a0": 0.1, "a1": -0.2, "a2": 0.3, "a3": 0.05}

    def simulate(v: dict[str, float]) -> np.ndarray:
        blocks = [v["g"] * np.sin(3 * t + j) ** 2 + v[f"a{j}"] * t for j in range(4)]
        return np.concatenate(blocks)

    y = simulate(truth) + 1e-3 * np.random.default_rng(0).standard_normal(160)
    names = ["g", "a0", "a1", "a2", "a3"]
    pattern = np.zeros((160, 5), dtype=bool)
    pattern[:, 0] = True
    for j in range(4):
        pattern[40 * j:40 * (j + 1), j + 1] = True
    assert structural_groups(pattern, range(5)) == [[0], [1, 2, 3, 4]]
    x0 = {"g": 1.0, "a0": 0.0, "a1": 0.0, "a2": 0.0, "a3": 0.0}
    scale = dict.fromkeys(names, 1.0)
    dense = fit(simulate, y, names, x0, scale=scale, log_space=())
    grouped = fit(simulate, y, names, x0, scale=scale, log_space=(), sparsity=pattern)
    assert grouped.values == dense.values
    assert grouped.n_simulations < dense.n_simulations
    with pytest.raises(CalibrationError, match="sparsity pattern"):
        fit(simulate, y, names, x0, scale=scale, sparsity=pattern[:10])


def test_anchored_nodes_read_the_states_from_the_measured_angles() -> None:
    """A node's angle and rate come from the local quadratic through ±50 ms of the measured angle
    (shooting.anchored_nodes). At 100 Hz with 1.5 mrad of noise and the encoder's 1.53 mrad step
    (1.56 mrad in all) the symmetric window's slope has a standard error of
    1.56e-3 / sqrt(sum t^2) = 1.56e-3 / sqrt(0.011) = 0.015 rad/s and its value about 0.7 mrad.
    Over 60 nodes of a free multisine log the RMS errors stay within twice those (the RMS of 60
    normal errors is within 20 % of its SD at 3 sigma; the rest is the cubic term's bias)."""
    from trms.identify.discovery.shooting import anchored_nodes
    from trms.runtime import core
    from trms.tools import free_sweep

    log, truth = free_sweep.free_log(free_sweep.CASES[free_sweep.CLEAN], 0)
    replay = make_replay(log)
    states = ("psi", "psi_dot", "phi", "phi_dot", "omega_m")
    true = core.simulate(replay.t - replay.t[0], replay.u, truth)
    samples = list(range(100, replay.split.n - 100, 60))
    nodes = anchored_nodes(replay, truth, states, samples, true)
    error = {s: np.array([nodes[i, s] - true[s][i] for i in samples]) for s in states}
    rms = {s: float(np.sqrt(np.mean(e ** 2))) for s, e in error.items()}
    assert len(samples) >= 60
    assert rms["psi"] < 1.4e-3 and rms["phi"] < 1.4e-3, rms
    assert rms["psi_dot"] < 0.03 and rms["phi_dot"] < 0.03, rms
    assert rms["omega_m"] == 0.0  # an unmeasured rotor speed is the run's own
