"""``trms diagnose LOG --out DIR``: replay a rig log, calibrate, diagnose the residual, discover the
missing effect, refit, and write the augmented FMU with a before/after report.

Stages (timed separately, see :class:`StageTimes`):

1. **load** the log (:mod:`trms.data.logs`): any problem is one clear line, nothing is written;
2. **replay** on the measured inputs from the measured initial state (unmeasured initial states
   fitted over the first seconds, :mod:`trms.identify.replay`);
3. **discovery** of missing effects (:mod:`trms.identify.discovery`): the nominal parameters of the free
   subsystems are refitted on the fitted part first (paper §3.5, output error: the baseline),
   then candidates are tried; its last step is
4. **refit** of the nominal parameters together with the accepted effects;
5. **diagnostics** of the baseline and augmented residuals per channel (:mod:`trms.identify.diagnostics`);
6. **report**: ``report.json``, ``report.md`` and ``report.html`` with PNG plots, and ``trms_augmented.fmu`` whose
   start values carry the fitted parameters. The FMU is replayed through fmpy on the log and its
   metrics are checked against the reported "after" numbers before anything is published.
"""

from __future__ import annotations

import logging
import math
import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from trms.data.logs import ExperimentConfig, Log, find_sidecar, load_log, resolve_config
from trms.errors import TrmsError
from trms.identify import discovery
from trms.identify.diagnostics import ChannelDiagnostics
from trms.identify.discovery import Discovery, discover
from trms.identify.discovery.candidates import log_setting
from trms.identify.discovery.nominal import pool as nominal_candidates
from trms.identify.replay import Replay, lock_parameters, make_replay
from trms.identify.tras.experiments import free_response_start, is_pwm
from trms.markup import visible
from trms.model.description import Values
from trms.model.rigs import DEFAULT_RIG, ResolvedParameters, resolve_inputs
from trms.outputs import atomic_folder, check_folder
from trms.pipeline import html_report
from trms.pipeline.document import content
from trms.pipeline.effect_curves import EffectCurve, effect_curve
from trms.pipeline.figures import LogView, drawing, start_figures, write_figures
from trms.pipeline.report import markdown, metrics, table, write_json
from trms.progress import ProgressEvent, Reporter, Stage, silent
from trms.runtime import fmu
from trms.runtime.augment import write_augmented_fmu

log = logging.getLogger(__name__)

#: The fmpy replay of the augmented FMU must reproduce the reported metrics: it runs the same
#: compiled code on the same grid, so only the order of operations in the metric can differ.
FMU_CHECK_RTOL = 1e-9
AUTOCORRELATION_LAGS = 200


class DiagnoseError(TrmsError, RuntimeError):
    """The pipeline could not complete (e.g. the augmented FMU does not reproduce the numbers)."""


@dataclass
class StageTimes:
    load: float = 0.0
    replay: float = 0.0
    diagnostics: float = 0.0
    discovery: float = 0.0
    refit: float = 0.0
    report: float = 0.0

    def total(self) -> float:
        return sum(asdict(self).values())


@dataclass
class DiagnoseResult:
    """What a diagnosis found.

    Attributes
    ----------
    out : Path or None
        The report folder, or None when no files were asked for.
    verdict : str
        ``effect_found``, ``no_significant_effect`` or ``unexplained_residual`` (docs/discovery.md).
    table : str
        The before/after metrics table as printed.
    summary : dict
        Everything report.json holds (the same dict, whether or not it was written).
    times : StageTimes
        Seconds spent in each stage.
    """

    out: Path | None
    verdict: str
    table: str
    summary: dict[str, object]
    times: StageTimes = field(default_factory=StageTimes)

    @property
    def effects(self) -> list[dict[str, object]]:
        """The accepted effects, best first: name, parameters and evidence."""
        return list(self.summary["effects"])  # type: ignore[call-overload]

    @property
    def metrics(self) -> dict[str, object]:
        """RMSE and fit % per segment and channel, before (baseline) and after (augmented)."""
        return {"baseline": self.summary["baseline"], "augmented": self.summary["augmented"]}

    @property
    def parameters(self) -> dict[str, float]:
        """Every parameter of the augmented model (the start values of its FMU)."""
        return dict(self.summary["parameters"])  # type: ignore[call-overload]


def nominal_pool(replay: Replay) -> tuple[str, ...]:
    """The nominal parameters the baseline may refit: those of
    :data:`trms.identify.discovery.nominal.PRIORS` the log can act on, of which discovery refits
    the ones the log determines (:func:`trms.identify.discovery.nominal.select_nominal`). A rotor
    driven by a PWM duty also offers its drive gain k_u: a duty is not the paper's control signal."""
    setting = log_setting(replay)
    pwm = [f"k_u{r}" for r in ("m", "t") if f"omega_{r}" in replay.channels and is_pwm(replay.log, f"u_{r}")]
    return nominal_candidates(replay, setting, pwm)


def _channel_diagnostics(reports: Sequence[ChannelDiagnostics]) -> dict[str, dict[str, object]]:
    """report.json's view of the held-out diagnostics the verdict was decided on."""
    return {rep.name: {"rmse": rep.metrics.rmse, "fit_percent": rep.metrics.fit_percent,
                       "white": rep.whiteness.passed, "ljung_box_p": rep.whiteness.p_value,
                       "whiteness_null": rep.whiteness.null,
                       "consistent_with_noise": bool(verdict), "reasons": list(verdict.reasons)}
            for rep, verdict in zip(reports, discovery.noise_verdicts(reports))}


def _check_fmu(fmu_path: Path, replay: Replay, reported: Mapping[str, object]) -> float:
    """Replay the augmented FMU through fmpy with its own start values; largest relative
    deviation from the reported metrics."""
    t0 = replay.t[0]
    result = fmu.simulate(replay.t - t0, replay.u, {}, fmu=fmu_path, outputs=replay.channels)
    predicted = np.column_stack([result[c] for c in replay.channels])
    again = metrics(replay.measured, predicted, replay.channels, replay.split.holdout, replay.sigma)
    worst = 0.0
    for segment, per_channel in again.items():
        for name, vals in per_channel.items():
            for key, value in vals.items():
                ref = reported[segment][name][key]  # type: ignore[index]
                if not (math.isfinite(value) and math.isfinite(ref)):  # fit % of a flat channel
                    continue
                worst = max(worst, abs(value - ref) / max(abs(ref), 1e-300))
    return worst


def _views(a: Analysis) -> list[LogView]:
    r = a.replay
    return [LogView(visible(os.path.basename(r.log.source)), r.t, r.channels, r.measured, a.before, a.after, r.u,
                    r.split.boundary)]


def _curves(a: Analysis) -> list[EffectCurve]:
    r = a.replay
    measured = {c: r.log.channels[c] for c in r.channels}
    values = r.values(a.discovery.values)
    return [effect_curve(e.name, visible(os.path.basename(r.log.source)), r.t, r.u, measured, values)
            for e in a.discovery.effects]


def _trim_to_release(lg: Log) -> Log:
    """A free response (rotors off) starts where the beam is let go; the part held by hand
    before it is no free motion and is cut off, with a note."""
    if not lg.config.rotors_off or "psi" not in lg.channels or lg.config.locked == "pitch":
        return lg
    start = free_response_start(lg.time, lg.channels["psi"])
    if start == 0:
        return lg
    trimmed = Log(lg.time[start:], {k: v[start:] for k, v in lg.channels.items()}, lg.source,
                  [*lg.notes, f"free response: samples before t = {lg.time[start]:.3f} s (beam held) dropped"],
                  lg.config)
    return trimmed


#: Logs sampled faster than this are thinned to it before the replay: the beam's dynamics lie
#: below a few Hz, and every output-error simulation costs at least one solver step per sample.
MAX_RATE = 200.0  # Hz
#: The channels the replay holds between samples (the commands).
INPUTS = ("u_m", "u_t")


def decimation_factor(dt: float) -> int:
    """Samples per replay interval: the sample rate, rounded to a millionth, over MAX_RATE.  The
    rounding keeps a float sample time (dt = 0.0010000000000000002) from giving 4 on one log and
    5 on the next."""
    rate = round(1.0 / dt, 6)
    return max(1, int(math.floor(rate / MAX_RATE)))


def stops_reached(lg: Log, resolved: ResolvedParameters) -> ResolvedParameters:
    """``resolved`` with the rig's stops on for each free axis whose log reaches them
    (:meth:`trms.model.rigs.ResolvedParameters.with_stops_reached`), with the log's notes."""
    locks = lock_parameters(lg.config.locked)
    extremes = {axis: (float(np.min(lg.channels[axis])), float(np.max(lg.channels[axis])))
                for axis in ("psi", "phi") if axis in lg.channels and not locks[f"lock_{axis}"]}
    resolved, notes = resolved.with_stops_reached(extremes)
    lg.notes.extend(notes)
    return resolved


def decimate(lg: Log) -> Log:
    """Every k-th sample of the outputs, with each input averaged over the k samples it is held
    for until the next kept sample.

    The replay holds input j over [t_j, t_j+1) (zero-order hold, as an FMI master does), so the
    input mean over exactly that interval keeps its integral, and the kept output samples stay
    where they were measured.  Block means of the outputs were tried and rejected: placing a
    block's mean input at the block's mean time delays every command by (k-1)/2 samples (2 ms at
    1 kHz), which on a clean 1 kHz PRBS log left a held-out pitch residual 22 x the noise, and the
    mean of quantised encoder samples is no longer on the encoder's lattice, so its noise level
    reads 16 % low.  Thinning keeps the measured noise and its estimate exact; the price is the
    sqrt(k) averaging gain, which the note states."""
    k = decimation_factor(lg.dt)
    if k < 2:
        return lg
    n = (len(lg) - 1) // k * k + 1  # the last kept sample is a measured one
    kept = slice(0, n, k)

    def held_mean(u: np.ndarray) -> np.ndarray:
        means = u[: n - 1].reshape(-1, k).mean(axis=1)
        return np.append(means, u[n - 1])

    channels = {c: held_mean(v) if c in INPUTS else v[kept] for c, v in lg.channels.items()}
    note = (f"sampled at {1.0 / lg.dt:.0f} Hz: every {k}th sample kept for the replay "
            f"({1.0 / (k * lg.dt):.0f} Hz); each command averaged over the {k} samples it is held for")
    return Log(lg.time[kept], channels, lg.source, [*lg.notes, note], lg.config)


def _fmu_note(disc: Discovery) -> str:
    """What the augmented FMU's description says of the diagnosis: its verdict, and that other
    explanations fit the log as well when there are."""
    note = f"Augmented by trms diagnose ({disc.verdict})."
    if len(disc.alternatives) > 1:
        others = "; ".join(" + ".join(a.names) for a in disc.alternatives[1:])
        note += (f" It carries {' + '.join(disc.alternatives[0].names)}; alternatives that explain the log "
                 f"as well exist: {others} (see report.json).")
    return note


def _summary(lg: Log, replay: Replay, disc: Discovery, nominal: tuple[str, ...],
             base_m: Mapping[str, object], aug_m: Mapping[str, object], diag: Mapping[str, object],
             fmu_path: Path | None, times: StageTimes, resolved: ResolvedParameters) -> dict[str, object]:
    d = disc.to_dict()
    return {
        "log": visible(lg.source),  # undecodable bytes of a file name as escapes: JSON is Unicode
        "rig": resolved.provenance(),
        "verdict": disc.verdict,
        "statement": d["statement"],
        "decision": d["decision"],
        "effects": d["effects"],
        "alternatives": d["alternatives"],
        "alternatives_note": d["alternatives_note"],
        "candidates": d["candidates"],
        "signature": disc.signature,
        "baseline": base_m,
        "augmented": aug_m,
        "split": replay.split.to_dict(replay.t),
        "fmu": None if fmu_path is None else str(fmu_path),
        "channels": list(replay.channels),
        "noise_sigma": dict(zip(replay.channels, map(float, replay.sigma))),
        "nominal": {"refitted": list(nominal),
                    "baseline": {n: replay.values(disc.baseline)[n] for n in nominal},
                    "augmented": {n: replay.values(disc.values)[n] for n in nominal},
                    "choice": d["nominal_choice"]},
        "refit": disc.refit,
        "diagnostics": diag,
        "parameters": {k: v for k, v in replay.values(disc.values).items() if not isinstance(v, bool)},
        "notes": [*lg.notes, *disc.notes, *(f"caution: {c}" for c in disc.cautions)],
        "cautions": [c.to_dict() for c in disc.cautions],
        "stage_seconds": asdict(times),
    }


class _StageClock:
    """Splits the discovery call's time into candidate search and the final joint refit, by the
    stage of the events discovery reports."""

    def __init__(self, emit: Reporter) -> None:
        self.emit = emit
        self.start = time.perf_counter()
        self.refit_start: float | None = None

    def __call__(self, event: ProgressEvent) -> None:
        if event.stage is Stage.REFIT and self.refit_start is None:
            self.refit_start = time.perf_counter()
        self.emit(event)

    def split(self, times: StageTimes) -> None:
        end = time.perf_counter()
        mark = self.refit_start or end
        times.discovery, times.refit = mark - self.start, end - mark


@dataclass
class Analysis:
    """Everything a diagnosis computes before anything is written."""

    log: Log
    replay: Replay
    discovery: Discovery
    nominal: tuple[str, ...]
    before: np.ndarray
    after: np.ndarray
    diagnostics: dict[str, object]
    baseline_metrics: dict[str, object]
    augmented_metrics: dict[str, object]
    #: The nominal values the replay started from and the source of each (trms.model.rigs).
    resolved: ResolvedParameters

    def summary(self, fmu_path: Path | None, times: StageTimes) -> dict[str, object]:
        return _summary(self.log, self.replay, self.discovery, self.nominal, self.baseline_metrics,
                        self.augmented_metrics, self.diagnostics, fmu_path, times, self.resolved)

    def table(self) -> str:
        return table(self.baseline_metrics, self.augmented_metrics)  # type: ignore[arg-type]


def run(lg: Log, out: Path | None = None, *, fit_fraction: float = 0.6, max_effects: int = 3,
        progress: Reporter | None = None, times: StageTimes | None = None,
        force: bool = False, inputs: Sequence[Path] = (), published_as: Path | None = None,
        rig: str = DEFAULT_RIG, parameters: Values | None = None, params_file: Path | None = None,
        jobs: int = 1) -> DiagnoseResult:
    """The whole loop on a loaded log. With ``out``, the report folder is written atomically
    (:func:`trms.outputs.atomic_folder`: an existing ``out`` is replaced only if trms wrote it,
    or with ``force``; ``inputs`` are never replaced or contained); without, nothing is written.
    ``published_as`` is where the folder will end up when the caller moves it (``diagnose-many``):
    report.json names the FMU there (default: ``out``). The nominal model is the ``rig``
    profile's, with the parameter file ``params_file`` and then ``parameters`` on top
    (:func:`trms.model.rigs.resolve_inputs`). Discovery fits a round's candidates on ``jobs``
    processes (the same result for every ``jobs``)."""
    times = times or StageTimes()
    emit = progress or silent
    resolved = resolve_inputs(rig, params_file, parameters)
    if out is None:
        analysis = analyse(lg, fit_fraction, max_effects, emit, times, resolved, jobs)
        return DiagnoseResult(None, analysis.discovery.verdict, analysis.table(), analysis.summary(None, times), times)
    protected = [*inputs, lg.source, *([params_file] if params_file else [])]
    with atomic_folder(out, inputs=protected, force=force) as tmp:
        analysis = analyse(lg, fit_fraction, max_effects, emit, times, resolved, jobs)
        return _write(analysis, published_as or out, tmp, emit, times, jobs)


def analyse(lg: Log, fit_fraction: float, max_effects: int, emit: Reporter, times: StageTimes,
            resolved: ResolvedParameters | None = None, jobs: int = 1) -> Analysis:
    """Everything but the files; the nominal model is ``resolved`` (default: the paper's rig);
    discovery on ``jobs`` processes."""
    resolved = resolved or resolve_inputs()
    clock = time.perf_counter()
    lg = decimate(_trim_to_release(lg))
    resolved = stops_reached(lg, resolved)
    replay = make_replay(lg, parameters=resolved.overrides, fit_fraction=fit_fraction)
    pool = nominal_pool(replay)
    times.replay = time.perf_counter() - clock

    clock_stages = _StageClock(emit)
    disc = discover(replay, pool=pool, max_effects=max_effects, progress=clock_stages, jobs=jobs)
    clock_stages.split(times)
    nominal_names = tuple(disc.nominal_choice.get("chosen", ()))  # type: ignore[arg-type]

    clock = time.perf_counter()
    emit(ProgressEvent(Stage.DIAGNOSTICS, "diagnostics of the baseline and augmented residuals"))
    before = replay.simulate(disc.baseline)
    after = replay.simulate(disc.values)
    diag = {part: _channel_diagnostics(disc.reports[part]) for part in ("baseline", "augmented")}
    base_m = metrics(replay.measured, before, replay.channels, replay.split.holdout, replay.sigma)
    aug_m = metrics(replay.measured, after, replay.channels, replay.split.holdout, replay.sigma)
    times.diagnostics = time.perf_counter() - clock
    return Analysis(lg, replay, disc, nominal_names, before, after, diag, base_m, aug_m,  # type: ignore[arg-type]
                    resolved)


def augmented_fmu(a: Analysis, tmp: Path) -> tuple[Path, float]:
    """The augmented FMU in ``tmp``, and its fmpy replay's largest relative deviation from the
    reported metrics (raises when above FMU_CHECK_RTOL)."""
    replay = a.replay
    fmu_path = write_augmented_fmu(replay.values(a.discovery.values), a.log.source, tmp / "trms_augmented.fmu",
                                   note=_fmu_note(a.discovery))
    deviation = _check_fmu(fmu_path, replay, a.augmented_metrics)
    if deviation > FMU_CHECK_RTOL:
        raise DiagnoseError(f"the augmented FMU replayed through fmpy deviates by {deviation:.3g} (relative) "
                            "from the reported metrics")
    return fmu_path, deviation


def documents(a: Analysis, out: Path, tmp: Path, deviation: float, times: StageTimes,
              clock: float, figures: list[dict[str, str]] | None = None) -> dict[str, object]:
    """report.md, report.html and report.json in ``tmp`` (``out`` is the folder's final name), with
    the ``figures`` already drawn there (None: drawn now); the report stage's time, measured from
    ``clock``, covers all of them but the JSON dump."""
    if figures is None:
        figures = write_figures(tmp, _views(a), _curves(a), AUTOCORRELATION_LAGS)
    summary = a.summary(Path(os.path.abspath(out)) / "trms_augmented.fmu", times)
    summary["fmu_check"] = {"max_relative_deviation": deviation, "tolerance": FMU_CHECK_RTOL}
    page = content(summary, figures)
    (tmp / "report.md").write_text(markdown(page), encoding="utf-8")
    (tmp / "report.html").write_text(html_report.render(page, tmp), encoding="utf-8")
    times.report = time.perf_counter() - clock
    summary["stage_seconds"] = asdict(times)
    write_json(tmp / "report.json", summary)
    return summary


def _write(a: Analysis, out: Path, tmp: Path, emit: Reporter, times: StageTimes, jobs: int = 1) -> DiagnoseResult:
    """The report stage: the plots (on ``jobs`` processes, beside the rest), the augmented FMU
    (checked against the metrics), JSON, Markdown, HTML."""
    clock = time.perf_counter()
    emit(ProgressEvent(Stage.REPORT, "writing the report and the augmented FMU"))
    with drawing(jobs) as pool:
        drawn = start_figures(tmp, _views(a), _curves(a), AUTOCORRELATION_LAGS, pool)
        _, deviation = augmented_fmu(a, tmp)
        figures = drawn()
    summary = documents(a, out, tmp, deviation, times, clock, figures)
    return DiagnoseResult(out, a.discovery.verdict, a.table(), summary, times)


def diagnose(path: Path, out: Path | None = None, config: ExperimentConfig | Mapping[str, object] | None = None,
             sidecar: Path | None = None, force: bool = False, protect: Sequence[Path] = (),
             **kw: object) -> DiagnoseResult:
    """Load ``path`` (CSV or .mat) and run :func:`run`; a bad log, rig, parameter file or ``out``
    raises (LogError, RigError, OutputError) before any work is done or anything is written.
    ``out`` never replaces or contains an input: the log, its sidecar (given, or found beside it),
    the files it merges, the parameter file and the files in ``protect`` (e.g. the sidecar a
    caller already read into ``config``)."""
    found = find_sidecar(path) if sidecar is None and path.is_file() else None
    params_file = kw.get("params_file")
    # a bad rig or parameter file is refused before anything is loaded or written
    profile = resolve_inputs(kw.get("rig", DEFAULT_RIG), params_file, kw.get("parameters")).rig  # type: ignore[arg-type]
    notes: list[str] = []
    # a rig whose yaw turns freely (no cable) admits yaw beyond one turn whatever the sidecar says
    overlay = {"multi_turn_yaw": True} if profile.multi_turn_yaw else None
    resolved_config = resolve_config(path, sidecar, config, overlay=overlay, notes=notes)
    merged = [Path(part.path) for part in resolved_config.files]
    inputs = [p for p in (path, sidecar, found, params_file, *protect, *merged) if isinstance(p, Path)]
    if out is not None:
        check_folder(out, inputs=inputs, force=force)
    times = StageTimes()
    clock = time.perf_counter()
    lg = load_log(path, config=resolved_config)
    lg.notes[:0] = notes
    times.load = time.perf_counter() - clock
    return run(lg, out, times=times, force=force, inputs=inputs, **kw)  # type: ignore[arg-type]
