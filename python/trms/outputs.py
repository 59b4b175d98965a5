"""Output folders and files that never destroy what trms did not write.

Every command that writes results (``diagnose``, ``demo``, ``bench``, ``synth``) goes through this
module. The rules:

- An existing target is replaced only when it is recognisably trms's own output: a folder whose
  marker file :data:`MARKER` lists every file in it (and nothing else is there), or an empty
  folder. Anything else (a file, a folder of other files, a symbolic link) is refused with one
  line unless ``force`` is given.
- Never, even with ``force``: a target that is not a file, folder or link (a device, FIFO or
  socket); a folder that holds an input, the working directory, the home directory or the
  installed package; a link is never followed to delete (with ``force`` the link itself goes).
- Every precondition is checked before any work starts (:func:`check_folder`), and again just
  before the swap.
- Results are written into a temporary folder beside the target and renamed into place at the
  end, so the target is either the complete new output or what it was. A temporary folder holds
  an owner file (pid and host); a later run removes those whose process is gone (after SIGKILL).
"""

from __future__ import annotations

import json
import os
import secrets
import shutil
import socket
import stat
import sys
import tempfile
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

from trms.errors import TrmsError
from trms.markup import display
from trms.resources import in_checkout

MARKER = ".trms-output.json"
OWNER = ".trms-owner.json"
MARKER_FORMAT = 1
_TMP_PREFIX = ".trms-tmp."
_OLD_PREFIX = ".trms-old."
#: Temporary folders outside an output folder (FMU extraction) carry the pid in their name.
PROCESS_TMP_PREFIX = "trms-"


class OutputError(TrmsError, ValueError):
    """An output path that trms must not or cannot write; the message is one line for the user."""


def out_path(text: str) -> Path:
    """``--out`` as given on the command line (``Path("")`` would silently become ``.``)."""
    return Path(_named(text))


def _named(text: str) -> str:
    if not text.strip():
        raise OutputError("--out is empty: name a folder for the output")
    return text


def _kind(st: os.stat_result) -> str:
    mode = st.st_mode
    for test, name in ((stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISFIFO, "a FIFO"), (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "not a regular file or folder"


def _representable(path: str, what: str) -> None:
    """Reports carry their paths as UTF-8 text: refuse a name that has no such form, up front."""
    try:
        path.encode("utf-8")
    except UnicodeEncodeError:
        raise OutputError(f"{what} {display(path)}: the name is not valid UTF-8; rename it") from None


def _absolute(target: str | os.PathLike[str]) -> Path:
    """The target's absolute path with its parent's links resolved, its last component kept."""
    text = _named(os.fspath(target))
    _representable(text, "--out")
    path = Path(os.path.abspath(text))
    if path.name in ("", ".", ".."):
        raise OutputError(f"--out {display(text)} names no folder")
    return Path(os.path.realpath(path.parent)) / path.name


def _protected(inputs: Iterable[str | os.PathLike[str]]) -> list[Path]:
    """Paths that no output may replace or contain: inputs, the working and home directories,
    the installed package and the interpreter."""
    places = [Path.cwd(), Path.home(), Path(__file__).resolve().parent, Path(sys.prefix)]
    places += [Path(os.fspath(p)) for p in inputs if os.fspath(p)]
    return [Path(os.path.realpath(p)) for p in places]


def _check_not_in_package(path: Path) -> None:
    """An installed package is never written to (a checkout's package folder holds the bundled
    data, which its maintainers regenerate)."""
    real, package = Path(os.path.realpath(path)), Path(__file__).resolve().parent
    if (real == package or package in real.parents) and not in_checkout():
        raise OutputError(f"{display(path)} is inside the installed trms package, which trms never writes to")


def _check_not_protected(path: Path, inputs: Iterable[str | os.PathLike[str]]) -> None:
    _check_not_in_package(path)
    real = Path(os.path.realpath(path))
    for place in _protected(inputs):
        if place == real or real in place.parents:
            what = "is" if place == real else "contains"
            raise OutputError(f"--out {display(path)} {what} {display(place)}, which trms never replaces: "
                              "choose another folder")


def listing(folder: Path) -> list[str]:
    """Every entry below ``folder`` (files, links and folders) as relative POSIX paths, links not followed."""
    out: list[str] = []
    for root, dirs, files in os.walk(folder, followlinks=False):
        rel = Path(root).relative_to(folder)
        out += [(rel / name).as_posix() for name in dirs + files]
    return sorted(out)


def _own_output(folder: Path) -> bool:
    """A folder that trms wrote: its marker lists exactly what is in it, all regular files or folders."""
    marker = folder / MARKER
    try:
        if marker.is_symlink() or not marker.is_file():
            return False
        data = json.loads(marker.read_text(encoding="utf-8"))
        listed = set(data["files"]) if data.get("trms") == MARKER_FORMAT else None
    except (OSError, ValueError, KeyError, TypeError):
        return False
    if listed is None:
        return False
    for entry in listing(folder):
        full = folder / entry
        if entry == MARKER:
            continue
        if full.is_symlink() or entry not in listed or not (full.is_file() or full.is_dir()):
            return False
    return True


def _describe_contents(folder: Path, most: int = 3) -> str:
    names = sorted(p.name for p in folder.iterdir())
    shown = ", ".join(display(n) for n in names[:most])
    return shown + (f" and {len(names) - most} more" if len(names) > most else "")


def check_folder(target: str | os.PathLike[str], *, inputs: Sequence[str | os.PathLike[str]] = (),
                 force: bool = False) -> Path:
    """Every precondition of writing the output folder ``target``; its absolute path, or OutputError."""
    path = _absolute(target)
    _check_not_protected(path, inputs)
    try:
        st = path.lstat()
    except FileNotFoundError:
        st = None
    if st is not None:
        if stat.S_ISLNK(st.st_mode):
            if not force:
                raise OutputError(f"--out {display(path)} is a symbolic link: trms does not replace links "
                                  "(use --force to replace the link itself, never what it points to)")
        elif stat.S_ISDIR(st.st_mode):
            if any(path.iterdir()) and not _own_output(path) and not force:
                raise OutputError(f"--out {display(path)} is a folder that trms did not write (it holds "
                                  f"{_describe_contents(path)}): choose another folder, or --force to replace it")
        elif stat.S_ISREG(st.st_mode):
            if not force:
                raise OutputError(f"--out {display(path)} is an existing file, not a trms output folder: "
                                  "choose another name, or --force to replace it")
        else:
            raise OutputError(f"--out {display(path)} is {_kind(st)}, not a folder: trms never replaces it")
    _check_parent(path)
    return path


def _missing_parents(path: Path) -> list[Path]:
    """The folders above ``path`` that do not exist yet, innermost first."""
    missing = []
    parent = path.parent
    while not os.path.lexists(parent):
        missing.append(parent)
        parent = parent.parent
    return missing


def _check_parent(path: Path) -> None:
    """The nearest existing ancestor must be a folder we may write in."""
    missing = _missing_parents(path)
    ancestor = missing[-1].parent if missing else path.parent
    if not ancestor.is_dir():
        raise OutputError(f"--out {display(path)}: {display(ancestor)} is not a folder")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise OutputError(f"--out {display(path)}: no permission to write in {display(ancestor)}")


def _make_parents(path: Path) -> list[Path]:
    """Create the missing folders above ``path``; the ones created, outermost first."""
    created = list(reversed(_missing_parents(path)))
    for folder in created:
        folder.mkdir()
    return created


def _remove_created(folders: list[Path]) -> None:
    for folder in reversed(folders):
        try:
            folder.rmdir()  # only if still empty: never what others put there meanwhile
        except OSError:
            pass


def _write_owner(folder: Path) -> None:
    (folder / OWNER).write_text(json.dumps({"pid": os.getpid(), "host": socket.gethostname()}) + "\n")


def _process_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _stale(folder: Path) -> bool:
    """A temporary folder of trms's whose process is gone (on this host)."""
    try:
        owner = json.loads((folder / OWNER).read_text(encoding="utf-8"))
        pid, host = int(owner["pid"]), str(owner["host"])
    except (OSError, ValueError, KeyError, TypeError):
        return False
    return host == socket.gethostname() and pid != os.getpid() and not _process_alive(pid)


def remove_stale(parent: Path) -> list[Path]:
    """Remove trms's own temporary folders in ``parent`` left by a killed run; the ones removed."""
    removed: list[Path] = []
    try:
        entries = list(parent.iterdir())
    except OSError:
        return removed
    for entry in entries:
        if entry.name.startswith((_TMP_PREFIX, _OLD_PREFIX)) and entry.is_dir() and not entry.is_symlink() \
                and _stale(entry):
            shutil.rmtree(entry, ignore_errors=True)
            removed.append(entry)
    return removed


def write_marker(folder: Path) -> None:
    """List every entry written into ``folder``, so that a later run may replace it."""
    entries = [e for e in listing(folder) if e not in (MARKER, OWNER)]
    (folder / MARKER).write_text(json.dumps({"trms": MARKER_FORMAT, "files": entries}, indent=1) + "\n")


def _temp_name(parent: Path, prefix: str) -> Path:
    """A fresh folder name in ``parent``, known before the folder exists."""
    return parent / f"{prefix}{secrets.token_hex(8)}"


def _make_temp(folder: Path) -> None:
    """Create ``folder`` (a :func:`_temp_name`; only its owner may enter). The caller holds the
    name before the folder exists, so a signal that lands between the creation and the caller's
    next step is cleaned up by the caller's handler with :func:`_unmake_temp` (tempfile.mkdtemp
    returns the name only after creating the folder, and a signal in between left it behind,
    without the owner file that lets a later run remove it)."""
    os.mkdir(folder, 0o700)


def _unmake_temp(folder: Path) -> None:
    """Remove what :func:`_make_temp` created, if it did, with the owner file written into it, if
    any: nothing else can be in it (its owner alone may enter, and its random name was never
    anyone else's); a folder with anything else in it is left alone."""
    (folder / OWNER).unlink(missing_ok=True)
    try:
        os.rmdir(folder)
    except OSError:
        pass


def _swap(tmp: Path, path: Path) -> None:
    """Rename ``tmp`` to ``path``; what was at ``path`` (already checked) is moved aside and removed."""
    old = None
    if os.path.lexists(path):
        old = _temp_name(path.parent, f"{_OLD_PREFIX}{path.name}.")
        try:
            _make_temp(old)
            _write_owner(old)
        except BaseException:
            _unmake_temp(old)
            raise
        os.replace(path, old / "previous")  # rename moves a link itself, never its target
    os.replace(tmp, path)
    if old is not None:
        shutil.rmtree(old)


@contextmanager
def atomic_folder(target: str | os.PathLike[str], *, inputs: Sequence[str | os.PathLike[str]] = (),
                  force: bool = False) -> Iterator[Path]:
    """Yield a fresh temporary folder; on success it replaces ``target``, on failure (or a signal)
    it vanishes, with any parent folders this call created."""
    path = check_folder(target, inputs=inputs, force=force)
    created = _make_parents(path)
    tmp = _temp_name(path.parent, f"{_TMP_PREFIX}{path.name}.")
    try:
        remove_stale(path.parent)
        _make_temp(tmp)
    except BaseException:
        _unmake_temp(tmp)
        _remove_created(created)
        raise
    try:
        _write_owner(tmp)
        yield tmp
        (tmp / OWNER).unlink()
        write_marker(tmp)
        os.chmod(tmp, 0o755)
        check_folder(path, inputs=inputs, force=force)  # nothing appeared meanwhile
        _swap(tmp, path)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        _remove_created(created)
        raise


def check_file(target: str | os.PathLike[str], *, owned: bool = False, force: bool = False,
               what: str = "output") -> Path:
    """Preconditions of writing the single file ``target``: absent, ours (``owned``), or ``force``."""
    text = os.fspath(target)
    if not text.strip():
        raise OutputError(f"the {what} path is empty")
    _representable(text, f"the {what}")
    path = Path(os.path.abspath(text))
    _check_not_in_package(path)
    try:
        st = path.lstat()
    except FileNotFoundError:
        st = None
    if st is not None:
        if stat.S_ISLNK(st.st_mode) and not force:
            raise OutputError(f"{what} {display(path)} is a symbolic link: trms does not write through links "
                              "(use --force to replace the link itself)")
        if stat.S_ISDIR(st.st_mode):
            raise OutputError(f"{what} {display(path)} is a folder, not a file")
        if not (stat.S_ISREG(st.st_mode) or stat.S_ISLNK(st.st_mode)):
            raise OutputError(f"{what} {display(path)} is {_kind(st)}: trms never replaces it")
        if stat.S_ISREG(st.st_mode) and not owned and not force:
            raise OutputError(f"{what} {display(path)} exists and trms did not write it: "
                              "choose another name, or --force to replace it")
    if not path.parent.is_dir():
        raise OutputError(f"{what} {display(path)}: {display(path.parent)} is not a folder: create it first")
    if not os.access(path.parent, os.W_OK | os.X_OK):
        raise OutputError(f"{what} {display(path)}: no permission to write in {display(path.parent)}")
    return path


def atomic_write(path: Path, data: bytes, mode: int = 0o644) -> None:
    """Write to a temporary file beside ``path``, then rename over it (a link is replaced, not followed)."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


@contextmanager
def process_tmpdir(kind: str) -> Iterator[Path]:
    """A temporary folder in the system's temp dir, named with the pid so that a later run can
    remove it if this process is killed (:func:`remove_stale_process_dirs`)."""
    remove_stale_process_dirs()
    folder = _temp_name(Path(tempfile.gettempdir()), f"{PROCESS_TMP_PREFIX}{os.getpid()}-{kind}-")
    try:
        _make_temp(folder)
        yield folder
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def remove_stale_process_dirs(base: Path | None = None) -> list[Path]:
    """Remove this user's ``trms-PID-*`` folders in the temp dir whose process is gone."""
    base = base or Path(tempfile.gettempdir())
    removed: list[Path] = []
    try:
        entries = list(base.iterdir())
    except OSError:
        return removed
    uid = os.getuid()
    for entry in entries:
        pid_text = entry.name[len(PROCESS_TMP_PREFIX):].split("-", 1)[0]
        if not entry.name.startswith(PROCESS_TMP_PREFIX) or not pid_text.isdigit():
            continue
        try:
            st = entry.lstat()
        except OSError:
            continue
        if stat.S_ISDIR(st.st_mode) and st.st_uid == uid and not _process_alive(int(pid_text)):
            shutil.rmtree(entry, ignore_errors=True)
            removed.append(entry)
    return removed
