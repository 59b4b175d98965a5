"""Logs sampled faster than the replay rate: how diagnose thins them (trms.pipeline.diagnose.decimate).

The property: replaying a thinned clean log with the true parameters leaves only the measurement
noise.  The earlier block means (mean input placed at the block's mean time, held from there)
delayed every command by (k-1)/2 samples and left a held-out pitch residual 22 x the noise on a
clean 1 kHz PRBS log; these tests fail on that construction.
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from trms.data.logs import Log
from trms.data.synth import SynthSpec, synthesize
from trms.identify.replay import make_replay, rms
from trms.model import rigs
from trms.pipeline.diagnose import MAX_RATE, decimate, decimation_factor, run
from trms.tools import rate_family


def _log(rate: float, seed: int = 5, duration: float = 20.0) -> tuple[Log, dict]:
    synth = synthesize(SynthSpec(duration=duration, sample_rate=rate, excitation="prbs", seed=seed))
    return synth.as_log(f"synthetic {rate:g} Hz"), synth.model_values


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


@pytest.mark.parametrize("rate", [200.0, 500.0, 1000.0])
def test_a_clean_fast_log_has_no_significant_effect(rate: float) -> None:
    """The whole diagnosis of a clean 60 s PRBS log at each rate: nothing hidden, so nothing found.
    The beam hits the rig's lower pitch stop once, in the held-out part (-1.233 rad against the
    stop at -1.222): the baseline must have the rig's stops there, or the held-out pitch residual
    is 61 x the noise and the verdict `unexplained_residual`."""
    lg, _ = _log(rate, duration=60.0)
    assert np.min(lg.channels["psi"]) < rigs.ASSUMED_PITCH_RANGE[0]
    result = run(lg)
    assert result.verdict == "no_significant_effect", result.summary


def test_the_rates_family_is_synths_log_through_the_sweep_command() -> None:
    """`trms sweep --family rates`: seed k plays excitation k % 3 at the case's rate, as
    `trms synth --seed k // 3` writes it, and the command prints each rate's count."""
    task = rate_family.RateTask("clean_500hz", 4)
    lg = rate_family.rate_log(task)
    assert task.excitation == "multisine" and 1.0 / lg.dt == pytest.approx(500.0)
    spec = SynthSpec(duration=rate_family.DURATION, sample_rate=500.0, excitation="multisine", seed=1)
    assert np.array_equal(lg.channels["psi"], synthesize(spec).measured["psi"])
    done = subprocess.run([sys.executable, "-m", "trms", "sweep", "--family", "rates", "--seeds", "1", "--jobs", "1",
                           "--effects", "clean_200hz"], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    assert "| clean_200hz | 1 | 1 (100 %) |" in done.stdout
    assert "- clean_200hz: no_significant_effect 1 of 1" in done.stdout
