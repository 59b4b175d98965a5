"""All of §3.5 on the shared Inteco TRAS logs (:func:`calibrate_tras`, the command
``python -m trms calibrate-tras``): the pitch free response with its candidate effects and decay
analysis, both rotor steps and the static thrust of both rotors.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from trms.data.logs import load_log, load_static_thrust, tras_presets
from trms.identify.diagnostics import ChannelDiagnostics
from trms.identify.fitting import CalibrationError
from trms.identify.tras.candidates import (
    DEFAULT_PITCH_CANDIDATES,
    Candidate,
    CandidateResult,
    compare_pitch_models,
    pitch_verdict,
    supported_candidates,
)
from trms.identify.tras.decay import DecayAnalysis, free_decay_analysis
from trms.identify.tras.pitch import PitchFit, fit_pitch_free_response, pitch_experiment, pitch_report
from trms.identify.tras.rotor import RotorStepFit, fit_rotor_step, rotor_names, rotor_report
from trms.identify.tras.thrust import StaticThrustFit, fit_static_thrust

__all__ = ["TRAS_FILES", "TrasCalibration", "calibrate_tras"]


TRAS_FILES = (
    "pitch_free_response.mat", "main_rotor_step.mat", "tail_rotor_step.mat",
    "static_thrust_ver_plus.mat", "static_thrust_ver_minus.mat",
    "static_thrust_hor_plus.mat", "static_thrust_hor_minus.mat",
)


@dataclass(frozen=True)
class TrasCalibration:
    """Everything :func:`calibrate_tras` found on the TRAS logs.

    ``pitch`` is the paper's model fitted to the whole free response and ``pitch_report`` its
    residual diagnostics; ``decay`` the free-decay analysis of the data and ``model_decay`` the
    same analysis of each model's prediction (baseline, and the best candidate if compared);
    ``candidates`` the held-out comparison, ``best`` the best supported candidate
    (:func:`supported_candidates`, None if none) and ``best_report`` its residual diagnostics
    over the whole segment.
    """

    pitch: PitchFit
    pitch_report: ChannelDiagnostics
    decay: DecayAnalysis
    model_decay: dict[str, DecayAnalysis]
    candidates: tuple[CandidateResult, ...]
    best: CandidateResult | None
    best_report: ChannelDiagnostics | None
    verdict: str
    rotors: dict[str, RotorStepFit]
    rotors_fixed_friction: dict[str, RotorStepFit]
    rotor_reports: dict[str, ChannelDiagnostics]
    thrust: dict[str, StaticThrustFit]

    def summary(self) -> str:
        parts = [self.pitch.summary(), self.pitch_report.summary(), "data: " + self.decay.summary()]
        parts += [f"model {k}: {d.summary()}" for k, d in self.model_decay.items()]
        if self.candidates:
            rows = ["pitch candidates (fit on the first part, free-run RMSE on the held-out rest):"]
            rows += [f"  {c.candidate.label:<36} k={c.n_params}  train {math.degrees(c.rmse_train):.4f} deg"
                     f"  held-out {math.degrees(c.rmse_holdout):.4f} deg ({-100 * c.gain_vs_baseline:+.0f} %)"
                     for c in self.candidates]
            parts += ["\n".join(rows), self.verdict]
        if self.best is not None and self.best_report is not None:
            parts += [self.best.pitch.summary(), self.best_report.summary()]
        for name in self.rotors:
            parts += [self.rotors[name].summary(), self.rotors_fixed_friction[name].summary(),
                      self.rotor_reports[name].summary()]
        parts += [t.summary() for t in self.thrust.values()]
        return "\n\n".join(parts)


def calibrate_tras(
    directory: str | Path,
    *,
    compare: bool = True,
    train_fraction: float = 0.6,
    candidates: Sequence[Candidate] = DEFAULT_PITCH_CANDIDATES,
) -> TrasCalibration:
    """Run the subsystem fits and the pitch diagnosis on the shared Inteco TRAS logs.

    ``directory`` holds the files of ``shared/data/tras`` (:data:`TRAS_FILES`).  Rotors: the
    paper's ``(I, f_v)`` plus the unknown PWM drive gain ``k_u``, and a second fit with ``f_v``
    at the paper's value (one step cannot separate friction from gain).  ``compare=False``
    skips the candidate comparison (the slow part).
    """
    folder = Path(directory)
    missing = [f for f in TRAS_FILES if not (folder / f).is_file()]
    if missing:
        raise CalibrationError(f"{folder} lacks the TRAS logs {missing}; point it at shared/data/tras")
    presets = tras_presets()
    pitch_log = load_log(folder / "pitch_free_response.mat", presets["pitch_free_response.mat"])
    exp = pitch_experiment(pitch_log)
    pitch = fit_pitch_free_response(exp)
    inertia = pitch.I_psi_fixed
    decay = free_decay_analysis(exp.time, exp.measured, inertia)
    model_decay = {"paper": free_decay_analysis(exp.time, pitch.prediction, inertia)}
    results = compare_pitch_models(exp, candidates, train_fraction) if compare else ()
    supported = supported_candidates(results) if results else ()
    best = supported[0] if supported else None
    best_report = pitch_report(best.pitch) if best is not None else None
    if best is not None:
        model_decay[best.candidate.label] = free_decay_analysis(exp.time, best.pitch.prediction, inertia)
    rotors, fixed, reports = {}, {}, {}
    for rotor, file in (("main", "main_rotor_step.mat"), ("tail", "tail_rotor_step.mat")):
        log = load_log(folder / file, presets[file])
        r = rotor_names(rotor)
        rotors[rotor] = fit_rotor_step(log, rotor)
        fixed[rotor] = fit_rotor_step(log, rotor, names=(r.inertia, r.gain))
        reports[rotor] = rotor_report(log, rotors[rotor])
    thrust = {}
    for rotor, tag in (("main", "ver"), ("tail", "hor")):
        plus = load_static_thrust(folder / f"static_thrust_{tag}_plus.mat")
        minus = load_static_thrust(folder / f"static_thrust_{tag}_minus.mat")
        thrust[rotor] = fit_static_thrust(plus, minus, rotor)
    return TrasCalibration(
        pitch=pitch, pitch_report=pitch_report(pitch), decay=decay, model_decay=model_decay,
        candidates=results, best=best, best_report=best_report,
        verdict=pitch_verdict(results) if results else "", rotors=rotors,
        rotors_fixed_friction=fixed, rotor_reports=reports, thrust=thrust,
    )
