"""Logs sampled faster than the replay rate: how diagnose thins them (trms.pipeline.diagnose.decimate).

The property: replaying a thinned clean log with the true parameters leaves only the measurement
noise.  The earlier block means (mean input placed at the block's mean time, held from there)
delayed every command by (k-1)/2 samples and left a held-out pitch residual 22 x the noise on a
clean 1 kHz PRBS log; these tests fail on that construction.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from trms.data.logs import ExperimentConfig, Log
from trms.data.synth import SynthSpec, synthesize
from trms.identify.replay import make_replay, rms
from trms.pipeline.diagnose import MAX_RATE, decimate, decimation_factor


def _log(rate: float, seed: int = 5, duration: float = 20.0) -> tuple[Log, dict]:
    synth = synthesize(SynthSpec(duration=duration, sample_rate=rate, excitation="prbs", seed=seed))
    channels = {"u_m": synth.u[:, 0], "u_t": synth.u[:, 1], **{c: synth.measured[c] for c in ("psi", "phi")}}
    return Log(synth.time, channels, f"synthetic {rate:g} Hz", [], ExperimentConfig()), synth.model_values


@pytest.mark.parametrize("dt, k", [(1e-3, 5), (0.0010000000000000002, 5), (0.0009999999999999998, 5),
                                   (2e-3, 2), (1 / 1024, 5), (5e-3, 1), (1e-2, 1)])
def test_factor_comes_from_the_rounded_rate(dt: float, k: int) -> None:
    assert decimation_factor(dt) == k


def test_inputs_keep_their_integral_and_outputs_their_samples() -> None:
    lg, _ = _log(1000.0, duration=5.0)
    thin = decimate(lg)
    k = decimation_factor(lg.dt)
    assert np.array_equal(thin.time, lg.time[::k][: len(thin)])
    assert np.array_equal(thin.channels["psi"], lg.channels["psi"][::k][: len(thin)])
    for u in ("u_m", "u_t"):
        held = np.sum(thin.channels[u][:-1]) * k  # each held over k original samples
        original = np.sum(lg.channels[u][: (len(thin) - 1) * k])
        assert held == pytest.approx(original, rel=1e-12, abs=1e-12)
    assert 1.0 / thin.dt <= MAX_RATE * (1 + 1e-9)
    assert "every 5th sample kept" in thin.notes[-1]


@pytest.mark.parametrize("rate", [500.0, 1000.0])
def test_clean_fast_log_replays_to_the_noise(rate: float) -> None:
    """With the true parameters the held-out residual is the measurement noise: its RMS over the
    estimated noise is 1 within sampling error (n = 1600 held-out samples: relative SE of an RMS
    1/sqrt(2n) = 1.8 %, larger for the quantisation error, which is correlated while the beam is
    slow), so 1.15 is several SE above it and far below the 22 of a misplaced input."""
    lg, truth = _log(rate)
    replay = make_replay(decimate(lg), truth)
    residual = replay.residual()
    held = replay.split.holdout
    for k, channel in enumerate(replay.channels):
        ratio = rms(residual[held, k]) / replay.sigma[k]
        assert math.isfinite(ratio) and ratio < 1.15, (channel, ratio)
