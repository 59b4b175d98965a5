"""Command line: a thin layer over the library API.

    python -m trms build                 build and validate build/trms.fmu
    python -m trms demo [--out DIR]      the paper's four open-loop tests through fmpy
    python -m trms params --from-geometry  parameters derived from Table 1, eqs. (33)-(44)
    python -m trms diagnose LOG [LOG ...] --out DIR  replay rig logs (several: jointly), find the missing effect
    python -m trms diagnose-many 'GLOB' --out DIR  many logs: a report folder each and a summary table
    python -m trms design REPORT_DIR --out next_run.csv  the next run that separates a report's alternatives
    python -m trms synth OUT.csv [...]   synthetic rig log with ground truth
    python -m trms bench [--quick]       benchmark table, every figure against a baseline run
    python -m trms fuzz [--examples N]   random FMI call sequences against the FMU
    python -m trms sweep [--quick]       detection and false-discovery rates over seeds and noise
    python -m trms calibrate-tras [DIR]  subsystem fits and static thrust on the Inteco TRAS logs
    python -m trms codegen               regenerate c_src/trms_vars.[ch] and docs/parameters.md
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from trms.cli import rig as rig_options
from trms.data import TRAS_LOGS
from trms.markup import display
from trms.outputs import out_path
from trms.progress import ProgressEvent
from trms.runner import common, run_parsed
from trms.tools import COMMANDS as TOOLS

if TYPE_CHECKING:
    from trms.data.logs import ExperimentConfig

log = logging.getLogger("trms")

def _cmd_build(args: argparse.Namespace) -> int:
    from trms.runtime.builder import BUILD_DIR, build

    result = build(BUILD_DIR / "asan" if args.sanitize else BUILD_DIR, sanitize=args.sanitize)
    print(f"built and validated {result.fmu}")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from trms.pipeline.demo import run_demo

    run_demo(out_path(args.out), duration=args.duration, force=args.force)
    return 0


def _cmd_params(args: argparse.Namespace) -> int:
    if not args.from_geometry:
        from trms.model.description import default_parameters

        print(json.dumps(default_parameters(), indent=2))
        return 0
    from trms.model.geometry import from_geometry

    print(json.dumps(from_geometry(as_published=not args.as_printed), indent=2))
    return 0


def _pairs(items: list[str] | None, flag: str, number: bool = False) -> dict[str, object]:
    """``CHANNEL=VALUE`` options as a mapping; a malformed one, a non-number where a number is
    meant and a channel given twice are refused naming the flag (the values are checked by
    :class:`~trms.data.logs.ExperimentConfig`, whose messages name the flag and the sidecar key)."""
    from trms.data.logs import LogConfigError

    out: dict[str, object] = {}
    for item in items or []:
        name, sep, value = (part.strip() for part in item.partition("="))
        if not sep or not name or not value:
            raise LogConfigError(f"{flag} {item!r}: must look like CHANNEL=VALUE")
        if name in out:
            raise LogConfigError(f"{flag} {item!r}: {name} is given twice")
        out[name] = _number(flag, item, value) if number else value
    return out


def _number(flag: str, item: str, text: str) -> float:
    """A float option value, with a message naming the flag (``float()`` alone names nothing)."""
    from trms.data.logs import LogConfigError

    try:
        return float(text)
    except ValueError:
        raise LogConfigError(f"{flag} {item!r}: {text!r} is not a number") from None


#: The form of ``--input``: a step, the only command description there is.
_INPUT_FORM = "CHANNEL=step:t=T,from=A,to=B"


def _inputs(items: list[str] | None) -> dict[str, object]:
    """``--input u_t=step:t=5,from=0,to=-0.2`` as the sidecar's ``inputs`` entry."""
    from trms.data.logs import LogConfigError

    out: dict[str, object] = {}
    for channel, spec in _pairs(items, "--input").items():
        kind, _, body = str(spec).partition(":")
        if kind.strip() != "step":
            raise LogConfigError(f"--input {channel}={spec}: only steps are described, as {_INPUT_FORM}")
        item = f"{channel}={spec}"
        step = _pairs([p for p in body.split(",") if p.strip()], f"--input {item}:", number=True)
        out[channel] = {"step": step}
    return out


def _experiment_config(args: argparse.Namespace) -> ExperimentConfig:
    """Sidecar (given or found beside the log) overlaid with the command-line options."""
    from trms.data.logs import resolve_config

    return resolve_config(Path(args.log[0]), args.config or None, overlay=_overlay(args))


def _overlay(args: argparse.Namespace) -> dict[str, object]:
    """The experiment options given on the command line (the mappings are added to the sidecar's)."""
    overlay: dict[str, object] = {}
    if args.locked:
        overlay["locked"] = args.locked
    if args.rotors_off:
        overlay["rotors_off"] = True
    if args.rig_signs:
        overlay["rig_sign_convention"] = True
    if args.multi_turn_yaw:
        overlay["multi_turn_yaw"] = True
    if args.sample_time is not None:
        overlay["sample_time"] = args.sample_time
    for key, flag, items, number in (("offsets", "--offset", args.offset, True), ("column_map", "--map", args.map, False),
                                     ("units", "--unit", args.unit, False), ("defaults", "--default", args.default, True)):
        if items:
            overlay[key] = _pairs(items, flag, number)
    if args.input:
        overlay["inputs"] = _inputs(args.input)
    return overlay


def _progress(event: ProgressEvent) -> None:
    print(f"  ... {event}", file=sys.stderr, flush=True)


def _cmd_diagnose(args: argparse.Namespace) -> int:
    if len(args.log) > 1:
        return _cmd_diagnose_logs(args)
    from trms.parallel import job_count
    from trms.pipeline.diagnose import diagnose

    progress = _progress
    result = diagnose(Path(args.log[0]), out_path(args.out), config=_experiment_config(args), force=args.force,
                      protect=[Path(args.config)] if args.config else [],
                      fit_fraction=args.fit_fraction, max_effects=args.max_effects, progress=progress,
                      rig=args.rig, params_file=rig_options.params_file(args), jobs=job_count(args.jobs))
    _print_verdict(result.verdict, result.summary)
    for alt in result.summary.get("alternatives", [])[1:]:  # type: ignore[union-attr]
        params = ", ".join(f"{k} = {v:.4g}" for k, v in alt["parameters"].items())
        print(f"alternative: {' + '.join(alt['names'])} ({params})")
    for c in result.summary.get("cautions", []):  # type: ignore[union-attr]
        print(f"caution: {c['parameter']} = {c['value']:.4g}: {c['detail']}")
    print(result.summary.get("statement", ""))
    print(result.table)
    t = result.times
    print(f"time: load {t.load:.2f} s, replay {t.replay:.2f} s, diagnostics {t.diagnostics:.2f} s, "
          f"discovery {t.discovery:.2f} s, refit {t.refit:.2f} s, report {t.report:.2f} s")
    print(f"wrote {display(result.out)}/report.html, report.md, report.json, trms_augmented.fmu")
    return 0


def _cmd_diagnose_logs(args: argparse.Namespace) -> int:
    """Several logs in one diagnosis: each log's configuration is its own sidecar's, so the
    options that describe one experiment are refused."""
    from trms.parallel import job_count
    from trms.pipeline.multilog import MultiLogError, diagnose_logs

    given = [flag for flag, value in (("--config", args.config), ("--locked", args.locked),
                                      ("--rotors-off", args.rotors_off), ("--rig-signs", args.rig_signs),
                                      ("--offset", args.offset), ("--map", args.map), ("--unit", args.unit),
                                      ("--default", args.default), ("--input", args.input),
                                      ("--multi-turn-yaw", args.multi_turn_yaw),
                                      ("--sample-time", args.sample_time is not None)) if value]
    if given:
        raise MultiLogError(f"{', '.join(given)} with several logs: each log's experiment is described by its own "
                         "sidecar (LOG.json)")
    result = diagnose_logs([Path(p) for p in args.log], out_path(args.out), force=args.force,
                           fit_fraction=args.fit_fraction, max_effects=args.max_effects, progress=_progress,
                           rig=args.rig, params_file=rig_options.params_file(args), jobs=job_count(args.jobs))
    _print_verdict(result.verdict, result.summary)
    for entry in result.summary["logs"]:  # type: ignore[union-attr]
        print(f"log: {entry['log']}: alone {entry['own_verdict']}, jointly held-out "
              f"{entry['joint']['holdout_noise_ratio']:.3g} x noise")
    print(result.summary["statement"])
    print(result.table)
    print(f"wrote {display(result.out)}/report.html, report.md, report.json, plots, and logs/NAME/ for each log")
    return 0


def _print_verdict(verdict: str, summary: dict[str, object]) -> None:
    """The verdict and each accepted effect with its parameters, one line each."""
    print(f"verdict: {verdict}")
    for effect in summary["effects"]:  # type: ignore[attr-defined]
        params = ", ".join(f"{k} = {v:.4g}" for k, v in effect["parameters"].items())
        print(f"effect: {effect['name']} ({params})")


def _cmd_diagnose_many(args: argparse.Namespace) -> int:
    from trms.parallel import engine_from
    from trms.pipeline.many import SUMMARY_CSV, SUMMARY_MD, diagnose_many, summary_markdown

    result = diagnose_many(args.logs, out_path(args.out), engine_from(args), force=args.force,
                           fit_fraction=args.fit_fraction, max_effects=args.max_effects)
    channels = list(dict.fromkeys(c for o in result.outcomes for c in o.rmse_before))
    print(summary_markdown(result.outcomes, channels), end="")
    print(f"wrote {display(result.out)}/{SUMMARY_CSV}, {SUMMARY_MD} and "
          f"{len(result.outcomes) - result.failed} report folders")
    return 1 if result.failed else 0


def _cmd_tras(args: argparse.Namespace) -> int:
    from trms.identify.tras.calibration import calibrate_tras

    print(calibrate_tras(Path(args.dir), compare=not args.no_compare).summary())
    return 0


def _cmd_synth(args: argparse.Namespace) -> int:
    from trms.cli.synth import run

    return run(args)


def _cmd_design(args: argparse.Namespace) -> int:
    from trms.cli.design import run

    return run(args)


def _cmd_codegen(args: argparse.Namespace) -> int:
    from trms.model.codegen import write

    for path in write():
        print(f"wrote {path}")
    return 0


def _force_argument(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("--force", action="store_true",
                    help="replace an existing --out that trms did not write (never an input, a folder holding "
                         "one, the working directory, nor what a link points to)")


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="trms", description="Twin Rotor MIMO System model, FMU and tools",
                                 epilog="development tools: trms bench | sweep | fuzz (see python -m trms.tools)")
    ap.add_argument("--debug", action="store_true", help="show tracebacks and debug logging")
    sub = ap.add_subparsers(dest="command", required=True)
    shared = common()
    b = sub.add_parser("build", parents=[shared], help="build and validate build/trms.fmu")
    b.add_argument("--sanitize", action="store_true", help="compile with -fsanitize=address,undefined,float-cast-overflow, into build/asan")
    b.set_defaults(func=_cmd_build)
    d = sub.add_parser("demo", parents=[shared], help="run the paper's four open-loop tests through fmpy, then diagnose the bundled demo log")
    d.add_argument("--out", default="out/demo", help="folder for the PNG plots (default out/demo)")
    d.add_argument("--duration", type=float, default=60.0, help="simulated seconds per test")
    _force_argument(d)
    d.set_defaults(func=_cmd_demo)
    p = sub.add_parser("params", parents=[shared], help="print parameters as JSON")
    p.add_argument("--from-geometry", action="store_true",
                   help="derive I_m1, I_t1, I_psi, I_phi, I_c, G_c, G_s, H_c, H_s, psi_eq from Table 1")
    p.add_argument("--as-printed", action="store_true",
                   help="with --from-geometry: evaluate the equations exactly as printed, not as the authors computed")
    p.set_defaults(func=_cmd_params)
    g = sub.add_parser("diagnose", parents=[shared], help="replay a rig log, find the missing effect, write an augmented FMU")
    g.add_argument("log", nargs="+", help="CSV or MATLAB .mat log, or a JSON sidecar naming the files to merge; "
                                          "several logs are diagnosed together (docs/measured-data.md)")
    g.add_argument("--out", required=True,
                   help="output folder (written atomically; an existing one is replaced only if trms wrote it)")
    _force_argument(g)
    g.add_argument("--config", help="JSON sidecar with the experiment configuration (default: LOG.json if present)")
    g.add_argument("--locked", choices=["yaw", "pitch", "both"], help="axis held by a clamp during the experiment")
    g.add_argument("--rotors-off", action="store_true", help="rotors were off (inputs are zero)")
    g.add_argument("--rig-signs", action="store_true",
                   help="yaw and tail rotor are logged in the rig's sign convention (paper section 4)")
    g.add_argument("--offset", action="append", metavar="CHANNEL=VALUE",
                   help="encoder zero offset in the channel's SI unit, subtracted on load")
    g.add_argument("--map", action="append", metavar="CHANNEL=SOURCE",
                   help="column map, e.g. psi=SD1.signals(2).values or u_m=Pitch_char[:,0]")
    g.add_argument("--unit", action="append", metavar="CHANNEL=UNIT", help="unit override, e.g. psi=deg")
    g.add_argument("--default", action="append", metavar="CHANNEL=VALUE",
                   help="constant value (SI, model signs) of a channel the log lacks, e.g. u_m=0; with "
                        "--locked pitch, psi=VALUE is the clamp angle")
    g.add_argument("--input", action="append", metavar=_INPUT_FORM,
                   help="a command the rig did not log, as a step, e.g. u_t=step:t=5,from=0,to=-0.2")
    g.add_argument("--multi-turn-yaw", action="store_true",
                   help="the yaw has no stops and may turn several times (no one-turn range check)")
    g.add_argument("--sample-time", type=float, help="sample time in s for logs without a time vector")
    g.add_argument("--fit-fraction", type=float, default=0.6, help="fraction of the log fitted (rest held out)")
    g.add_argument("--max-effects", type=int, default=3, help="most effects accepted")
    from trms.parallel import add_arguments as engine_arguments
    g.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                   help="processes fitting a round's candidates and drawing the report's plots (default: one per core; "
                        "the result does not depend on it)")
    rig_options.add_arguments(g)
    g.set_defaults(func=_cmd_diagnose)

    m = sub.add_parser("diagnose-many", parents=[shared],
                       help="diagnose many logs: one report folder each under --out, summary.csv and summary.md")
    m.add_argument("logs", nargs="+", metavar="LOG",
                   help="logs or quoted glob patterns ('runs/**/*.csv'), expanded by trms; .json files are skipped")
    m.add_argument("--out", required=True,
                   help="output folder (written atomically; an existing one is replaced only if trms wrote it)")
    _force_argument(m)
    m.add_argument("--fit-fraction", type=float, default=0.6, help="fraction of each log fitted (rest held out)")
    m.add_argument("--max-effects", type=int, default=3, help="most effects accepted per log")
    engine_arguments(m, "worker processes of the pool or the LocalCluster (default: one per core)")
    m.set_defaults(func=_cmd_diagnose_many)
    ct = sub.add_parser("calibrate-tras", parents=[shared],
                        help="section 3.5 subsystem fits and static thrust on the Inteco TRAS logs")
    ct.add_argument("dir", nargs="?", default=str(TRAS_LOGS),
                    help="folder with the TRAS .mat files (default: the copy bundled with trms)")
    ct.add_argument("--no-compare", action="store_true", help="skip the held-out comparison of pitch candidates")
    ct.set_defaults(func=_cmd_tras)
    from trms.cli.synth import add_arguments as synth_arguments

    sy = sub.add_parser("synth", parents=[shared], help="write a synthetic rig log from the model (effects, encoders, noise)")
    synth_arguments(sy)
    sy.set_defaults(func=_cmd_synth)
    from trms.cli.design import add_arguments as design_arguments

    de = sub.add_parser("design", parents=[shared],
                        help="the input of the next rig run that best separates two explanations of a log")
    design_arguments(de)
    de.set_defaults(func=_cmd_design)
    c = sub.add_parser("codegen", parents=[shared], help="regenerate the C variable table and docs/parameters.md from modelDescription.xml")
    c.set_defaults(func=_cmd_codegen)
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    first = next((a for a in args if a != "--debug"), None)
    if first in TOOLS:  # forwarded to the development tools, imported only then
        from trms.tools.__main__ import main as tools_main

        return tools_main(args)
    return run_parsed(parser().parse_args(args))
