"""``python -m trms synth``: the options of the synthetic-log writer (:mod:`trms.data.synth`)."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

from trms.cli import rig as rig_options
from trms.data.synth import (
    DEMO_SPEC,
    EXCITATIONS,
    FORMATS,
    STRUCTURES,
    LogFormat,
    SynthError,
    SynthSpec,
    check_targets,
    input_grid,
    synthesize,
    write_demo_log,
    write_log,
)
from trms.markup import visible
from trms.model import effects
from trms.model.rigs import DEFAULT_RIG, RigError, read_parameters
from trms.outputs import OutputError


def _parse_value(text: str, what: str) -> float | bool:
    lowered = text.strip().lower()
    if lowered in ("true", "false"):
        return lowered == "true"
    try:
        return float(text)
    except ValueError:
        raise SynthError(f"{what}: {text!r} is not a number") from None


def _parse_assignments(text: str, what: str) -> dict[str, float | bool]:
    """``a=1,b=2e-3`` -> {"a": 1.0, "b": 0.002}."""
    out: dict[str, float | bool] = {}
    for item in filter(None, (s.strip() for s in text.split(","))):
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise SynthError(f"{what}: expected PARAM=VALUE, got {item!r}")
        out[key.strip()] = _parse_value(value, f"{what} {key.strip()}")
    return out


def _parse_named(items: Sequence[str], what: str) -> dict[str, dict[str, float | bool]]:
    """``NAME:PARAM=VALUE,...`` items -> {NAME: {PARAM: VALUE}}."""
    out: dict[str, dict[str, float | bool]] = {}
    for item in items:
        name, _, assignments = item.partition(":")
        out.setdefault(name.strip(), {}).update(_parse_assignments(assignments, f"--{what} {name.strip()}"))
    return out


def _parse_levels(text: str, what: str) -> tuple[float, float]:
    parts = [p for p in text.split(",") if p.strip()]
    if len(parts) != 2:
        raise SynthError(f"{what}: expected LOW,HIGH, got {text!r}")
    return float(_parse_value(parts[0], what)), float(_parse_value(parts[1], what))


def add_arguments(ap: argparse.ArgumentParser) -> None:
    """The options of ``python -m trms synth`` (used by :func:`main` and by :mod:`trms.cli`)."""
    ap.add_argument("out", nargs="?", help="log to write (.csv or .mat); its truth goes to OUT-stem.truth.json")
    ap.add_argument("--demo", action="store_true",
                    help="write the demo log into the folder OUT (python/trms/data in a checkout regenerates the bundled one)")
    ap.add_argument("--list", action="store_true", help="list catalog effects, structure and excitations")
    ap.add_argument("--spec", help="JSON spec (SynthSpec fields, or a truth file); options override it")
    ap.add_argument("--duration", type=float, help="seconds (default 60)")
    ap.add_argument("--rate", type=float, help="sample rate in Hz, 100..1000 (default: the rig's, 100 trms, 1000 tras)")
    ap.add_argument("--excitation", choices=[e for e in EXCITATIONS if e != "input"],
                    help="input signal (default multisine)")
    ap.add_argument("--input", metavar="FILE",
                    help="play the commands of FILE (time,u_m,u_t as diagnose reads it, e.g. a planned next run); "
                         "its duration and rate are the log's")
    ap.add_argument("--seed", type=int, help="seed of excitation and noise (default 0)")
    ap.add_argument("--effect", action="append", default=[], metavar="NAME:PARAM=VALUE[,...]",
                    help="catalog effect, e.g. pitch_quadratic_drag:c_dpsi=1e-3 (repeatable)")
    ap.add_argument("--structure", action="append", default=[], metavar="NAME:PARAM=VALUE[,...]",
                    help="structure outside the catalog, e.g. periodic_disturbance:A=0.01,f=0.8 (repeatable)")
    ap.add_argument("--amplitude", type=float, help="scale of the inputs about their mid level (>1 saturates)")
    ap.add_argument("--prbs-clock", type=float, help="PRBS clock period in s (default 1)")
    ap.add_argument("--prbs-levels-m", help="PRBS levels of u_m, LOW,HIGH in V (default 0.8,1.6)")
    ap.add_argument("--prbs-levels-t", help="PRBS levels of u_t, LOW,HIGH in V (default -0.8,0.8)")
    ap.add_argument("--locked", choices=("yaw", "pitch", "both"), help="clamped axis")
    ap.add_argument("--start", help="initial states, e.g. psi=-0.51,phi=-0.46")
    ap.add_argument("--cpr", type=int, help="encoder counts per revolution, 0 = none (default 4096)")
    ap.add_argument("--sigma-angle", type=float, help="noise on psi and phi in rad (default 2e-4)")
    ap.add_argument("--tacho", action="store_true", default=None, help="log the rotor speeds")
    ap.add_argument("--sigma-omega", type=float, help="tacho noise in rad/s (default 1)")
    ap.add_argument("--format", choices=FORMATS, help="file format (default from OUT's suffix)")
    ap.add_argument("--deg", action="store_true", help="write angles in degrees")
    ap.add_argument("--rpm", action="store_true", help="write rotor speeds in rpm")
    ap.add_argument("--rig-signs", action="store_true", help="write in the rig's sign convention (sidecar)")
    ap.add_argument("--declare-offsets", action="store_true", help="declare sensor offsets in the sidecar")
    ap.add_argument("--units-in-sidecar", action="store_true", help="units in the sidecar, not the CSV header")
    ap.add_argument("--force", action="store_true",
                    help="replace existing files that an earlier synth run did not write")
    rig_options.add_arguments(ap)


def _load_spec_file(path: str) -> dict[str, Any]:
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise SynthError(f"{path}: cannot read spec: {exc}") from None
    if isinstance(data, Mapping) and data.get("generator") == "trms.synth":
        data = data["spec"]
    if not isinstance(data, dict):
        raise SynthError(f"{path}: a spec must be a JSON object")
    return data


def spec_from_args(args: argparse.Namespace) -> SynthSpec:
    """The spec of the options: ``--spec`` file first, the other options override it."""
    data: dict[str, Any] = _load_spec_file(args.spec) if args.spec else {}
    scalar = {"duration": args.duration, "sample_rate": args.rate, "excitation": args.excitation,
              "seed": args.seed, "amplitude": args.amplitude, "prbs_clock": args.prbs_clock, "locked": args.locked}
    data.update({k: v for k, v in scalar.items() if v is not None})
    if args.input:
        given = [flag for flag, value in (("--duration", args.duration), ("--rate", args.rate),
                                          ("--excitation", args.excitation)) if value is not None]
        if given:
            raise SynthError(f"--input gives the commands, their duration and rate: drop {', '.join(given)}")
        data.update(excitation="input", input=args.input, **input_grid(args.input))
    if args.rig != DEFAULT_RIG or "rig" not in data:
        data["rig"] = args.rig
    if args.params:
        data["parameters"] = {**data.get("parameters", {}), **read_parameters(Path(args.params))}
    if args.prbs_levels_m:
        data["prbs_levels_m"] = _parse_levels(args.prbs_levels_m, "--prbs-levels-m")
    if args.prbs_levels_t:
        data["prbs_levels_t"] = _parse_levels(args.prbs_levels_t, "--prbs-levels-t")
    if args.start:
        data["start"] = {**data.get("start", {}), **_parse_assignments(args.start, "--start")}
    for key, items in (("effects", args.effect), ("structure", args.structure)):
        if items:
            data[key] = {**data.get(key, {}), **_parse_named(items, key.rstrip("s"))}
    measurement = dict(data.get("measurement", {}))
    for key, value in (("cpr", args.cpr), ("tacho", args.tacho)):
        if value is not None:
            measurement[key] = value
    for key, value in (("psi", args.sigma_angle), ("phi", args.sigma_angle),
                       ("omega_m", args.sigma_omega), ("omega_t", args.sigma_omega)):
        if value is not None:
            measurement[f"sigma_{key}"] = value
    data["measurement"] = measurement
    return SynthSpec.from_dict(data)


def _listing() -> Iterator[str]:
    yield "excitations: " + ", ".join(EXCITATIONS)
    yield "catalog effects (--effect NAME:PARAM=VALUE):"
    for e in effects.EFFECTS:
        yield f"  {e.name}: " + ", ".join(f"{q.name} [{q.low:g}, {q.high:g}]" for q in e.parameters)
    yield "structure outside the catalog (--structure NAME:PARAM=VALUE):"
    for s in STRUCTURES.values():
        yield f"  {s.name}: " + ", ".join(f"{q.name} [{q.low:g}, {q.high:g}]" for q in s.parameters)
        yield f"      {s.description}; representable: {s.representable}"


def run(args: argparse.Namespace) -> int:
    """Execute parsed options; raises :class:`SynthError` on bad input."""
    if args.list:
        print("\n".join(_listing()))
        return 0
    if args.demo:
        if not args.out:
            raise SynthError("--demo needs the folder to write the demo log into (python/trms/data in a checkout "
                             "regenerates the bundled one)")
        written = write_demo_log(args.out, force=args.force)
        log_len = DEMO_SPEC.n_samples
        spec = DEMO_SPEC
    else:
        if not args.out:
            raise SynthError("give the log to write (OUT.csv or OUT.mat), or --demo or --list")
        spec = spec_from_args(args)
        out_path = Path(args.out)
        check_targets(out_path, args.force)
        fmt = args.format or ("mat" if out_path.suffix.lower() == ".mat" else "csv")
        out = LogFormat(fmt=fmt, angle_unit="deg" if args.deg else "rad", speed_unit="rpm" if args.rpm else "rad/s",
                        rig_sign_convention=args.rig_signs, declare_offsets=args.declare_offsets,
                        units_in_sidecar=args.units_in_sidecar)
        synth = synthesize(spec)
        written = write_log(synth, out_path, out, force=args.force)
        log_len = synth.time.size
    what = ", ".join([*spec.effects, *spec.structure]) or "no effects"
    sidecar = f", sidecar {written.sidecar.name}" if written.sidecar else ""
    print(f"wrote {written.log} ({log_len} samples, {spec.duration:g} s at {spec.sample_rate:g} Hz, "
          f"{spec.excitation}, {what}, rig {spec.rig}; truth {written.truth.name}{sidecar})")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m trms synth``: returns 0, or 2 with a one-line error on stderr."""
    ap = argparse.ArgumentParser(prog="trms synth", description="write a synthetic rig log from the model")
    add_arguments(ap)
    args = ap.parse_args(argv)
    try:
        return run(args)
    except (SynthError, RigError, OutputError, OSError) as exc:
        print(f"trms synth: error: {visible(str(exc))}", file=sys.stderr)
        return 2
