"""Fit Jacobians by forward sensitivities against forward differences (issue 16's target: at least
3x cheaper for 10 parameters, at equal or better accuracy).

    python -m trms.tools.bench.sensitivities [--duration 60] [--rate 100] [--repeat 3]

On a log of ``duration`` seconds at ``rate`` Hz (a multisine on both drives, free 2-DOF), the
Jacobian d y / d theta of the outputs for 10 parameters (nominal ones and the start angles) is
taken twice, in the same run:

* by sensitivities: one ``core.simulate_sensitivities`` run (the variational equations on the
  state's steps);
* by forward differences as :func:`trms.identify.fitting.fit` takes them: one extra simulation per
  parameter, step 1e-4 relative (``DEFAULT_DIFF_STEP`` in log space; the baseline run is the
  fit's residual, not counted).

Times are the best of ``repeat`` runs (wall clock, perf_counter). The accuracy of each is the
largest column error max|J - J_ref| / max|J_ref| against central differences of runs at a tolerance
1000 times tighter (rel_tol 1e-11, abs_tol 1e-13, step 1e-4 relative, Richardson-extrapolated:
noise ~1e-6, truncation below it). Prints a table and the time ratio; nothing is asserted.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from trms.identify.fitting import DEFAULT_DIFF_STEP
from trms.model.description import default_parameters
from trms.runtime import core

NAMES = ("I_psi", "I_phi", "f_vpsi", "f_vphi", "C_Tm_pos", "C_Tt_pos", "k_um", "k_ut", "psi_start", "phi_start")
#: The start angles are 0 by default: a start off the rest position, as a log has.
VALUES = {"psi_start": -0.3, "phi_start": 0.2}
TIGHT = {"rel_tol": 1e-11, "abs_tol": 1e-13}


def multisine(duration: float, rate: float) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(0.0, duration, 1.0 / rate)
    u_m = 0.4 + 0.3 * np.sin(0.31 * t) + 0.2 * np.sin(1.7 * t + 0.4) + 0.1 * np.sin(5.3 * t + 1.1)
    u_t = 0.25 * np.sin(0.23 * t + 0.7) + 0.15 * np.sin(1.1 * t) + 0.1 * np.sin(3.9 * t + 2.0)
    return t, np.column_stack([u_m, u_t])


def _step(value: float) -> float:
    return DEFAULT_DIFF_STEP * abs(value) if value != 0.0 else DEFAULT_DIFF_STEP


def by_differences(t: np.ndarray, u: np.ndarray, values: dict, y0: np.ndarray) -> np.ndarray:
    jac = np.empty((*y0.shape, len(NAMES)))
    for j, n in enumerate(NAMES):
        h = _step(float(values[n]))
        jac[:, :, j] = (core.simulate(t, u, {**values, n: values[n] + h}).y - y0) / h
    return jac


def reference(t: np.ndarray, u: np.ndarray, values: dict) -> np.ndarray:
    """Central differences at TIGHT, Richardson-extrapolated, (4 D(h/2) - D(h)) / 3: a pendulum
    rings for a minute, so y(theta) bends (the phase grows with t) and a plain D(h) is off by
    1e-3 for I_psi; the extrapolation leaves O(h^4)."""
    tight = {**values, **TIGHT}

    def central(n: str, h: float) -> np.ndarray:
        return (core.simulate(t, u, {**tight, n: values[n] + h}).y
                - core.simulate(t, u, {**tight, n: values[n] - h}).y) / (2 * h)

    cols = []
    for n in NAMES:
        h = _step(float(values[n]))
        cols.append((4.0 * central(n, h / 2) - central(n, h)) / 3.0)
    return np.stack(cols, axis=-1)


def column_error(jac: np.ndarray, ref: np.ndarray) -> float:
    scale = np.max(np.abs(ref), axis=(0, 1))
    return float(np.max(np.max(np.abs(jac - ref), axis=(0, 1)) / np.where(scale > 0, scale, 1.0)))


def best(f, repeat: int) -> tuple[float, object]:
    out, fastest = None, np.inf
    for _ in range(repeat):
        a = time.perf_counter()
        out = f()
        fastest = min(fastest, time.perf_counter() - a)
    return fastest, out


def run(duration: float = 60.0, rate: float = 100.0, repeat: int = 3) -> dict[str, float]:
    t, u = multisine(duration, rate)
    values = {**default_parameters(), **VALUES}
    values = {n: values[n] for n in (*NAMES, *VALUES)}
    t_sim, base = best(lambda: core.simulate(t, u, values), repeat)
    t_fd, fd = best(lambda: by_differences(t, u, values, base.y), repeat)
    t_sens, (y, sens) = best(lambda: core.simulate_sensitivities(t, u, values, NAMES), repeat)
    assert np.array_equal(y, base.y)
    ref = reference(t, u, values)
    return {"simulation_s": t_sim, "differences_s": t_fd, "sensitivities_s": t_sens,
            "ratio": t_fd / t_sens, "differences_error": column_error(fd, ref),
            "sensitivities_error": column_error(sens, ref)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--rate", type=float, default=100.0)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args(argv)
    r = run(a.duration, a.rate, a.repeat)
    print(f"Jacobian of {len(NAMES)} parameters on {a.duration:g} s at {a.rate:g} Hz "
          f"(one simulation {1e3 * r['simulation_s']:.1f} ms)")
    print(f"  {'method':<24}{'time [ms]':>12}{'column error':>16}")
    print(f"  {'forward differences':<24}{1e3 * r['differences_s']:>12.1f}{r['differences_error']:>16.2e}")
    print(f"  {'sensitivities':<24}{1e3 * r['sensitivities_s']:>12.1f}{r['sensitivities_error']:>16.2e}")
    print(f"  time ratio differences / sensitivities: {r['ratio']:.2f} (target >= 3)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
