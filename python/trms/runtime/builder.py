"""Configure, compile and pack ``trms.fmu`` (and the cffi core library) with CMake and gcc, and the
win64 binary of the same FMU with mingw-w64 when it is installed.

Only the standard library is needed to compile; the reference result in the FMU and the
validation use fmpy. Every step is idempotent:
CMake rebuilds what changed, and the archive is written to a temporary file, then renamed.
"""

from __future__ import annotations

import logging
import os
import shutil
import subprocess
import tempfile
import time
import zipfile
from dataclasses import dataclass
from pathlib import Path

from trms.locking import exclusive
from trms.errors import TrmsError
from trms.model import codegen
from trms.model.description import MODEL_DESCRIPTION, SOURCE_ROOT
from trms.resources import build_root

log = logging.getLogger(__name__)

#: build/ in a checkout, the per-user cache folder otherwise (:func:`trms.resources.build_root`).
BUILD_DIR = build_root()
FMU_PATH = BUILD_DIR / "trms.fmu"
CORE_LIBRARY = BUILD_DIR / "libtrms_core.so"
PLATFORM = "linux64"
#: The cross compiler of the win64 binary (Debian package gcc-mingw-w64-x86-64, part of mingw-w64).
MINGW = "x86_64-w64-mingw32-gcc"
#: CMakeLists.txt's TRMS_WARNINGS; mingw-w64's isfinite() macro converts to float in a branch it
#: never takes, which -Wfloat-conversion reports in every caller: that one warning is off there.
MINGW_FLAGS = ("-std=c99", "-O2", "-shared", "-fno-fast-math", "-static-libgcc", "-Wall", "-Wextra", "-Wpedantic",
               "-Werror", "-Wshadow", "-Wconversion", "-Wno-sign-conversion", "-Wno-float-conversion")

#: Files shipped in the FMU's sources/ so that `fmpy compile` can rebuild it elsewhere.
SOURCE_FILES = (
    "trms_vars.h", "trms_vars.c", "trms_core.h", "trms_core.c", "trms_jacobian.c", "trms_solver.h", "trms_solver.c",
    "trms_model.h", "trms_model.c", "trms_resources.h", "trms_resources.c", "fmi2Functions.c", "fmi2/fmi2Functions.h", "fmi2/fmi2FunctionTypes.h",
    "fmi2/fmi2TypesPlatform.h",
)


class BuildError(TrmsError, RuntimeError):
    """A tool is missing or a build step failed; the message says which and how to fix it."""


@dataclass(frozen=True)
class BuildResult:
    fmu: Path
    core_library: Path
    build_dir: Path


def _require(tool: str, hint: str) -> str:
    path = shutil.which(tool)
    if path is None:
        raise BuildError(f"{tool} not found on PATH: {hint}")
    return path


def _run(cmd: list[str], what: str) -> None:
    log.info("%s: %s", what, " ".join(cmd))
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        tail = "\n".join((proc.stdout + proc.stderr).strip().splitlines()[-30:])
        raise BuildError(f"{what} failed (exit {proc.returncode}):\n{tail}")


def compile_libraries(build_dir: Path = BUILD_DIR, sanitize: bool = False, build_type: str = "Release") -> None:
    """CMake configure + build of trms.so and libtrms_core.so with the system gcc."""
    cmake = _require("cmake", "install it with `apt-get install cmake`")
    gcc = _require("gcc", "install it with `apt-get install gcc`")
    stale = [p for p in codegen.stale_files() if p.parent == codegen.C_SRC]  # what the binary is built from
    if stale:
        names = ", ".join(p.name for p in stale)
        raise BuildError(f"{names} out of date with modelDescription.xml: run `python -m trms codegen`")
    build_dir.mkdir(parents=True, exist_ok=True)
    _run([cmake, "-S", str(SOURCE_ROOT), "-B", str(build_dir), f"-DCMAKE_C_COMPILER={gcc}",
          f"-DCMAKE_BUILD_TYPE={build_type}", f"-DTRMS_SANITIZE={'ON' if sanitize else 'OFF'}"],
         "cmake configure")
    _run([cmake, "--build", str(build_dir), "--parallel", str(os.cpu_count() or 1)], "cmake build")


#: Mode of every archive entry: a regular file readable by all (an FMU is unpacked by whoever
#: imports it; the entries' modes on the build machine, e.g. 0600 of a temporary file, say nothing).
ENTRY_MODE = 0o100644

Member = Path | str | bytes


def _generation_time() -> str:
    """generationDateAndTime: SOURCE_DATE_EPOCH when set (reproducible builds), else now, UTC."""
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    moment = time.gmtime(int(epoch)) if epoch and epoch.isdigit() else time.gmtime()
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", moment)


def stamped_model_description(model_description: Path) -> str:
    """The XML as packed: the source with its generationDateAndTime (an attribute of the packed
    FMU, not of the repository's file, which a build must not change)."""
    text = model_description.read_text(encoding="utf-8")
    if "generationDateAndTime=" in text:
        return text
    return text.replace('generationTool="trms"', f'generationTool="trms" generationDateAndTime="{_generation_time()}"', 1)


def _entry(arcname: str, src: Member) -> zipfile.ZipInfo:
    """The archive entry: compressed, mode ENTRY_MODE, the source file's time (now for generated text)."""
    if isinstance(src, Path):
        info = zipfile.ZipInfo.from_file(src, arcname)
    else:
        info = zipfile.ZipInfo(arcname, time.localtime()[:6])
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = ENTRY_MODE << 16
    return info


def _content(src: Member) -> bytes:
    return src.read_bytes() if isinstance(src, Path) else src.encode("utf-8") if isinstance(src, str) else src


#: The reference result in the FMU (as Reference-FMUs ship one): the default experiment of its
#: modelDescription.xml run through fmpy on the packed FMU itself, every output every
#: REFERENCE_INTERVAL seconds (the communication step too).
REFERENCE_RESULT = "documentation/trms_ref.csv"
REFERENCE_INTERVAL = 0.5


def reference_result(fmu: Path) -> str:
    """The reference result of the FMU at ``fmu`` (its binary for this platform, its start values),
    numbers as ``repr`` prints them (they round-trip), names of the declared outputs only."""
    from fmpy import read_model_description, simulate_fmu

    md = read_model_description(str(fmu), validate=False)
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    run = simulate_fmu(str(fmu), output_interval=REFERENCE_INTERVAL, output=outputs, validate=False)
    declared = frozenset(outputs)
    header = ",".join(["time", *(codegen.c_token("identifier", name, declared) for name in outputs)])
    rows = [",".join(codegen.c_token("real", float(row[name])) for name in ("time", *outputs)) for row in run]
    return "\n".join([header, *rows]) + "\n"


def pack_members(members: dict[str, Member], fmu: Path, model_description: Path = MODEL_DESCRIPTION,
                 reference: bool = True) -> Path:
    """Zip the FMU atomically (a reader never sees a half-written archive): ``members`` (binaries,
    sources, resources) with the stamped modelDescription.xml, the documentation generated from
    it and, with ``reference``, the reference result the packed FMU gives."""
    from trms.model import documentation

    members = {**members, "modelDescription.xml": stamped_model_description(model_description),
               **documentation.members(model_description)}
    fmu.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=fmu.parent, suffix=".tmp.fmu")
    os.close(fd)
    try:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
            for arcname, src in sorted(members.items()):
                zf.writestr(_entry(arcname, src), _content(src))
        if reference:
            csv = reference_result(Path(tmp))
            with zipfile.ZipFile(tmp, "a", zipfile.ZIP_DEFLATED) as zf:
                zf.writestr(_entry(REFERENCE_RESULT, csv), csv)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp creates 0600; an FMU is an ordinary file
        os.replace(tmp, fmu)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return fmu


def compile_win64(build_dir: Path = BUILD_DIR) -> Path | None:
    """binaries/win64/trms.dll from the FMU's sources with mingw-w64, or None (with a warning)
    when it is not installed; rebuilt only when a source is newer."""
    mingw = shutil.which(MINGW)
    if mingw is None:
        log.warning("%s not found: the FMU ships linux64 only (apt-get install mingw-w64 adds win64)", MINGW)
        return None
    target = build_dir / "win64" / "trms.dll"
    sources = [codegen.C_SRC / name for name in SOURCE_FILES]
    if target.is_file() and all(s.stat().st_mtime <= target.stat().st_mtime for s in sources):
        return target
    target.parent.mkdir(parents=True, exist_ok=True)
    _run([mingw, *MINGW_FLAGS, f"-I{codegen.C_SRC}", f"-I{codegen.C_SRC / 'fmi2'}",
          *(str(s) for s in sources if s.suffix == ".c"), "-o", str(target)], f"{MINGW} (win64 FMU binary)")
    return target


def pack_fmu(binary: Path, fmu: Path, model_description: Path = MODEL_DESCRIPTION,
             sources: Path = codegen.C_SRC, win64: Path | None = None, reference: bool = True) -> Path:
    """The FMU of the linux64 binary (and the win64 one when given); ``sources`` is the folder
    holding SOURCE_FILES (the repository's c_src/)."""
    members: dict[str, Member] = {f"binaries/{PLATFORM}/trms.so": binary}
    if win64 is not None:
        members["binaries/win64/trms.dll"] = win64
    for name in SOURCE_FILES:
        members[f"sources/{Path(name).name}"] = sources / name
    return pack_members(members, fmu, model_description, reference)


def validate_fmu(fmu: Path) -> None:
    """fmpy's validation (schema, variables, model structure); raises BuildError on problems."""
    from fmpy.validation import validate_fmu as fmpy_validate

    problems = fmpy_validate(str(fmu))
    if problems:
        raise BuildError(f"fmpy validate found {len(problems)} problem(s) in {fmu}:\n" + "\n".join(problems))


def build(build_dir: Path = BUILD_DIR, validate: bool = True, sanitize: bool = False) -> BuildResult:
    compile_libraries(build_dir, sanitize=sanitize)
    win64 = None if sanitize else compile_win64(build_dir)
    # a sanitized binary runs only with the sanitizer runtimes preloaded: no reference result
    fmu = pack_fmu(build_dir / "trms.so", build_dir / "trms.fmu", win64=win64, reference=not sanitize)
    if validate:
        validate_fmu(fmu)
    return BuildResult(fmu=fmu, core_library=build_dir / "libtrms_core.so", build_dir=build_dir)


#: The lock file of the first-use build, in the build folder.
BUILD_LOCK = ".build.lock"


def ensure_built(build_dir: Path = BUILD_DIR) -> BuildResult:
    """The default build, made on first use (an installed trms builds into the user cache). Made
    by one process at a time (:func:`trms.locking.exclusive`): the workers of a sweep that all
    start on a fresh install wait for the first one's build and use it, where each started its
    own CMake run in the same folder and every log of the sweep failed."""
    result = BuildResult(fmu=build_dir / "trms.fmu", core_library=build_dir / "libtrms_core.so", build_dir=build_dir)
    if _complete(result):
        return result
    with exclusive(build_dir / BUILD_LOCK):
        if _complete(result):
            return result
        log.warning("building the trms FMU and core library into %s (first use; CMake and gcc, about 20 s)", build_dir)
        return build(build_dir)


def _complete(result: BuildResult) -> bool:
    return result.fmu.is_file() and result.core_library.is_file()
