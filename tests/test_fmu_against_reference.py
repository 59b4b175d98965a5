"""The FMU, run through fmpy, matches the independent NumPy reference (solve_ivp) on the
paper's four open-loop tests, the free pitch decay and a random multisine."""

from __future__ import annotations

import numpy as np
import pytest

from solver_bounds import error_bound
from trms.model import reference, scenarios
from trms.model.description import default_parameters
from trms.runtime import core, fmu

DURATION = 20.0
REFERENCE_RTOL, REFERENCE_ATOL = 1e-11, 1e-12
CHANNELS = ("psi", "phi", "psi_dot", "phi_dot", "omega_m", "omega_t")

SCENARIOS = [
    scenarios.square_pitch(DURATION), scenarios.square_yaw(DURATION), scenarios.sines(DURATION),
    scenarios.squares(DURATION), scenarios.free_decay(DURATION), scenarios.multisine(DURATION, seed=7),
]


@pytest.fixture(scope="module")
def reference_runs() -> dict[str, dict[str, np.ndarray]]:
    return {sc.name: reference.outputs(sc.t, sc.u, {**default_parameters(), **sc.start},
                                       rtol=REFERENCE_RTOL, atol=REFERENCE_ATOL) for sc in SCENARIOS}


@pytest.mark.parametrize("sc", SCENARIOS, ids=[s.name for s in SCENARIOS])
def test_fmu_matches_reference(fmu_path, reference_runs, sc: scenarios.Scenario) -> None:
    p = default_parameters()
    fmu_y = fmu.simulate(sc.t, sc.u, sc.start, fmu=fmu_path)
    ref_y = reference_runs[sc.name]
    steps = core.simulate(sc.t, sc.u, {**p, **sc.start}).stats.n_steps  # the same solver as the FMU
    ref_steps = sc.t.size * 50  # generous count of DOP853 steps at 1e-11 over the same intervals
    np.testing.assert_array_equal(fmu_y["time"], sc.t)
    for name in CHANNELS:
        magnitude = float(np.max(np.abs(ref_y[name])))
        bound = (error_bound(steps, p["rel_tol"], p["abs_tol"], magnitude)
                 + error_bound(ref_steps, REFERENCE_RTOL, REFERENCE_ATOL, magnitude))
        err = float(np.max(np.abs(fmu_y[name] - ref_y[name])))
        assert err <= bound, f"{sc.name} {name}: max |FMU - reference| = {err:.3g} > bound {bound:.3g}"


def test_error_shrinks_with_tolerance(fmu_path, reference_runs) -> None:
    """A modelling difference would not shrink with the tolerance; solver error does."""
    sc = SCENARIOS[3]
    ref_psi = reference_runs[sc.name]["psi"]
    loose = fmu.simulate(sc.t, sc.u, {"rel_tol": 1e-5, "abs_tol": 1e-7}, fmu=fmu_path)["psi"]
    tight = fmu.simulate(sc.t, sc.u, {"rel_tol": 1e-10, "abs_tol": 1e-12}, fmu=fmu_path)["psi"]
    err_loose = np.max(np.abs(loose - ref_psi))
    err_tight = np.max(np.abs(tight - ref_psi))
    # DP5(4) error scales like tol^(5/5) per step; five decades of tolerance must buy >= three
    assert err_tight < err_loose * 1e-3, (err_loose, err_tight)


def test_fixed_step_rk4_converges(fmu_path, reference_runs) -> None:
    """RK4 is 4th order: halving h_fixed divides the global error by about 2^4 = 16.

    The rotor speeds follow a smooth ODE and show that order at once. Pitch passes through the
    smoothed Coulomb friction, whose time scale v_c/|psi''| is about 1 ms, so its error reaches
    the asymptotic regime only once h_fixed is below that; over three halvings from 10 ms it
    must still fall by well over 2^3 (first order).
    """
    sc = SCENARIOS[3]
    ref = reference_runs[sc.name]
    runs = [fmu.simulate(sc.t, sc.u, {"solver": 1, "h_fixed": h}, fmu=fmu_path) for h in (0.01, 0.005, 0.0025, 0.00125)]
    err = {name: [np.max(np.abs(r[name] - ref[name])) for r in runs] for name in ("omega_m", "psi")}
    assert 12.0 < err["omega_m"][0] / err["omega_m"][1] < 20.0, err["omega_m"]
    assert all(a > b for a, b in zip(err["psi"], err["psi"][1:])), err["psi"]
    assert err["psi"][0] / err["psi"][-1] > 30.0, err["psi"]


@pytest.mark.parametrize("lock", ["lock_psi", "lock_phi"])
def test_locked_axis_matches_reference_and_stays_put(built, lock: str) -> None:
    sc = scenarios.squares(DURATION)
    start = {lock: True, "psi_start": -0.2, "phi_start": 0.3, "psi_dot_start": 0.5, "phi_dot_start": -0.5}
    p = {**default_parameters(), **start}
    c = core.simulate(sc.t, sc.u, p)
    ref = reference.outputs(sc.t, sc.u, p, rtol=REFERENCE_RTOL, atol=REFERENCE_ATOL)
    held = "psi" if lock == "lock_psi" else "phi"
    free = "phi" if held == "psi" else "psi"
    assert np.all(c[held] == start[f"{held}_start"]) and np.all(c[f"{held}_dot"] == 0.0)
    assert np.ptp(c[free]) > 0.1  # the free axis moves
    magnitude = float(np.max(np.abs(ref[free])))
    bound = error_bound(c.stats.n_steps, p["rel_tol"], p["abs_tol"], magnitude) + error_bound(
        sc.t.size * 50, REFERENCE_RTOL, REFERENCE_ATOL, magnitude)
    assert np.max(np.abs(c[free] - ref[free])) <= bound
