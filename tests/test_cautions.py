"""What the final fit cannot vouch for (trms.identify.discovery.cautions) and fit % of flat channels."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from trms.data.logs import ExperimentConfig, Log
from trms.identify.discovery.candidates import Param, nominal_param
from trms.identify.discovery.cautions import at_bound, implausible_starts, not_determined
from trms.identify.discovery.shooting import Fitted
from trms.identify.replay import make_replay, steady_rotor_speed
from trms.model.description import default_parameters
from trms.pipeline.document import fit_cell
from trms.pipeline.report import FLAT_NOISE_RATIO, metrics


def _fitted(values: dict, fitted: tuple[str, ...], result: object = None) -> Fitted:
    return Fitted({**default_parameters(), **values}, fitted, result, np.zeros((1, 1)))  # type: ignore[arg-type]


def test_value_on_its_fit_bound_is_listed() -> None:
    nominal = default_parameters()["f_vphi"]
    p = nominal_param("f_vphi", nominal)  # bounds nominal/100 .. nominal*100
    on = at_bound(_fitted({"f_vphi": p.bounds[0] * 1.001}, ("f_vphi",)), [p])
    inside = at_bound(_fitted({"f_vphi": nominal * 0.5}, ("f_vphi",)), [p])
    assert [c.kind for c in on] == ["at_bound"] and "lower fit bound" in on[0].detail
    assert inside == []
    unbounded = Param("x", (-math.inf, math.inf), (0.0,))
    assert at_bound(_fitted({"x": 1e300}, ("x",)), [unbounded]) == []


def test_undetermined_and_null_space_parameters_are_listed() -> None:
    result = SimpleNamespace(flags={"k_ut": "in the null space of the Jacobian (not identifiable)",
                                    "I_t1": "|corr(I_t1, k_ut)| = 0.9990 > 0.99"},
                             relative_stderr={"k_ut": 0.3, "I_t1": 2.5, "C_Rt": 0.2})
    found = not_determined(_fitted({}, ("k_ut", "I_t1", "C_Rt"), result), ["k_ut", "I_t1", "C_Rt"])
    assert {c.parameter: c.kind for c in found} == {"k_ut": "not_determined", "I_t1": "not_determined"}
    assert "null space" in found[0].detail and "250 %" in found[1].detail


def _tail_step_log() -> Log:
    t = np.arange(0.0, 20.0, 0.01)
    u_t = np.where(t < 5.0, 0.0, -0.2)
    return Log(t, {"u_m": np.zeros_like(t), "u_t": u_t, "phi": np.zeros_like(t)}, "tail.csv", [],
               ExperimentConfig(locked="pitch"))


def test_rotor_start_away_from_rest_and_steady_speed_is_implausible() -> None:
    """The yaw log of a rotor at rest before a negative step: +28 rad/s at t = 0 is no start
    a rig run can have (0 is, as is a slowly spinning-down rotor within 5 % of full speed)."""
    replay = make_replay(_tail_step_log())
    p = default_parameters()
    full = abs(steady_rotor_speed(p, float(p["u_max"]), "t"))
    assert 28.0 > 0.05 * full, "the case needs 28 rad/s beyond the slack"
    bad = implausible_starts(replay, _fitted({"omega_t_start": 28.0}, ("omega_t_start",)))
    good = implausible_starts(replay, _fitted({"omega_t_start": 0.02 * full}, ("omega_t_start",)))
    assert [c.kind for c in bad] == ["implausible_start"] and good == []


def test_fit_percent_of_a_flat_channel_is_replaced_by_the_noise_ratio() -> None:
    rng = np.random.default_rng(1)
    n, sigma = 2000, 1e-3
    moving = np.sin(np.linspace(0, 20, n))
    flat = np.full(n, 0.3)
    measured = np.column_stack([moving, flat]) + sigma * rng.standard_normal((n, 2))
    predicted = np.column_stack([moving, flat + 2 * sigma])
    m = metrics(measured, predicted, ("psi", "omega_t"), slice(1000, None), [sigma, sigma])
    held = m["held_out"]
    assert math.isfinite(held["psi"]["fit_percent"]) and fit_cell(held["psi"]).replace(".", "").isdigit()
    assert math.isnan(held["omega_t"]["fit_percent"])
    assert held["omega_t"]["noise_ratio"] == pytest.approx(math.sqrt(5.0), rel=0.1)  # sqrt(1 + 2^2)
    assert fit_cell(held["omega_t"]).startswith("flat, 2.2")
    assert FLAT_NOISE_RATIO * sigma > np.std(measured[1000:, 1])


def test_estimation_covariance_leaves_out_undetermined_parameters() -> None:
    """A fit whose covariance has an infinite row (a parameter in the null space of its
    Jacobian) gives the verdict's allowance the other parameters' covariance, not an error
    (it stopped a sweep with "Eigenvalues did not converge")."""
    from trms.identify.discovery.verdict import estimation_covariance, estimation_quantile

    cov = np.array([[4.0, np.inf], [np.inf, np.inf]])
    result = SimpleNamespace(names=("a", "b"), covariance=cov, residual_variance=2.0)
    c = estimation_covariance(result, ["a", "b"])  # type: ignore[arg-type]
    assert c is not None and c[0, 0] == 2.0 and c[1, 1] == 0.0 and c[0, 1] == 0.0
    s = np.ones((100, 2))
    assert estimation_quantile(s, c, 0.01) == pytest.approx(2.0 * 6.634896601, rel=1e-6)  # chi2(1) at 99 %


def test_no_effect_sentence_says_when_the_estimation_allowance_carried_it() -> None:
    """Within the plain RMSE bound (1.5 x noise) the residual is the noise; beyond it only the
    refitted parameters' estimation error makes it consistent, and the sentence must say so
    rather than call 3.6 x noise "the measurement noise"."""
    from trms.identify.discovery.conclusion import statement

    plain = statement("no_significant_effect", (), (), 0.0, {"psi": 1.2, "phi": 1.0}, None, (), None)
    carried = statement("no_significant_effect", (), (), 0.0, {"psi": 1.3, "phi": 3.6}, None, (), None)
    assert "estimation error" not in plain and "consistent with the measurement noise (" in plain
    assert "estimation error" in carried and "phi 3.6 x noise" in carried
