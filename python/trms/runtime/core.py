"""The C physics core through cffi: fast batch simulation and direct right-hand-side checks.

This is the same code the FMU runs (``c_src/trms_core.c``, ``trms_solver.c`` and the model
layer ``trms_model.c``, which carries the input delay), loaded from ``build/libtrms_core.so``
without the FMI layer. The declarations are read from the C headers
themselves, so Python cannot drift from them.
"""

from __future__ import annotations

import functools
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from cffi import FFI

from trms.errors import TrmsError
from trms.model.description import SOURCE_ROOT, parameters
from trms.runtime.builder import CORE_LIBRARY

HEADERS = ("trms_vars.h", "trms_core.h", "trms_solver.h", "trms_sim.h")
NX, NU, NY = 6, 2, 8
#: Room for the core's longest message (a solver stall names the state and its parameters).
MESSAGE_SIZE = 1024


class CoreError(TrmsError, RuntimeError):
    """The C core rejected the parameters or the solver failed; ``status`` is the trms_status."""

    def __init__(self, message: str, status: int, rows_done: int = 0) -> None:
        super().__init__(message)
        self.status = status
        self.rows_done = rows_done

    def __reduce__(self) -> tuple[type, tuple[str, int, int]]:
        """Picklable with its fields: a worker process's error must reach the parent (an
        unpicklable one breaks a process pool for every task still queued)."""
        return (type(self), (str(self), self.status, self.rows_done))


class CoreNotBuiltError(TrmsError, FileNotFoundError):
    """build/libtrms_core.so is missing."""


def _declarations() -> str:
    text = "\n".join((SOURCE_ROOT / "c_src" / h).read_text() for h in HEADERS)
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    return "\n".join(line for line in text.splitlines() if not line.lstrip().startswith("#"))


@functools.lru_cache(maxsize=None)
def _load(path: Path) -> tuple[FFI, object]:
    if not path.is_file():
        raise CoreNotBuiltError(f"{path} not found: run `python3 build.py` first")
    ffi = FFI()
    ffi.cdef(_declarations())
    return ffi, ffi.dlopen(str(path))


def library(path: Path = CORE_LIBRARY) -> tuple[FFI, object]:
    """The core library through cffi; the default one is built on first use."""
    if path == CORE_LIBRARY and not path.is_file():
        from trms.runtime.builder import ensure_built

        ensure_built()
    return _load(path)


def make_params(values: Mapping[str, float | int | bool] | None = None, path: Path = CORE_LIBRARY):
    """A trms_params struct with the C defaults, overridden by ``values`` (names as in the XML)."""
    ffi, lib = library(path)
    p = ffi.new("trms_params *")
    lib.trms_default_params(p)
    known = {v.name for v in parameters()}
    for name, value in (values or {}).items():
        if name not in known:
            raise KeyError(f"unknown parameter {name!r}; see modelDescription.xml")
        setattr(p, name, value)
    return p


def _message(ffi: FFI, buf) -> str:
    return ffi.string(buf).decode("utf-8", "replace")


def check_params(values: Mapping[str, float | int | bool] | None = None) -> None:
    ffi, lib = library()
    p = make_params(values)
    msg = ffi.new(f"char[{MESSAGE_SIZE}]")
    status = lib.trms_check_params(p, msg, MESSAGE_SIZE)
    if status != 0:
        raise CoreError(_message(ffi, msg), status)


def rhs(x: np.ndarray, u: np.ndarray, values: Mapping[str, float | int | bool] | None = None) -> np.ndarray:
    """dx = f(x, u) from the C core; x (6,) or (N, 6), u (2,) or (N, 2)."""
    ffi, lib = library()
    p = make_params(values)
    xs = np.ascontiguousarray(np.atleast_2d(x), dtype=np.float64)
    us = np.ascontiguousarray(np.broadcast_to(np.atleast_2d(u), (xs.shape[0], NU)), dtype=np.float64)
    out = np.empty_like(xs)
    # One buffer per array and pointer arithmetic per row: three from_buffer calls per row cost
    # twice the right-hand side itself.
    xp, up, op = (ffi.from_buffer("double[]", a) for a in (xs, us, out))
    nx = xs.shape[1]
    for k in range(xs.shape[0]):
        status = lib.trms_rhs(p, xp + nx * k, up + NU * k, op + nx * k)
        if status != 0:
            raise CoreError(f"trms_rhs failed with status {status} at row {k}", status, k)
    return out[0] if np.ndim(x) == 1 else out


@dataclass(frozen=True)
class SolverStats:
    n_steps: int
    n_rejected: int
    n_rhs: int


@dataclass(frozen=True)
class CoreResult:
    t: np.ndarray
    y: np.ndarray  # (len(t), 8): psi, phi, psi_dot, phi_dot, omega_m, omega_t, i_m, i_t
    stats: SolverStats

    def __getitem__(self, name: str) -> np.ndarray:
        from trms.runtime.fmu import OUTPUT_NAMES

        return self.y[:, OUTPUT_NAMES.index(name)]


def _grid(t: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The sample times and held inputs as C arrays, checked: u is (len(t), NU), t increases."""
    ts = np.ascontiguousarray(t, dtype=np.float64)
    us = np.ascontiguousarray(u, dtype=np.float64)
    if us.shape != (ts.size, NU):
        raise ValueError(f"u must have shape ({ts.size}, {NU}), got {us.shape}")
    if ts.size > 1 and not np.all(np.diff(ts) > 0):
        raise ValueError("t must be strictly increasing")
    return ts, us


def simulate(t: np.ndarray, u: np.ndarray, values: Mapping[str, float | int | bool] | None = None, *,
             dense: bool = False) -> CoreResult:
    """Simulate on the grid t with u[k] held on [t_k, t_k+1), as the FMU under an FMI master.

    ``dense=False`` steps exactly as the FMU does (one solver call per interval; bit-identical
    to it).  ``dense=True`` integrates each run of intervals with an unchanged input in one
    adaptive pass and reads the states at the grid points from the Dormand-Prince continuous
    extension: the same tolerance at a fraction of the steps when the grid is fine (batch
    sweeps); it needs ``solver = 0`` and ``T_d = 0``.
    """
    ffi, lib = library()
    p = make_params(values)
    ts, us = _grid(t, u)
    y = np.empty((ts.size, NY))
    solver = ffi.new("trms_solver *")
    done = ffi.new("size_t *")
    msg = ffi.new(f"char[{MESSAGE_SIZE}]")
    status = lib.trms_simulate(p, ts.size, ffi.from_buffer("double[]", ts), ffi.from_buffer("double[]", us),
                               int(dense), ffi.from_buffer("double[]", y), done, solver, msg, MESSAGE_SIZE)
    if status != 0:
        raise CoreError(_message(ffi, msg), status, int(done[0]))
    return CoreResult(ts, y, SolverStats(solver.n_steps, solver.n_rejected, solver.n_rhs))


#: Most parameters one sensitivity run carries (TRMS_NSENS_MAX of trms_core.h).
MAX_SENSITIVITIES = 32


@functools.cache
def _value_references() -> dict[str, int]:
    from trms.model.description import variables

    return {v.name: v.value_reference for v in variables()}


def has_sensitivity(name: str) -> bool:
    """Whether ``simulate_sensitivities`` gives ``name`` an analytic sensitivity (the *_start
    states, the sensor offsets and every parameter of the right-hand side and the outputs; not
    the input delay T_d, the solver settings, Integer or Boolean parameters: difference those)."""
    vr = _value_references().get(name)
    if vr is None:
        return False
    _, lib = library()
    return bool(lib.trms_sens_supported(vr))


def simulate_sensitivities(t: np.ndarray, u: np.ndarray, values: Mapping[str, float | int | bool] | None,
                           names: tuple[str, ...] | list[str], *, dense: bool = False
                           ) -> tuple[np.ndarray, np.ndarray]:
    """The outputs of :func:`simulate` (the same numbers) and their forward sensitivities.

    Returns ``(y, jac)``: ``y`` (len(t), 8) as ``simulate(t, u, values, dense=dense).y`` and
    ``jac`` (len(t), 8, len(names)), ``jac[k, r, j] = d y_r(t_k) / d names[j]``, from the
    variational equations integrated with the state in the C core (``trms_simulate_sens``).
    Needs ``solver = 0`` and ``T_d = 0``; every name must satisfy :func:`has_sensitivity`.
    """
    ffi, lib = library()
    refs = _value_references()
    unknown = [n for n in names if n not in refs]
    if unknown:
        raise KeyError(f"unknown parameters {unknown}; see modelDescription.xml")
    if not 1 <= len(names) <= MAX_SENSITIVITIES:
        raise ValueError(f"{len(names)} sensitivity parameters: between 1 and {MAX_SENSITIVITIES} are possible")
    p = make_params(values)
    ts, us = _grid(t, u)
    m = len(names)
    vr = np.array([refs[n] for n in names], dtype=np.intc)
    y = np.empty((ts.size, NY))
    jac = np.empty((ts.size, NY, m))
    solver = ffi.new("trms_solver *")
    done = ffi.new("size_t *")
    msg = ffi.new(f"char[{MESSAGE_SIZE}]")
    status = lib.trms_simulate_sens(p, ts.size, ffi.from_buffer("double[]", ts), ffi.from_buffer("double[]", us),
                                    int(dense), m, ffi.from_buffer("int[]", vr), ffi.from_buffer("double[]", y),
                                    ffi.from_buffer("double[]", jac), done, solver, msg, MESSAGE_SIZE)
    if status != 0:
        raise CoreError(_message(ffi, msg), status, int(done[0]))
    return y, jac
