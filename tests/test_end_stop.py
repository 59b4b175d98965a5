"""The mechanical end stops (effect end_stop, docs/model.md "End stops"): off, the model is the
paper's to the bit; on, a hit lasts many solver steps and rebounds as a padded stop does, and
the C core agrees with the NumPy reference through the contacts."""

from __future__ import annotations

import numpy as np
import pytest

from trms.identify.discovery.candidates import stop_contacts
from trms.model import reference, scenarios
from trms.model.description import default_parameters
from trms.runtime import core

#: A pitch-only swing past the upper stop: yaw clamped, rotors off.
PSI_MAX = default_parameters()["psi_max"]
STOPS = {"k_stop_psi": 500.0, "k_stop_phi": 500.0, "c_stop": 1.0}
#: Every stop parameter away from its default, the stiffnesses still 0 (off).
OFF_BUT_SET = {"psi_min": -0.3, "psi_max": 0.1, "phi_min": -0.2, "phi_max": 0.2, "c_stop": 3.0}


def _driven() -> tuple[np.ndarray, np.ndarray]:
    """An input that swings the beam through the OFF_BUT_SET ranges."""
    sc = scenarios.multisine(duration=5.0, dt=0.01, seed=2)
    return sc.t, sc.u * 1.5


@pytest.mark.parametrize("variant", [{}, {"solver": 1}, {"full_rotor_dynamics": True}])
def test_stops_off_change_no_bit_of_the_core(built, variant: dict) -> None:
    t, u = _driven()
    plain = core.simulate(t, u, variant)
    assert np.max(plain["psi"]) > OFF_BUT_SET["psi_max"] and np.min(plain["phi"]) < OFF_BUT_SET["phi_min"]
    assert core.simulate(t, u, {**variant, **OFF_BUT_SET}).y.tobytes() == plain.y.tobytes()


def test_stops_off_change_no_bit_of_the_reference() -> None:
    t, u = _driven()
    p = default_parameters()
    plain = reference.outputs(t[:50], u[:50], p)
    set_off = reference.outputs(t[:50], u[:50], {**p, **OFF_BUT_SET})
    assert all(np.array_equal(plain[n], set_off[n]) for n in plain)


def _hit(speed: float, dt: float = 1e-4) -> tuple[float, float, core.CoreResult]:
    """The rebound speed ratio and contact time of one hit of the upper pitch stop at ``speed``."""
    t = np.arange(0.0, 0.2, dt)
    start = {"lock_phi": True, "psi_start": PSI_MAX - 1e-3, "psi_dot_start": speed}
    run = core.simulate(t, np.zeros((t.size, 2)), {**start, **STOPS})
    contact = np.flatnonzero(run["psi"] > PSI_MAX)
    leaves = contact[np.argmax(np.diff(contact) > 1)] + 1 if np.any(np.diff(contact) > 1) else contact[-1] + 1
    return -run["psi_dot"][leaves] / speed, (leaves - contact[0]) * dt, run


@pytest.mark.parametrize(("speed", "restitution"), [(0.5, (0.7, 0.85)), (1.0, (0.55, 0.7)), (2.0, (0.35, 0.55))])
def test_a_hit_rebounds_like_a_padded_stop(built, speed: float, restitution: tuple[float, float]) -> None:
    """Hunt-Crossley damping: a faster hit loses a larger share of its speed; the contact lasts
    about pi*sqrt(I_psi/k_stop) = 36 ms and the beam goes about 1 mrad per rad/s past the stop."""
    e, contact, run = _hit(speed)
    assert restitution[0] < e < restitution[1]
    assert 0.03 < contact < 0.045
    assert np.max(run["psi"]) - PSI_MAX < 0.01 * speed


def test_a_hit_lasts_many_solver_steps(built) -> None:
    """On a 10 ms grid the adaptive solver resolves the 36 ms contact with tens of steps."""
    t = np.arange(0.0, 0.1, 0.01)
    start = {"lock_phi": True, "psi_start": PSI_MAX - 1e-3, "psi_dot_start": 2.0}
    free = core.simulate(t, np.zeros((t.size, 2)), start)
    hit = core.simulate(t, np.zeros((t.size, 2)), {**start, **STOPS})
    assert hit.stats.n_steps - free.stats.n_steps >= 20
    assert np.max(hit["psi"]) < PSI_MAX + 0.03 < np.max(free["psi"])


def test_core_matches_reference_through_repeated_hits(built) -> None:
    """A driven beam against both pitch stops for 3 s: the two solutions differ by less than the
    solvers' global error bound (as tests/test_effects.py), far less than the stops move them."""
    sc = scenarios.multisine(duration=3.0, dt=0.01, seed=7)
    p = {**default_parameters(), "rel_tol": 1e-10, "abs_tol": 1e-12, **STOPS, "psi_min": -0.6, "psi_max": 0.0}
    run = core.simulate(sc.t, sc.u, p)
    ref = reference.outputs(sc.t, sc.u, p, rtol=1e-11, atol=1e-12)
    bound = 2.0 * run.stats.n_steps * (1e-10 * np.max(np.abs(ref["psi_dot"])) + 1e-12)
    assert np.max(np.abs(run["psi_dot"] - ref["psi_dot"])) <= bound
    assert np.max(np.abs(run["psi"] - ref["psi"])) <= bound
    assert np.max(run["psi"]) < 0.02 and np.min(run["psi"]) > -0.62


def test_bad_stop_range_is_refused(built) -> None:
    with pytest.raises(core.CoreError, match="psi_min = .* must be below psi_max"):
        core.check_params({"psi_min": 0.5, "psi_max": 0.4})
    with pytest.raises(ValueError, match="each minimum must be below its maximum"):
        reference.rhs(np.zeros(6), np.zeros(2), {**default_parameters(), "phi_min": 1.0, "phi_max": -1.0})


def test_contacts_are_extremes_visited_again_and_again() -> None:
    t = np.arange(0.0, 20.0, 0.01)
    swing = 0.5 * np.exp(-t / 10.0) * np.sin(2.0 * t)  # a decaying free swing: each height once
    assert stop_contacts(swing) == (None, None)
    clipped = np.minimum(0.5 * np.sin(2.0 * t), 0.3)  # a stop at 0.3 hit on every period
    # a periodic swing comes back to its lowest angle as well: only the fit tells a stop from it
    assert stop_contacts(clipped) == (pytest.approx(-0.5), pytest.approx(0.3))
    # one swing that ends near the nominal stop touches it
    assert stop_contacts(swing, (-1.0, 0.47)) == (None, pytest.approx(np.max(swing)))
    assert stop_contacts(swing, (-1.0, 0.6)) == (None, None)


def test_start_states_estimated_with_the_stop_on_leave_the_stop_free_valley(built) -> None:
    """The replay estimates a log's unmeasured start states over its first seconds without a stop;
    on a beam that reaches its stop at once they settle where the trajectory never touches it
    (the beam's rate and the rotor speed bent to mimic the clipped swing), so that no stop
    position changes the output. Fitted again with the true stop on and the rest-or-steady
    guesses (``wide``), they give the truth's fit cost: its residual is the measurement error
    alone, a mean square of 1 in the log's own noise estimate, within 1.5 for the window's
    start-state estimate; the narrow guesses stay in the valley (over 100 times that)."""
    from trms.identify.discovery.shooting import fit_cost
    from trms.identify.replay import fitted_starts
    from trms.tools import sweep

    case = sweep.CASES["end_stop"]
    replay = sweep.synthetic_replay(case, 0, 2e-4, 30.0)
    stop = {**replay.base, **case.values}
    narrow, wide = fitted_starts(replay, stop), fitted_starts(replay, stop, wide=True)
    assert fit_cost(replay, {**stop, **wide}) < 1.5
    assert fit_cost(replay, {**stop, **narrow}) > 100 * 1.5
