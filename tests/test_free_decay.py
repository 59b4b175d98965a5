"""A free decay from any start settles at psi_eq = atan(G_s/G_c) and phi = phi_0, comes to
rest without chattering, and the step size grows once the beam is at rest."""

from __future__ import annotations

import math

import numpy as np
import pytest

from trms.model import scenarios
from trms.model.description import default_parameters
from trms.runtime import core, fmu

P = default_parameters()
PSI_EQ = math.atan(P["G_s"] / P["G_c"])  # eq. (45); G_c < 0 puts it on the stable branch
T_END, DT = 400.0, 0.1
# Once the large motion has died out (the pitch swing decays by viscous damping with time
# constant 2*I_psi/f_vpsi = 55 s plus Coulomb friction; 150 s covers the largest starts here),
# each axis is left inside its Coulomb band |q - q_eq| < f_c/k and creeps out of it through
# the smoothed friction, which near rest acts as a damper (f_v + f_c/v_c) against the spring k.
T_MOTION_ENDS = 150.0


def creep_bound(f_v: float, f_c: float, k: float) -> float:
    """Creep left at T_END, plus the solver's absolute error scale abs_tol as a floor."""
    tau = (f_v + f_c / P["v_c"]) / k
    return (f_c / k) * math.exp(-(T_END - T_MOTION_ENDS) / tau) + P["abs_tol"]


K_PSI = -(P["G_c"] * math.cos(PSI_EQ) + P["G_s"] * math.sin(PSI_EQ))  # pitch gravity stiffness
PSI_BOUND = creep_bound(P["f_vpsi"], P["f_cpsi"], K_PSI)
PHI_BOUND = creep_bound(P["f_vphi"], P["f_cphi"], P["C_c"])


def random_starts(n: int) -> list[dict[str, float]]:
    rng = np.random.default_rng(45)
    return [{"psi_start": rng.uniform(-1.2, 1.2), "phi_start": rng.uniform(-2.0, 2.0),
             "psi_dot_start": rng.uniform(-1, 1), "phi_dot_start": rng.uniform(-1, 1),
             "omega_m_start": rng.uniform(-200, 200), "omega_t_start": rng.uniform(-200, 200)} for _ in range(n)]


def test_psi_eq_value() -> None:
    # the paper quotes -0.5093 rad; tan(psi) = G_s/G_c with the 4-digit G_c = -0.275 gives -0.50938
    assert PSI_EQ == pytest.approx(-0.5093, abs=1e-4)


@pytest.mark.parametrize("start", random_starts(12))
def test_settles_from_any_start(built, start: dict[str, float]) -> None:
    sc = scenarios.free_decay(T_END, DT)
    r = core.simulate(sc.t, sc.u, start)
    assert abs(r["psi"][-1] - PSI_EQ) <= PSI_BOUND
    assert abs(r["phi"][-1] - P["phi_0"]) <= PHI_BOUND
    # at rest: no velocity reversals (chattering) in the last 100 s
    tail = r.t >= T_END - 100.0
    for name in ("psi_dot", "phi_dot"):
        assert np.count_nonzero(np.diff(np.sign(r[name][tail])) != 0) == 0, name


def test_step_size_grows_at_rest(built) -> None:
    """Over the last 100 s the solver needs about one step per communication interval."""
    start = random_starts(1)[0]
    long_run = core.simulate(scenarios.grid(T_END, DT), np.zeros((int(T_END / DT) + 1, 2)), start)
    short_t = scenarios.grid(T_END - 100.0, DT)
    short_run = core.simulate(short_t, np.zeros((short_t.size, 2)), start)
    intervals = int(100.0 / DT)
    assert long_run.stats.n_steps - short_run.stats.n_steps <= 1.1 * intervals


def test_fmu_falls_from_horizontal_to_rest(fmu_path) -> None:
    sc = scenarios.free_decay(T_END, 0.05)
    y = fmu.simulate(sc.t, sc.u, {}, fmu=fmu_path)
    assert y["psi"][0] == 0.0
    assert abs(y["psi"][-1] - PSI_EQ) <= PSI_BOUND
    assert abs(y["phi"][-1] - P["phi_0"]) <= PHI_BOUND
