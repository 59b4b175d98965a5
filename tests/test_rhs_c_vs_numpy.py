"""The C right-hand side equals the independent NumPy one at random states and inputs."""

from __future__ import annotations

import numpy as np
import pytest

from trms.model import reference
from trms.model.description import default_parameters
from trms.runtime import core

N_POINTS = 10_000
# Both sides evaluate the same closed-form expressions in double precision; the only
# differences are the order of floating-point operations, worth a few ulp of the largest
# term that enters each component, so 1e-12 relative to the component's scale is far above
# rounding and far below any modelling difference.
RTOL = 1e-12


def random_states(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    x = np.column_stack([
        rng.uniform(-1.6, 1.6, n),       # psi over the beam's mechanical range
        rng.uniform(-3.0, 3.0, n),       # phi
        rng.uniform(-3.0, 3.0, n),       # psi_dot
        rng.uniform(-3.0, 3.0, n),       # phi_dot
        rng.uniform(-400.0, 400.0, n),   # omega_m, both senses of rotation
        rng.uniform(-400.0, 400.0, n),   # omega_t
    ])
    slow = rng.random(n) < 0.1           # the smoothed-Coulomb region |q_dot| ~ v_c
    x[slow, 2:4] = rng.uniform(-5e-3, 5e-3, (slow.sum(), 2))
    u = rng.uniform(-3.5, 3.5, (n, 2))  # includes inputs beyond u_max = 2.5 (clipped)
    return x, u


@pytest.mark.parametrize("full_rotor", [False, True])
def test_c_rhs_equals_numpy(built, full_rotor: bool) -> None:
    rng = np.random.default_rng(20261214 + full_rotor)
    x, u = random_states(rng, N_POINTS)
    p = {**default_parameters(), "full_rotor_dynamics": full_rotor}
    c_dx = core.rhs(x, u, p)
    np_dx = reference.rhs(x.T, u.T, p).T
    scale = np.max(np.abs(np_dx), axis=0)
    excess = np.abs(c_dx - np_dx) / (RTOL * (np.abs(np_dx) + scale))
    worst = np.unravel_index(np.argmax(excess), excess.shape)
    assert excess.max() <= 1.0, f"state {worst[0]}, component {worst[1]}: C {c_dx[worst]!r} vs NumPy {np_dx[worst]!r}"
    assert np.mean(np.abs(u) > 2.5) > 0.2  # saturation was exercised


def test_rhs_rejects_singular_mass_matrix(built) -> None:
    # H_c, H_s large enough that I_psi*(I_phi + I_c cos^2) = (H_c cos + H_s sin)^2 somewhere
    p = {**default_parameters(), "H_c": 0.05, "H_s": 0.05}
    with pytest.raises(core.CoreError, match="singular"):
        core.check_params(p)
