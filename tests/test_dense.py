"""Dense output of the batch simulation (``core.simulate(..., dense=True)``): one adaptive pass
per run of unchanged input, states at the communication points from the Dormand-Prince
continuous extension.  Checked against the FMU-equivalent stepping, which the other tests check
against the NumPy reference and the FMU."""

from __future__ import annotations

import numpy as np
import pytest

from solver_bounds import error_bound
from trms.model import reference, scenarios
from trms.model.description import default_parameters
from trms.runtime import core

TIGHT = {"rel_tol": 1e-12, "abs_tol": 1e-14}
CHANNELS = ("psi", "phi", "psi_dot", "phi_dot", "omega_m", "omega_t")
SCENARIOS = [scenarios.squares(20.0, 0.001), scenarios.square_yaw(20.0, 0.01),
             scenarios.free_decay(20.0, 0.001), scenarios.multisine(10.0, 0.01, seed=3)]


@pytest.mark.parametrize("sc", SCENARIOS, ids=[f"{s.name}-{s.t[1] - s.t[0]:g}" for s in SCENARIOS])
def test_dense_matches_stepwise_within_the_solver_bound(sc: scenarios.Scenario) -> None:
    p = default_parameters()
    dense = core.simulate(sc.t, sc.u, sc.start, dense=True)
    tight = core.simulate(sc.t, sc.u, {**sc.start, **TIGHT})
    for name in CHANNELS:
        magnitude = float(np.max(np.abs(tight[name])))
        # the continuous extension is of the same (fourth) order as the error estimate, so a grid
        # point inside a step is within one more local error than the steps before it
        bound = (error_bound(dense.stats.n_steps + 1, p["rel_tol"], p["abs_tol"], magnitude)
                 + error_bound(tight.stats.n_steps, TIGHT["rel_tol"], TIGHT["abs_tol"], magnitude))
        err = float(np.max(np.abs(dense[name] - tight[name])))
        assert err <= bound, f"{name}: max |dense - stepwise| = {err:.3g} > bound {bound:.3g}"
    # the motor currents of eq. (3) are those of the interpolated state and the input set at each point
    i_m, i_t = reference.currents(dense.y[:, :6].T, sc.u.T, {**p, **sc.start})
    np.testing.assert_allclose(dense["i_m"], i_m, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(dense["i_t"], i_t, rtol=1e-12, atol=1e-15)


def test_dense_takes_fewer_steps_than_communication_points() -> None:
    sc = scenarios.squares(20.0, 0.001)
    dense = core.simulate(sc.t, sc.u, dense=True)
    stepwise = core.simulate(sc.t, sc.u)
    assert stepwise.stats.n_steps >= sc.t.size - 1  # at least one step per interval
    assert dense.stats.n_steps < stepwise.stats.n_steps / 10


def test_dense_error_shrinks_with_tolerance() -> None:
    """Interpolation error would not shrink with the tolerance unless it is controlled by it."""
    sc = scenarios.squares(10.0, 0.001)
    tight = core.simulate(sc.t, sc.u, TIGHT)["psi"]
    err = [np.max(np.abs(core.simulate(sc.t, sc.u, {"rel_tol": tol, "abs_tol": tol * 1e-2}, dense=True)["psi"]
                         - tight)) for tol in (1e-5, 1e-10)]
    assert err[1] < err[0] * 1e-3, err


def test_dense_lands_on_input_switches() -> None:
    """The last point of a run is where a step lands, so one run's end is the next one's start:
    a single switch in the middle gives the same state there as two separate simulations."""
    t = np.arange(0.0, 4.0005, 0.001)
    u = np.zeros((t.size, 2))
    u[2000:, 0] = 1.0
    whole = core.simulate(t, u, dense=True)
    first = core.simulate(t[:2001], np.zeros((2001, 2)), dense=True)
    np.testing.assert_array_equal(whole.y[:2001, :6], first.y[:, :6])


@pytest.mark.parametrize("values", [{"solver": 1}, {"T_d": 0.05, "n_delay_max": 100}], ids=["rk4", "delay"])
def test_dense_refuses_what_it_cannot_do(values: dict) -> None:
    sc = scenarios.squares(1.0, 0.01)
    with pytest.raises(core.CoreError, match="dense output needs"):
        core.simulate(sc.t, sc.u, values, dense=True)


def test_dense_checks_every_input_before_any_work() -> None:
    sc = scenarios.squares(1.0, 0.01)
    u = sc.u.copy()
    u[57, 1] = np.nan
    with pytest.raises(core.CoreError, match="input 1 at sample 57 is not finite") as info:
        core.simulate(sc.t, u, dense=True)
    assert info.value.rows_done == 1
