"""The commanded inputs on the log's grid (:func:`excitation`): the paper's tests, a multisine, a
PRBS, a free decay, or the commands of a file (``synth --input``); and the play (backlash) operator."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from trms.data.synth.spec import _STREAMS, U_DECIMALS, SynthError, SynthSpec
from trms.model import scenarios

#: Maximum-length LFSR feedback taps (1-based register positions) by register length.
PRBS_TAPS: dict[int, tuple[int, ...]] = {
    5: (5, 3), 6: (6, 5), 7: (7, 6), 8: (8, 6, 5, 4), 9: (9, 5), 10: (10, 7), 11: (11, 9),
    12: (12, 11, 10, 4), 13: (13, 12, 11, 8), 14: (14, 13, 12, 2), 15: (15, 14), 16: (16, 15, 13, 4),
}


def prbs_bits(n_clocks: int, order: int, state: int) -> np.ndarray:
    """``n_clocks`` bits of the maximum-length LFSR sequence of ``order`` from register ``state``."""
    if order not in PRBS_TAPS:
        raise SynthError(f"no PRBS taps for order {order}; orders {min(PRBS_TAPS)}..{max(PRBS_TAPS)}")
    if not 0 < state < 2**order:
        raise SynthError(f"PRBS register state must be in 1..{2**order - 1}, got {state}")
    register = [(state >> i) & 1 for i in range(order)]
    taps = [t - 1 for t in PRBS_TAPS[order]]
    bits = np.empty(n_clocks, dtype=np.int8)
    for k in range(n_clocks):
        bits[k] = register[-1]
        feedback = 0
        for tap in taps:
            feedback ^= register[tap]
        register = [feedback, *register[:-1]]
    return bits


def _prbs_order(n_clocks: int) -> int:
    """Shortest register whose period 2^n - 1 covers the log (the longest one if none does)."""
    return next((n for n in sorted(PRBS_TAPS) if 2**n - 1 >= n_clocks), max(PRBS_TAPS))


def _prbs(spec: SynthSpec, t: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    per_clock = round(spec.prbs_clock * spec.sample_rate)
    index = np.arange(t.size) // per_clock
    n_clocks = int(index[-1]) + 1
    order = _prbs_order(n_clocks)
    state_m = int(rng.integers(1, 2**order))
    state_t = state_m
    while state_t == state_m:
        state_t = int(rng.integers(1, 2**order))
    columns = []
    for state, (low, high) in ((state_m, spec.prbs_levels_m), (state_t, spec.prbs_levels_t)):
        bits = prbs_bits(n_clocks, order, state)[index]
        columns.append(np.where(bits == 1, high, low))
    return np.column_stack(columns)


def _scaled(u: np.ndarray, amplitude: float) -> np.ndarray:
    """Each input scaled by ``amplitude`` about its mid level (max + min)/2."""
    if amplitude == 1.0:
        return u
    mid = 0.5 * (u.max(axis=0) + u.min(axis=0))
    return np.asarray(mid + amplitude * (u - mid), dtype=np.float64)


def _to_resolution(u: np.ndarray) -> np.ndarray:
    """Round to the log's decimals exactly as the CSV reader will parse them (no -0.0)."""
    flat = [float(f"{v:.{U_DECIMALS}f}") + 0.0 for v in u.ravel().tolist()]
    return np.asarray(flat, dtype=np.float64).reshape(u.shape)


def excitation(spec: SynthSpec) -> tuple[np.ndarray, np.ndarray]:
    """Sample times (n,) and commanded inputs (n, 2) of the spec, at the log's resolution."""
    rng = np.random.default_rng([spec.seed, _STREAMS["excitation"]])
    t = scenarios.grid(spec.duration, spec.dt)
    if spec.excitation == "input":
        return t, _to_resolution(_scaled(played_commands(spec, t), spec.amplitude))
    if spec.excitation == "prbs":
        u = _prbs(spec, t, rng)
    elif spec.excitation == "free_decay":
        u = np.zeros((t.size, 2))
    elif spec.excitation == "multisine":
        u = scenarios.multisine(spec.duration, spec.dt, seed=int(rng.integers(2**31))).u
    else:
        u = getattr(scenarios, spec.excitation)(spec.duration, spec.dt).u
    return t, _to_resolution(_scaled(np.asarray(u, dtype=np.float64), spec.amplitude))


def play(x: np.ndarray, half_width: float) -> np.ndarray:
    """Play (backlash) operator: the output follows x only once x leaves +-half_width around it;
    it starts at x[0]."""
    if half_width <= 0.0:
        return np.asarray(x, dtype=np.float64).copy()
    out = np.empty(len(x))
    y = float(x[0])
    for k, value in enumerate(np.asarray(x, dtype=np.float64).tolist()):
        y = min(max(y, value - half_width), value + half_width)
        out[k] = y
    return out


def read_commands(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Times from 0 and the commands (n, 2) of a command file: a log (CSV or .mat) with u_m and
    u_t, read by the log loader (so units, delimiters, sidecars and its safety apply), the beam
    clamped (no angle needed)."""
    from trms.data.logs import ExperimentConfig, LogError, load_log

    try:
        lg = load_log(path, config=ExperimentConfig(locked="both"))
    except LogError as exc:
        raise SynthError(f"--input: {exc}") from None
    return lg.time - lg.time[0], np.column_stack([lg.channels["u_m"], lg.channels["u_t"]])


def input_grid(path: str | Path) -> dict[str, float]:
    """The ``duration`` and ``sample_rate`` of a spec that plays the commands of ``path``: the file's."""
    t, _ = read_commands(path)
    return {"duration": float(t[-1]), "sample_rate": round(1.0 / float(np.median(np.diff(t))), 6)}


def played_commands(spec: SynthSpec, t: np.ndarray) -> np.ndarray:
    """The commands of ``spec.input`` on the spec's grid ``t``; refused unless the file is
    sampled evenly on that grid (the synthesized log must hold each command where the file does)."""
    assert spec.input is not None
    times, u = read_commands(spec.input)
    if times.size != t.size or not np.allclose(times, t, rtol=0.0, atol=1e-6 * spec.dt):
        raise SynthError(f"--input {spec.input}: its {times.size} samples are not evenly spaced at "
                         f"{spec.dt:g} s from 0 to {spec.duration:g} s")
    return u
