"""Error bounds of the adaptive solver, derived from its tolerances (shared by the tests)."""

from __future__ import annotations


def error_bound(n_steps: int, rel_tol: float, abs_tol: float, magnitude: float) -> float:
    """Global error of an error-per-step controlled integrator on a non-expanding flow.

    Each accepted step commits a local error of at most rel_tol*|y| + abs_tol (weighted RMS norm
    <= 1); the pitch and yaw dynamics are damped oscillators, so perturbations are not amplified
    and the global error is at most the sum of the local ones.
    """
    return n_steps * (rel_tol * magnitude + abs_tol)
