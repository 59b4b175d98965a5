"""``trms diagnose LOG LOG ... --out DIR``: several logs of one rig in one diagnosis.

Each log is loaded with its own sidecar (its locked axes, rotors off, encoder offsets, column
map) and diagnosed on its own as ``trms diagnose LOG`` does (:func:`trms.pipeline.diagnose.analyse`:
its own replay, split, noise sigmas, initial states and discovery). The joint stage
(:mod:`trms.identify.joint_choice`) then fits every effect set a log proposed, and the nominal
model, on all the logs together: the physical parameters (the nominal ones any log refitted and
the set's effect parameters) are shared, each log keeps its initial states; the verdict comes
from the logs' held-out segments pooled.

``DIR`` receives ``report.json`` and ``report.md`` of the joint diagnosis, the plots of every log
under the joint fits (one column per log), and ``logs/NAME/``: each log's own report folder, as
``trms diagnose LOG`` writes it. Everything is written atomically (:func:`trms.outputs.atomic_folder`).
"""

from __future__ import annotations

import logging
import math
import os
import time
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path

from trms.data.logs import ExperimentConfig, Log, find_sidecar, load_log, resolve_config
from trms.errors import TrmsError
from trms.identify.discovery.candidates import log_setting, nuisance_names
from trms.identify.discovery.results import CandidateScore, Discovery
from trms.identify.joint import base_name
from trms.identify.joint_choice import Agreement, JointChoice, Proposal, SetFit, agreement, choose
from trms.markup import display, visible
from trms.model import effects
from trms.model.rigs import DEFAULT_RIG, ResolvedParameters, resolve_inputs
from trms.outputs import atomic_folder, check_folder
from trms.pipeline.diagnose import Analysis, DiagnoseResult, StageTimes, analyse, augmented_fmu, documents
from trms.pipeline.figures import LogView, write_figures
from trms.pipeline.html_report import render_joint
from trms.pipeline.many import report_names
from trms.pipeline.report import metrics, table, write_json
from trms.progress import ProgressEvent, Reporter, Stage, silent

log = logging.getLogger(__name__)

LOGS_FOLDER = "logs"
AUTOCORRELATION_LAGS = 200


class MultiLogError(TrmsError, ValueError):
    """Bad arguments of a diagnosis over several logs (the same log twice, an option that describes one experiment)."""


def check_distinct(paths: Sequence[Path]) -> None:
    """Refuse a log given twice (under any name: the real paths are compared)."""
    seen: dict[str, Path] = {}
    for p in paths:
        key = os.path.realpath(p)
        if key in seen:
            raise MultiLogError(f"{display(p)}: the same log is given twice (also as {display(seen[key])})")
        seen[key] = p


def _config_inputs(path: Path, overlay: dict[str, object] | None,
                   notes: list[str]) -> tuple[ExperimentConfig, list[Path]]:
    found = find_sidecar(path) if path.is_file() else None
    cfg = resolve_config(path, None, None, overlay=overlay, notes=notes)
    merged = [Path(part.path) for part in cfg.files]
    return cfg, [p for p in (path, found, *merged) if isinstance(p, Path)]


#: A catalog candidate that no log accepted is fitted jointly as well when a log's held-out segment
#: saw it gain at least WEAK_Z standard errors of the held-out MSE (below discovery's ACCEPT_Z of 3):
#: on several logs of one effect those gains add up (n logs at z each pool to about z sqrt(n)),
#: so a set no single log can accept is still tried. At most WEAK_PER_LOG per log, the largest z,
#: and those within WEAK_TIE of the last one taken: a z has a sampling spread of about one, so the
#: log cannot order them (three 8 s TRAS tail steps with a tail rotor Coulomb friction: on one log
#: the saturation, the dead zone and the friction at z = 13.33, 13.27 and 12.93; the friction,
#: the truth, was left out, and the dead zone was named jointly).
WEAK_Z = 1.0
WEAK_PER_LOG = 2
WEAK_TIE = 1.0
#: The generic term that no log accepted is fitted jointly as well when a log's fit segment
#: supports it by a BIC lower by at least WEAK_BIC ("very strong" on Kass and Raftery's scale),
#: whatever its held-out segment said: its bases are chosen on the fit segment, and on a short
#: log the held-out segment is an extrapolation the fit segment never saw (three 8 s TRAS tail
#: steps with a once-per-turn yaw torque: each log's generic fit had BIC -52 to -102 and a
#: held-out loss, a third of a turn in its fit segment; jointly, over both directions, it is
#: named on each of three seeds where none was without it). The catalog candidates keep the
#: held-out rule alone; the joint choice prefers a catalog set the generic one does not clearly
#: beat (:func:`trms.identify.joint_choice.choose`), as discovery does.
WEAK_BIC = 10.0


def weak_candidates(d: Discovery) -> list[CandidateScore]:
    """The catalog candidates of one log's discovery that gained on its held-out segment by at least
    WEAK_Z standard errors without being accepted, largest z first (WEAK_PER_LOG, and those tied
    with the last of them within WEAK_TIE), and the generic term where the fit segment supported
    it (WEAK_BIC) without its being accepted."""
    def z(c: CandidateScore) -> float:
        return float(c.scores.get("holdout_z", math.nan))

    weak = [c for c in d.candidates if not c.accepted and c.name in effects.CATALOG
            and effects.CATALOG[c.name].kind != effects.GENERIC and z(c) >= WEAK_Z
            and float(c.scores.get("holdout_improvement", 0.0)) > 0.0]
    generic = [c for c in d.candidates if not c.accepted and c.name in effects.CATALOG
               and effects.CATALOG[c.name].kind == effects.GENERIC and c.parameters
               and float(c.scores.get("bic_delta", 0.0)) <= -WEAK_BIC]
    weak.sort(key=z, reverse=True)
    cut = z(weak[min(WEAK_PER_LOG, len(weak)) - 1]) - WEAK_TIE if weak else math.inf
    return [c for c in weak if z(c) >= cut] + generic[:1]


def proposal(analyses: Sequence[Analysis], notes: list[str]) -> Proposal:
    """The nominal parameters the logs refitted, their initial states and the effect sets their
    diagnoses proposed (a generic term as the terms the logs chose, :func:`trms.identify.joint.
    generic_params`), with the candidates a log saw gain without accepting them
    (:func:`weak_candidates`)."""
    nominal: dict[str, float] = {}
    sets: list[tuple[str, ...]] = []
    values: dict[str, float] = {}
    for a in analyses:
        d = a.discovery
        for n in a.nominal:
            nominal.setdefault(n, float(a.replay.values(d.baseline)[n]))
        proposed = [tuple(alt.names) for alt in d.alternatives]
        if not proposed and d.effects:
            proposed = [tuple(e.name for e in d.effects)]
        for c in weak_candidates(d):
            if (c.name,) not in proposed and (c.name,) not in sets:
                seen = (f"its fit segment's BIC fall by {-c.scores['bic_delta']:.3g}"
                        if effects.CATALOG[c.name].kind == effects.GENERIC else
                        f"it gain {c.scores['holdout_z']:.2g} standard errors of its held-out MSE")
                notes.append(f"{c.name} is fitted jointly as well: {visible(a.log.source)} saw {seen} without "
                             f"accepting it ({c.summary or c.reason})")
                proposed.append((c.name,))
                for n, v in c.parameters.items():
                    values.setdefault(n, float(v))
        for names in proposed:
            if names not in sets:
                sets.append(names)
        for alt in d.alternatives:
            for n, v in alt.parameters.items():
                values.setdefault(n, float(v))
        for e in d.effects:
            for n, v in e.parameters.items():
                values.setdefault(n, float(v))
    starts = tuple(a.replay.values(a.discovery.values) for a in analyses)
    return Proposal(nominal, starts, tuple(sets), values)


def _log_entry(a: Analysis, k: int, name: str, choice: JointChoice, agree: Agreement) -> dict[str, object]:
    r = a.replay
    assert choice.baseline.fit is not None and choice.chosen.fit is not None
    before, after = choice.baseline.fit.predictions[k], choice.chosen.fit.predictions[k]
    values = choice.chosen.fit.values[k]
    return {
        "log": visible(a.log.source),
        "report": f"{LOGS_FOLDER}/{name}/report.json",
        "own_verdict": a.discovery.verdict,
        "own_effects": [e.name for e in a.discovery.effects],
        "config": {"locked": a.log.config.locked, "rotors_off": a.log.config.rotors_off},
        "channels": list(r.channels),
        "noise_sigma": dict(zip(r.channels, map(float, r.sigma))),
        "split": r.split.to_dict(r.t),
        "initial_state": {n: float(values[n]) for n in nuisance_names(log_setting(r))},
        "baseline": metrics(r.measured, before, r.channels, r.split.holdout, r.sigma),
        "augmented": metrics(r.measured, after, r.channels, r.split.holdout, r.sigma),
        "joint": choice.chosen.scores[k].to_dict(),
        "alone_with_the_joint_set": agree.to_dict(),
    }


def _effects(chosen: SetFit) -> list[dict[str, object]]:
    assert chosen.fit is not None
    values, se = chosen.fit.shared_values(), chosen.fit.standard_errors()
    out = []
    for name in chosen.names:
        own = [n for n in values if base_name(n) in {q.name for q in effects.CATALOG[name].parameters}]
        out.append({"name": name, "parameters": {n: values[n] for n in own},
                    "standard_errors": {n: se[n] for n in own}})
    return out


def statement(choice: JointChoice, names: Sequence[str], agree: Sequence[Agreement]) -> str:
    named = " + ".join(choice.chosen.names) or "no effect"
    text = (f"{choice.verdict}: over {len(names)} logs fitted jointly, {named}; pooled held-out residual "
            f"{choice.chosen.pooled:.3g} x noise (nominal model {choice.baseline.pooled:.3g} x noise)")
    if choice.rivals:
        text += "; as good: " + "; ".join(" + ".join(f.names) for f in choice.rivals)
    text += "."
    against = [f"{visible(n)} ({g.separate:.3g} x noise alone against {g.joint:.3g} jointly, "
               f"{100 * g.gain:.0f} % lower, {g.z:.1f} standard errors)" for n, g in zip(names, agree) if g.disagrees]
    if against:
        text += (" The logs disagree: the pooled fit is worse than the separate fits of the same set for "
                 + "; ".join(against) + ". No one set of shared values describes them all (different rigs, or "
                 "a rig changed between runs?): the joint values are a compromise, not a rig's.")
    return text


def summary(analyses: Sequence[Analysis], names: Sequence[str], choice: JointChoice, agree: Sequence[Agreement],
            notes: Sequence[str], resolved: ResolvedParameters, seconds: dict[str, object]) -> dict[str, object]:
    chosen = choice.chosen
    assert chosen.fit is not None
    return {
        "logs": [_log_entry(a, k, n, choice, g) for k, (a, n, g) in enumerate(zip(analyses, names, agree))],
        "rig": resolved.provenance(),
        "verdict": choice.verdict,
        "statement": statement(choice, names, agree),
        "effects": _effects(chosen) if chosen.names else [],
        "alternatives": [f.to_dict() for f in (chosen, *choice.rivals)] if choice.rivals else [],
        "joint": {"sets": [f.to_dict() for f in choice.fits],
                  "pooled_holdout_noise_ratio": {"baseline": choice.baseline.pooled, "augmented": chosen.pooled},
                  "holdout_improvement": choice.gain, "holdout_z": choice.z,
                  "logs_agree": not any(g.disagrees for g in agree)},
        "shared": list(chosen.fit.shared),
        "parameters": chosen.fit.shared_values(),
        "standard_errors": chosen.fit.standard_errors(),
        "notes": list(notes),
        "stage_seconds": seconds,
    }


def _tables(analyses: Sequence[Analysis], summ: dict[str, object]) -> str:
    parts = []
    for a, entry in zip(analyses, summ["logs"]):  # type: ignore[call-overload]
        parts.append(f"{visible(os.path.basename(a.log.source))} (joint fits):\n"
                     + table(entry["baseline"], entry["augmented"]))
    return "\n\n".join(parts)


def _markdown(summ: dict[str, object], tables: str, figures: Sequence[dict[str, str]]) -> str:
    lines = [f"# Joint diagnosis of {len(summ['logs'])} logs", "", str(summ["statement"]), "",  # type: ignore[arg-type]
             "| effect set | pooled held-out (x noise) |", "|---|---|"]
    lines += [f"| {' + '.join(s['names']) or 'nominal model'} | {s['pooled_holdout_noise_ratio']:.4g} |"
              for s in summ["joint"]["sets"]]  # type: ignore[index]
    lines += ["", "| shared parameter | value | standard error |", "|---|---|---|"]
    lines += [f"| {n} | {v:.6g} | {summ['standard_errors'][n]:.3g} |"  # type: ignore[index]
              for n, v in summ["parameters"].items()]  # type: ignore[union-attr]
    lines += ["", "```", tables, "```", ""]
    lines += [f"![{f['title']}]({f['file']})" for f in figures]
    return "\n".join(lines) + "\n"


def _views(analyses: Sequence[Analysis], choice: JointChoice) -> list[LogView]:
    assert choice.baseline.fit is not None and choice.chosen.fit is not None
    before, after = choice.baseline.fit.predictions, choice.chosen.fit.predictions
    return [LogView(visible(os.path.basename(a.replay.log.source)), a.replay.t, a.replay.channels, a.replay.measured,
                    before[k], after[k], a.replay.u, a.replay.split.boundary) for k, a in enumerate(analyses)]


def diagnose_logs(paths: Sequence[Path], out: Path, *, force: bool = False, fit_fraction: float = 0.6,
                  max_effects: int = 3, progress: Reporter | None = None, rig: str = DEFAULT_RIG,
                  params_file: Path | None = None, jobs: int = 1) -> DiagnoseResult:
    """Load every log (each with its own sidecar), refuse bad input before any work, diagnose each,
    decide jointly and write ``out`` (module docstring)."""
    emit = progress or silent
    check_distinct(paths)
    resolved = resolve_inputs(rig, params_file, None)
    overlay = {"multi_turn_yaw": True} if resolved.rig.multi_turn_yaw else None
    inputs: list[Path] = [*([params_file] if params_file else [])]
    configs: list[tuple[ExperimentConfig, list[str]]] = []
    for path in paths:
        config_notes: list[str] = []
        cfg, own = _config_inputs(path, overlay, config_notes)
        inputs += own
        configs.append((cfg, config_notes))
    check_folder(out, inputs=inputs, force=force)
    logs: list[Log] = []
    for path, (cfg, config_notes) in zip(paths, configs):
        logs.append(load_log(path, config=cfg))
        logs[-1].notes[:0] = config_notes
    names = report_names(paths)
    with atomic_folder(out, inputs=inputs, force=force) as tmp:
        times = [StageTimes() for _ in logs]
        analyses = [analyse(lg, fit_fraction, max_effects, emit, t, resolved, jobs) for lg, t in zip(logs, times)]
        clock = time.perf_counter()
        emit(ProgressEvent(Stage.REFIT, f"joint fit of the proposed effect sets on {len(logs)} logs"))
        notes: list[str] = []
        proposed = proposal(analyses, notes)
        choice = choose([a.replay for a in analyses], proposed)
        agree = agreement([a.replay for a in analyses], proposed, choice.chosen)
        joint_seconds = time.perf_counter() - clock
        emit(ProgressEvent(Stage.REPORT, "writing the joint report and each log's report"))
        for a, name, t in zip(analyses, names, times):
            sub = tmp / LOGS_FOLDER / name
            sub.mkdir(parents=True)
            started = time.perf_counter()
            _, deviation = augmented_fmu(a, sub)
            documents(a, out / LOGS_FOLDER / name, sub, deviation, t, started)
        seconds: dict[str, object] = {"logs": [asdict(t) for t in times], "joint": joint_seconds}
        summ = summary(analyses, names, choice, agree, notes, resolved, seconds)
        figures = write_figures(tmp, _views(analyses, choice), [], AUTOCORRELATION_LAGS)
        tables = _tables(analyses, summ)
        (tmp / "report.md").write_text(_markdown(summ, tables, figures), encoding="utf-8")
        write_json(tmp / "report.json", summ)
        (tmp / "report.html").write_text(render_joint(summ, tables, figures, tmp), encoding="utf-8")
    total = StageTimes(**{f: sum(getattr(t, f) for t in times) for f in asdict(StageTimes())})
    total.refit += joint_seconds
    return DiagnoseResult(out, choice.verdict, tables, summ, total)
