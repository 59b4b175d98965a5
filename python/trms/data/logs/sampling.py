"""Plausible sample rates and spans of a rig log, and the time unit that would make one plausible."""

from __future__ import annotations

import math

import numpy as np

from trms.data.logs.units import Unit, _lookup_unit, known_units

#: Plausible sample rates of a rig log, Hz.  Low end: the fastest modelled dynamics, the tail
#: rotor's speed time constant of 0.27 s (README, TRAS rotor steps), must span at least about 5
#: samples to be fitted.  High end: the rig's DAQs log at 1 kHz (TRAS) to a few kHz; above 20 kHz
#: the samples resolve nothing the model has (it drops the armature's 1.1e-4 s time constant).
#: The band is a factor 1000 wide, so reading seconds as ms (or ms as us) moves a log sampled
#: inside it out of the band.
SAMPLE_RATE_RANGE_HZ = (20.0, 20_000.0)
#: Longest plausible rig log, s: experiments last minutes to hours, never days.
MAX_LOG_SPAN_S = 86_400.0
#: Step deviations below this fraction of the median step are float noise: grid replaced exactly.
_EXACT_JITTER = 1e-6


def _time_scale_problem(step: float, span: float) -> str | None:
    """Why a median step and a span (in s) are implausible for a rig log, or None.

    The rate band is inclusive up to float noise of the time stamps (_EXACT_JITTER)."""
    low, high = SAMPLE_RATE_RANGE_HZ
    rate = 1.0 / step
    if not low * (1.0 - _EXACT_JITTER) <= rate <= high * (1.0 + _EXACT_JITTER):
        return (f"sample interval {step:.3g} s ({rate:.3g} Hz) is implausible for a rig log "
                f"({low:g} Hz to {high / 1000:g} kHz)")
    if span > MAX_LOG_SPAN_S:
        return (f"spans {span:.4g} s ({span / 86_400:.3g} days): more than "
                f"{MAX_LOG_SPAN_S / 86_400:g} day is implausible for a rig log")
    return None


def _plausible_time_unit(raw_step: float, raw_span: float, current: Unit) -> Unit | None:
    """The registered time unit that makes a raw step and span plausible, nearest (on a log
    scale) to the middle of the rate band; None if there is none."""
    low, high = SAMPLE_RATE_RANGE_HZ
    centre = math.sqrt(low * high)
    best: tuple[float, Unit] | None = None
    for name in known_units("time"):
        unit = _lookup_unit(name)
        if unit is None or unit is current:
            continue
        zero, step, span = (float(v) for v in unit.convert(np.array([0.0, raw_step, raw_span])))
        step, span = step - zero, span - zero
        if step <= 0 or _time_scale_problem(step, span) is not None:
            continue
        distance = abs(math.log(1.0 / (step * centre)))
        if best is None or distance < best[0]:
            best = (distance, unit)
    return best[1] if best else None


_UNIT_WORDS = {"s": "seconds", "ms": "milliseconds", "us": "microseconds", "min": "minutes"}


def _sample_time_hint(step: float, span: float) -> str:
    """For sample_time (always in s): the value it would have if it was given in another unit."""
    s_unit = _lookup_unit("s")
    assert s_unit is not None
    better = _plausible_time_unit(step, span, s_unit)
    if better is None:
        return ""
    value = float(better.convert(np.array([step]))[0])
    return (f"; it looks like {_UNIT_WORDS.get(better.name, better.name)}: sample_time is in "
            f"seconds, e.g. {value:.6g}")
