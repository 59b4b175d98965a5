"""``python -m trms design``: the options of the run designer (:mod:`trms.pipeline.design`)."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from trms.cli import rig as rig_options
from trms.markup import display
from trms.model.rigs import DEFAULT_RIG, resolve_inputs
from trms.pipeline.design import files
from trms.pipeline.design.limits import Limits
from trms.pipeline.design.plan import Options, default_limits, design, write
from trms.pipeline.design.rivals import Context, DesignError, check_effects, from_log, from_report
from trms.pipeline.design.signal import FAMILIES
from trms.progress import ProgressEvent


def add_arguments(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("source", metavar="REPORT_DIR|LOG",
                    help="a trms diagnose output folder (its alternatives), or a log with --between")
    ap.add_argument("--between", nargs=2, metavar=("A", "B"),
                    help="the two catalog effects to separate (fitted to LOG first)")
    ap.add_argument("--out", required=True, metavar="NEXT_RUN.csv",
                    help="the commands to play (time,u_m,u_t); design.json and design.png go beside it")
    ap.add_argument("--force", action="store_true",
                    help="replace existing files that an earlier design did not write")
    ap.add_argument("--duration", type=float, help="seconds of the designed run (default: the log's)")
    ap.add_argument("--u-max-m", type=float, help="bound on |u_m|, at most the model's u_max (default u_max)")
    ap.add_argument("--u-max-t", type=float, help="bound on |u_t|, at most the model's u_max (default u_max)")
    ap.add_argument("--pitch-range", type=float, nargs=2, metavar=("LOW", "HIGH"),
                    help="pitch range [rad] both predictions must stay in (default: the rig's, less 10 degrees)")
    ap.add_argument("--yaw-range", type=float, nargs=2, metavar=("LOW", "HIGH"),
                    help="yaw range [rad] (default: the cable's range less 10 degrees; none on a free yaw)")
    ap.add_argument("--signal", choices=("auto", *FAMILIES), default=Options.signal,
                    help="the signal family: held levels, multisines, or auto (default): the search draws from both")
    ap.add_argument("--segments", type=int, default=Options.segments, help="held levels of each command (default 4)")
    ap.add_argument("--starts", type=int, default=Options.starts, help="random starts of the search (default 8)")
    ap.add_argument("--evaluations", type=int, default=Options.evaluations,
                    help="criterion evaluations of the search, starts included (default 40)")
    ap.add_argument("--seed", type=int, default=Options.seed, help="seed of the random starts (default 0)")
    rig_options.add_arguments(ap)  # for a log; a report carries its own rig and parameters


def _options(args: argparse.Namespace) -> Options:
    for flag, value, low in (("--segments", args.segments, 1), ("--starts", args.starts, 1),
                             ("--evaluations", args.evaluations, 1)):
        if value < low:
            raise DesignError(f"{flag} {value}: must be at least {low}")
    return Options(args.segments, args.starts, args.evaluations, args.seed, args.signal)


def _positive(flag: str, value: float | None) -> None:
    if value is not None and not (math.isfinite(value) and value > 0.0):
        raise DesignError(f"{flag} {value}: must be a positive number")


def _range(flag: str, given: list[float] | None, default: tuple[float, float] | None) -> tuple[float, float] | None:
    if given is None:
        return default
    low, high = given
    if not (math.isfinite(low) and math.isfinite(high) and low < high):
        raise DesignError(f"{flag} {low:g} {high:g}: needs LOW < HIGH")
    return low, high


def _limits(args: argparse.Namespace, ctx: Context) -> Limits:
    """The defaults (:func:`~trms.pipeline.design.plan.default_limits`) with the flags' on top."""
    default = default_limits(ctx)
    u_max = default.u_max[0]
    bounds = []
    for flag, given in (("--u-max-m", args.u_max_m), ("--u-max-t", args.u_max_t)):
        if given is not None and given > u_max:
            raise DesignError(f"{flag} {given:g}: above the model's u_max = {u_max:g}, where the commands are clipped")
        bounds.append(u_max if given is None else given)
    duration = args.duration if args.duration is not None else default.duration
    return Limits((bounds[0], bounds[1]), _range("--pitch-range", args.pitch_range, default.pitch),  # type: ignore[arg-type]
                  _range("--yaw-range", args.yaw_range, default.yaw), duration)


def _context(args: argparse.Namespace, source: Path) -> Context:
    if source.is_dir():
        if args.params or args.rig != DEFAULT_RIG:
            raise DesignError(f"{source} is a report folder: its rig and parameters are the report's "
                              "(--rig and --params are for a log)")
        return from_report(source, args.between)
    if not source.exists():
        raise DesignError(f"{source} is neither a report folder nor a log")
    if args.between is None:
        raise DesignError(f"{source} is a log: name the two effects to separate with --between A B "
                          "(or give a report folder with alternatives)")
    return from_log(source, args.between, resolve_inputs(args.rig, rig_options.params_file(args)))


def run(args: argparse.Namespace) -> int:
    """Check everything, design, write; DesignError or OutputError before anything is written."""
    for flag in ("--duration", "--u-max-m", "--u-max-t"):
        _positive(flag, getattr(args, flag[2:].replace("-", "_")))
    options = _options(args)
    if args.between is not None:
        check_effects(args.between)
    source = Path(args.source)
    inputs = [source, source / "report.json"] if source.is_dir() else [source]
    files.check_targets(args.out, inputs, force=args.force)
    ctx = _context(args, source)
    targets = files.check_targets(args.out, [*inputs, Path(ctx.log.source)], force=args.force)
    limits = _limits(args, ctx)

    def progress(event: ProgressEvent) -> None:
        print(f"  ... {event}", file=sys.stderr, flush=True)

    d = design(ctx, limits, options, progress)
    write(d, targets)
    a, b = ctx.rivals
    print(f"rivals: A = {a.label}, B = {b.label}; on the log's own input {d.log_separation:.3g} noise sigmas apart")
    if not d.useful:
        best = f"{d.separation:.3g}" if d.best.score.feasible else "no input within the limits"
        print(f"no useful design: the best separation within the limits is {best} noise sigmas, below "
              f"{d.threshold:.3g}, what the joint diagnosis could tell apart; wrote {display(targets.json)} only")
        return 0
    print(f"designed run: {d.separation:.3g} noise sigmas apart after refitting each to the other "
          f"({d.search.evaluations} evaluations, {d.search.stopped})")
    print(f"wrote {display(targets.csv)}, {targets.json.name}, {targets.png.name}")
    return 0
