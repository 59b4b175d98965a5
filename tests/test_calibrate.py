"""Tests of :mod:`trms.identify.fitting` and :mod:`trms.identify.tras`: known parameters are
recovered within their standard errors.

Synthetic logs are made with the C core (rotor steps; pitch and yaw with the other axis locked,
as the experiments simulate them, which the NumPy reference confirms), plus noise.  The
standard errors must mean what they say: |estimate - truth| < 4 SE, and on a cheap analytic
model the z-scores of many noise realisations must have unit spread.  The shared Inteco TRAS
logs are checked against facts derived from the data themselves.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

import numpy as np
import pytest

from solver_bounds import error_bound
from trms.data import TRAS_LOGS
from trms.data.logs import ExperimentConfig, Log, StaticThrust, load_log, tras_presets
from trms.identify.diagnostics import is_consistent_with_noise
from trms.identify.fitting import CalibrationError, FitResult, SimulationFailedError, fit
from trms.identify.replay import steady_rotor_speed
from trms.identify.tras.calibration import TrasCalibration, calibrate_tras
from trms.identify.tras.candidates import Candidate, compare_pitch_models, pitch_verdict
from trms.identify.tras.decay import free_decay_analysis
from trms.identify.tras.experiments import ExperimentError, joint_refit
from trms.identify.tras.pitch import fit_pitch_free_response, pitch_experiment, pitch_states
from trms.identify.tras.rotor import fit_rotor_step, rotor_names, rotor_steady_state, rotor_step_experiment
from trms.identify.tras.thrust import fit_static_thrust, fit_thrust_curve
from trms.identify.tras.yaw import fit_yaw_free_response, yaw_experiment
from trms.model import reference
from trms.model.description import default_parameters
from trms.runtime import core

TRAS_DIR = TRAS_LOGS  # the package's copy of ../shared/data/tras
needs_tras = pytest.mark.skipif(not TRAS_DIR.is_dir(), reason=f"shared TRAS logs not found at {TRAS_DIR}")
ENCODER_QUANTUM = 2 * math.pi / 2048


@pytest.fixture(scope="module", autouse=True)
def _core_built(request: pytest.FixtureRequest) -> None:
    request.getfixturevalue("built")


def within(result: FitResult, truth: Mapping[str, float], sigmas: float = 4.0,
           max_rel_se: float = 0.2) -> None:
    """|estimate - truth| < sigmas * SE, with SEs small enough for that to mean something."""
    for name, value in truth.items():
        err = abs(result.values[name] - value)
        assert err < sigmas * result.stderr[name], (
            f"{name}: estimate {result.values[name]:.6g}, truth {value:.6g}, SE {result.stderr[name]:.3g}"
        )
        assert result.stderr[name] < max_rel_se * max(abs(value), 0.01), f"{name}: SE too large"


def make_log(t: np.ndarray, channels: dict[str, np.ndarray], **config: object) -> Log:
    return Log(time=t, channels=channels, source="synthetic", config=ExperimentConfig(**config))


# ----------------------------------------------------------------------------------------------
# the generic fit
# ----------------------------------------------------------------------------------------------


def decay(values: Mapping[str, float], t: np.ndarray) -> np.ndarray:
    return values["a"] * np.exp(-t / values["tau"]) + values["b"]


def test_standard_errors_have_unit_z_spread() -> None:
    """Over many noise realisations (est - truth)/SE is about N(0, 1) for every parameter."""
    t = np.linspace(0.0, 5.0, 200)
    truth = {"a": 2.0, "tau": 0.8, "b": -0.3}
    clean = decay(truth, t)
    z = []
    for seed in range(60):
        y = clean + np.random.default_rng(seed).normal(0.0, 0.05, t.size)
        r = fit(lambda v: decay(v, t), y, ("a", "tau", "b"), {"a": 1.0, "tau": 1.0, "b": 0.0},
                  {"tau": (0.0, math.inf)}, {"b": 1.0})
        z.append([(r.values[k] - truth[k]) / r.stderr[k] for k in truth])
        assert r.success and r.log_space == ("tau",)
    spread = np.std(np.array(z), axis=0)
    assert np.all((spread > 0.7) & (spread < 1.35)), spread


def test_flags_name_correlated_and_useless_parameters() -> None:
    t = np.linspace(0.0, 1.0, 50)
    y = 3.0 * t + np.random.default_rng(1).normal(0.0, 0.01, t.size)
    r = fit(lambda v: v["a"] * v["b"] * t + 0.0 * v["c"], y, ("a", "b", "c"),
              {"a": 1.0, "b": 1.0, "c": 1.0})
    assert "zero Jacobian column" in r.flags["c"]
    assert "a" in r.flags and "b" in r.flags and not r.identifiable
    text = r.summary()
    assert f"status {r.status} ({r.message})" in text
    assert "thresholds: rel SE > 50 %, |corr| > 0.95" in text


def test_fit_refuses_bad_setups_with_actionable_messages() -> None:
    t = np.linspace(0.0, 1.0, 20)
    with pytest.raises(CalibrationError, match="outside its bounds"):
        fit(lambda v: v["a"] * t, t, ("a",), {"a": -1.0}, {"a": (0.0, 2.0)})
    with pytest.raises(CalibrationError, match="log space"):
        fit(lambda v: v["a"] * t, t, ("a",), {"a": 1.0}, log_space=("a",), bounds={"a": (-1.0, 2.0)})

    def broken(v: Mapping[str, float]) -> np.ndarray:
        raise core.CoreError("solver gave up", 3)

    with pytest.raises(SimulationFailedError, match="solver gave up"):
        fit(broken, t, ("a",), {"a": 1.0})


def test_a_trial_step_that_cannot_be_simulated_is_rejected_not_fatal() -> None:
    """A trust-region step into parameters where the model cannot run (here a < 1.2, as a pitch
    driven through the mass matrix's singularity) is a rejected step: the region shrinks and the
    fit goes on to the optimum. The step from a = 2 over-shoots to a = 1.06 on this model (a
    fit that stopped there failed before). The start itself must still simulate."""
    t = np.linspace(0.0, 3.0, 60)
    tried: list[float] = []

    def model(v: Mapping[str, float]) -> np.ndarray:
        tried.append(v["a"])
        if v["a"] < 1.2:
            raise core.CoreError("beyond the singularity", 3)
        return np.exp(-v["a"] * t)

    r = fit(model, np.exp(-1.3 * t), ("a",), {"a": 2.0}, log_space=(), scale={"a": 1.0})
    assert min(tried) < 1.2  # a step did fail
    assert r.success
    assert r.values["a"] == pytest.approx(1.3, abs=1e-6)  # exact data: the optimum, to the solver's xtol
    with pytest.raises(SimulationFailedError, match="singularity"):
        fit(model, np.exp(-1.3 * t), ("a",), {"a": 1.0}, log_space=(), scale={"a": 1.0})


def test_fit_bounds_are_narrowed_to_the_physical_bounds() -> None:
    """A fit must never produce a value the FMU refuses: the bounds asked for are cut to the
    parameters' min and max in modelDescription.xml (here I_psi >= 0 and |psi_start| <= 2 pi),
    and the parametrisation stays the one the bounds asked for chose (linear here)."""
    t = np.linspace(0.0, 1.0, 40)
    y = np.column_stack([-0.5 * t, np.full(t.size, 7.0)])  # unconstrained: I_psi = -0.5, psi_start = 7
    r = fit(lambda v: np.column_stack([v["I_psi"] * t, np.full(t.size, v["psi_start"])]), y,
              ("I_psi", "psi_start"), {"I_psi": 0.1, "psi_start": 0.0}, {"I_psi": (-1.0, 1.0)})
    assert r.log_space == ()
    assert r.values["I_psi"] == pytest.approx(0.0, abs=1e-9)
    assert r.values["psi_start"] == pytest.approx(2.0 * math.pi, abs=1e-9)
    with pytest.raises(CalibrationError, match="outside its bounds"):
        fit(lambda v: v["I_psi"] * t, t, ("I_psi",), {"I_psi": -0.1}, {"I_psi": (-1.0, 1.0)})


# ----------------------------------------------------------------------------------------------
# rotor steps (C core)
# ----------------------------------------------------------------------------------------------


def rotor_log(truth: Mapping[str, float], u_step: float, sigma: float, seed: int, unit: str = "V") -> Log:
    t = np.arange(0.0, 4.0, 0.005)
    u = np.zeros((t.size, 2))
    u[t >= 0.2, 0] = u_step
    omega = core.simulate(t, u, {**truth, "lock_psi": True, "lock_phi": True})["omega_m"]
    omega = omega + np.random.default_rng(seed).normal(0.0, sigma, t.size)
    return make_log(t, {"u_m": u[:, 0], "u_t": u[:, 1], "omega_m": omega}, locked="both",
                    units={"u_m": unit})


def test_rotor_step_recovers_inertia_and_friction() -> None:
    truth = {"I_m1": 2.0e-4, "f_vm": 1.0e-5}
    fitted = fit_rotor_step(rotor_log(truth, 1.5, 0.3, 0), "main")
    assert fitted.fit.names == ("I_m1", "f_vm") and not fitted.pwm
    within(fitted.fit, truth)
    assert fitted.fit_percent > 99.0
    w_ss = rotor_steady_state({**default_parameters(), **truth}, rotor_names("main"), 1.5)
    assert fitted.steady_state[0] == pytest.approx(w_ss, abs=4 * fitted.steady_state[1])


@pytest.mark.parametrize("u", [-2.0, -0.4, 0.3, 1.5, 2.5])
@pytest.mark.parametrize("rotor", ["main", "tail"])
def test_closed_form_steady_speed_is_the_zero_of_the_core_rotor_equation(rotor: str, u: float) -> None:
    """The calibration's closed form of eq. (30)/(31) at rest and the replay's bisection on the C
    core's right-hand side are the same fact: they agree to the bisection's resolution."""
    p = default_parameters()
    closed = rotor_steady_state(p, rotor_names(rotor), u)
    bisected = steady_rotor_speed(p, u, rotor[0])
    assert bisected == pytest.approx(closed, rel=1e-9, abs=4000.0 / 2**80)


def test_rotor_step_with_pwm_fits_the_gain_and_flags_the_tradeoff() -> None:
    truth = {"I_m1": 2.0e-4, "f_vm": 1.0e-5, "k_um": 20.0}
    fitted = fit_rotor_step(rotor_log(truth, 0.5, 0.3, 1, unit="pwm"), "main")
    assert fitted.pwm and fitted.fit.names == ("I_m1", "f_vm", "k_um")
    within(fitted.fit, truth)
    assert "f_vm" in fitted.fit.flags  # one step cannot separate friction from gain


def test_joint_refit_over_two_steps() -> None:
    truth = {"I_m1": 2.0e-4, "f_vm": 1.0e-5}
    exps = [rotor_step_experiment(rotor_log(truth, u, 0.3, seed), "main")
            for u, seed in ((1.0, 2), (2.0, 3))]
    exps = [dataclasses.replace(e, name=f"step{k}") for k, e in enumerate(exps)]
    joint = joint_refit(exps, ("I_m1", "f_vm"), {"I_m1": 1e-4, "f_vm": 3e-6},
                          {"I_m1": (0.0, math.inf), "f_vm": (0.0, math.inf)})
    within(joint.fit, truth)
    assert all(r == pytest.approx(0.3, rel=0.15) for r in joint.rmse.values())


# ----------------------------------------------------------------------------------------------
# 1-DOF pitch and yaw
# ----------------------------------------------------------------------------------------------

PITCH_TRUTH = {"G_c": -0.28, "G_s": 0.16, "f_vpsi": 0.004, "f_cpsi": 5e-4,
               "psi_start": -0.9, "psi_dot_start": 0.0}


def pitch_log(psi: np.ndarray, t: np.ndarray, seed: int) -> Log:
    noisy = psi + np.random.default_rng(seed).normal(0.0, 0.003, t.size)
    quantised = np.round(noisy / ENCODER_QUANTUM) * ENCODER_QUANTUM
    zero = np.zeros(t.size)
    return make_log(t, {"u_m": zero, "u_t": zero, "psi": quantised}, locked="yaw", rotors_off=True)


#: Every pitch term a free-response fit can free, on at once: the candidate effects (the cubic
#: stiffness softening, as on the TRAS), the other generic terms, yaw held off zero, a sensor offset.
PITCH_TERMS = {"c_dpsi": 2e-3, "f_spsi": 1.5e-3, "v_spsi": 0.2, "C_psi3": -0.06, "g_psi_psi": -0.01,
               "g_psi_sinpsi": 0.01, "g_psi_cospsi": -0.005, "g_psi_psidot": -1e-3,
               "g_psi_psidot3": -1e-4, "g_psi_phi": 0.003, "phi_start": 0.4, "psi_offset": 0.05}
REFERENCE_RTOL, REFERENCE_ATOL = 1e-11, 1e-12


@pytest.mark.parametrize(("lock", "free", "start"), [
    ("lock_phi", "psi", {**PITCH_TRUTH, **PITCH_TERMS}),
    ("lock_psi", "phi", {"psi_start": -0.4, "phi_start": 0.3, "phi_dot_start": 0.2}),
], ids=["pitch", "yaw"])
def test_free_response_on_the_core_is_the_reference_physics(lock: str, free: str, start: dict[str, float]) -> None:
    """The free-response experiments run on the C core with the other axis locked and the rotors
    off; there it agrees with the independent NumPy reference (solve_ivp) within the sum of the
    two solvers' error bounds (tests/solver_bounds.py), every pitch term on."""
    p = {**default_parameters(), **start, lock: True}
    t = np.arange(0.0, 10.0, 0.01)
    u = np.zeros((t.size, 2))
    run = core.simulate(t, u, p)
    ref = reference.outputs(t, u, p, rtol=REFERENCE_RTOL, atol=REFERENCE_ATOL)
    magnitude = float(np.max(np.abs(ref[free])))
    bound = (error_bound(run.stats.n_steps, p["rel_tol"], p["abs_tol"], magnitude)
             + error_bound(t.size * 50, REFERENCE_RTOL, REFERENCE_ATOL, magnitude))
    assert np.ptp(ref[free]) > 0.3  # the free axis swings
    assert np.max(np.abs(run[free] - ref[free])) <= bound


def test_pitch_free_response_recovers_gravity_and_friction() -> None:
    t = np.arange(0.0, 30.0, 0.001)
    p = {**default_parameters(), **PITCH_TRUTH, "lock_phi": True}
    psi = core.simulate(t, np.zeros((t.size, 2)), p)["psi"]
    exp = pitch_experiment(pitch_log(psi, t, 4), start=0.0)
    assert exp.time.size == 3000
    fitted = fit_pitch_free_response(exp)
    assert "I_psi" not in fitted.fit.names and fitted.I_psi_fixed == default_parameters()["I_psi"]
    within(fitted.fit, {k: v for k, v in PITCH_TRUTH.items() if k != "psi_dot_start"})
    eq = math.atan2(-PITCH_TRUTH["G_s"], -PITCH_TRUTH["G_c"])
    assert fitted.equilibrium[0] == pytest.approx(eq, abs=4 * fitted.equilibrium[1])
    assert "I_psi FIXED" in fitted.summary()


def test_cubic_stiffness_is_found_and_beats_the_paper_model_on_held_out_data() -> None:
    truth = {**PITCH_TRUTH, "C_psi3": -0.06}
    t = np.arange(0.0, 24.0, 0.001)
    psi = core.simulate(t, np.zeros((t.size, 2)), {**default_parameters(), **truth, "lock_phi": True})["psi"]
    exp = pitch_experiment(pitch_log(psi, t, 5), start=0.0, stride=20)
    results = compare_pitch_models(exp, (Candidate("paper"),
                                           Candidate("cubic", ("pitch_cubic_stiffness",))))
    paper, cubic = results
    assert cubic.reference == "paper" and cubic.gain_holdout > 0.5
    within(cubic.pitch.fit, {"C_psi3": -0.06, "G_c": truth["G_c"], "G_s": truth["G_s"]})
    assert "SUPPORTED: cubic" in pitch_verdict(results)
    decay_data = free_decay_analysis(exp.time, exp.measured, default_parameters()["I_psi"])
    assert decay_data.k3_equivalent[0] == pytest.approx(-0.06, abs=0.02)


def test_free_decay_analysis_of_a_pendulum_with_viscous_and_coulomb_friction() -> None:
    t = np.arange(0.0, 60.0, 0.01)
    p = {**default_parameters(), **PITCH_TRUTH, "psi_start": -1.0}
    psi = core.simulate(t, np.zeros((t.size, 2)), {**p, "lock_phi": True})["psi"]
    d = free_decay_analysis(t, psi, p["I_psi"])
    ratio, _ = d.backbone_ratio
    assert ratio == pytest.approx(1.0, abs=0.05)  # gravity alone: T = T0 (1 + A^2/16)
    assert d.decrement_terms["f_v"][0] == pytest.approx(PITCH_TRUTH["f_vpsi"], rel=0.1)
    assert d.decrement_terms["f_c"][0] == pytest.approx(PITCH_TRUTH["f_cpsi"], rel=0.25)
    assert abs(d.decrement_terms["c_d"][0]) < 5e-4


def test_yaw_free_response_recovers_inertia_with_the_cable_as_torque_scale() -> None:
    truth = {"I_phi": 0.012, "f_vphi": 0.004, "f_cphi": 2e-4, "phi_0": -0.2, "phi_start": 0.5}
    t = np.arange(0.0, 40.0, 0.01)
    p = {**default_parameters(), **truth, "psi_start": -0.3, "lock_psi": True}
    phi = core.simulate(t, np.zeros((t.size, 2)), p)["phi"]
    noisy = phi + np.random.default_rng(6).normal(0.0, 0.002, t.size)
    zero = np.zeros(t.size)
    log = make_log(t, {"u_m": zero, "u_t": zero, "psi": np.full(t.size, -0.3), "phi": noisy},
                   locked="pitch", rotors_off=True)
    fitted = fit_yaw_free_response(yaw_experiment(log, start=0.0, stride=1))
    within(fitted.fit, truth)


def test_free_response_on_the_wrong_experiment_is_refused() -> None:
    t = np.arange(0.0, 5.0, 0.01)
    log = make_log(t, {"psi": np.sin(t), "u_m": np.ones(t.size)}, locked="yaw")
    with pytest.raises(ExperimentError, match="rotors off"):
        pitch_experiment(log)
    with pytest.raises(ExperimentError, match="locked='yaw'"):
        pitch_experiment(make_log(t, {"psi": np.sin(t)}, locked=None))
    with pytest.raises(CalibrationError, match="unknown pitch effects"):
        fit_pitch_free_response(pitch_experiment(make_log(t, {"psi": np.sin(t)}, locked="yaw")),
                                  effects=("warp_drive",))


# ----------------------------------------------------------------------------------------------
# static thrust
# ----------------------------------------------------------------------------------------------


def test_static_thrust_per_sense() -> None:
    rng = np.random.default_rng(7)
    w_pos = np.r_[np.linspace(0, 340, 41), np.linspace(340, 0, 41)]
    w_neg = -w_pos
    plus = StaticThrust(w_pos, 0.15 + 1.0e-5 * w_pos**2 + rng.normal(0, 0.01, 82), "plus")
    minus = StaticThrust(w_neg, 0.18 + 6.0e-6 * w_neg**2 + rng.normal(0, 0.01, 82), "minus")
    result = fit_static_thrust(plus, minus)
    for f, c, f0 in ((result.pos, 1.0e-5, 0.15), (result.neg, -6.0e-6, 0.18)):
        assert abs(f.C - c) < 4 * f.C_se and abs(f.offset - f0) < 4 * f.offset_se
    assert result.ratio == pytest.approx(0.6, rel=0.05)
    assert "(l_m + r_ms)/l_m" in result.summary()
    with pytest.raises(CalibrationError, match="wrong file"):
        fit_thrust_curve(w_neg, minus.force, "+")


# ----------------------------------------------------------------------------------------------
# the shared TRAS logs
# ----------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def tras() -> TrasCalibration:
    if not TRAS_DIR.is_dir():
        pytest.skip(f"shared TRAS logs not found at {TRAS_DIR}")
    return calibrate_tras(TRAS_DIR, compare=False)


@needs_tras
def test_tras_pitch_matches_what_the_log_itself_shows(tras: TrasCalibration) -> None:
    log = load_log(TRAS_DIR / "pitch_free_response.mat", tras_presets()["pitch_free_response.mat"])
    psi, t = log.channels["psi"], log.time
    settled = float(np.mean(psi[t > t[-1] - 10.0]))  # the oscillation's late centre, about -29.7 deg
    eq, eq_se = tras.pitch.equilibrium
    assert math.degrees(abs(eq - settled)) < 0.5 and eq_se < math.radians(0.1)
    # the model oscillates with the period the log shows: median spacing of upward crossings
    exp = tras.pitch.experiment
    for x in (exp.measured, tras.pitch.prediction):
        c = x - settled
        up = exp.time[np.flatnonzero((c[:-1] < 0) & (c[1:] >= 0))]
        assert float(np.median(np.diff(up))) == pytest.approx(2.8, abs=0.1)
    assert tras.pitch.fit_percent_train > 85.0
    # the residual is binned against the run that predicted it
    assert np.array_equal(pitch_states(tras.pitch)["psi"], tras.pitch.prediction)
    assert "I_psi" not in tras.pitch.fit.names
    # the paper model misses something: the residual is not noise and peaks at the swing
    assert not is_consistent_with_noise(tras.pitch_report)
    swing = 1.0 / tras.decay.T0[0]
    resolution = 1.0 / (tras.pitch_report.spectrum.nperseg * tras.pitch_report.dt)
    assert tras.pitch_report.spectrum.peaks[0].frequency == pytest.approx(swing, abs=resolution)


@needs_tras
def test_tras_swing_softens_more_than_a_pendulum(tras: TrasCalibration) -> None:
    """The measured period falls with amplitude about 2.7 times faster than gravity explains."""
    ratio, se = tras.decay.backbone_ratio
    assert (ratio - 1.0) / se > 4.0
    paper_ratio, _ = tras.model_decay["paper"].backbone_ratio
    assert paper_ratio == pytest.approx(1.0, abs=0.1)
    f_v, f_v_se = tras.decay.decrement_terms["f_v"]
    assert f_v / f_v_se > 4.0  # viscous friction is clearly there


@needs_tras
def test_tras_rotors(tras: TrasCalibration) -> None:
    for name, fitted in tras.rotors.items():
        exp = fitted.experiment
        final = float(np.mean(exp.measured[exp.time > exp.time[-1] - 2.0]))
        assert fitted.steady_state[0] == pytest.approx(final, rel=0.01)
        assert 0.1 < fitted.time_constant[0] < 2.0
        assert fitted.pwm and fitted.fit_percent > 95.0
        assert rotor_names(name).friction in fitted.fit.flags  # friction vs drive gain
        assert tras.rotors_fixed_friction[name].fit.identifiable


@needs_tras
def test_tras_static_thrust(tras: TrasCalibration) -> None:
    for fitted in tras.thrust.values():
        assert fitted.pos.C > 10 * fitted.pos.C_se
        assert fitted.neg.C < -10 * fitted.neg.C_se  # the balance reads larger in both senses
        assert fitted.pos.fit_percent > 85.0 and fitted.neg.fit_percent > 85.0


@pytest.mark.slow
@needs_tras
def test_tras_pitch_candidates() -> None:
    result = calibrate_tras(TRAS_DIR)
    by_label = {c.candidate.label: c for c in result.candidates}
    assert result.best is not None and "cubic stiffness" in result.best.candidate.label
    assert by_label["+ cubic stiffness C_psi3"].gain_holdout > 0.4
    assert by_label["+ cubic stiffness C_psi3"].pitch.fit.values["C_psi3"] < 0.0  # softening
    assert "not supported: + quadratic drag" in result.verdict
