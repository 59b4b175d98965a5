"""The MATLAB .mat reader and its path language (``SD1.signals(2).values``, ``Pitch_char[:,0]``)."""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
import scipy.io

from trms.data.logs.channels import _ALL_NAMES, TIME
from trms.data.logs.config import ExperimentConfig
from trms.data.logs.errors import LogConfigError, LogDataError, LogFormatError, _shorten
from trms.data.logs.files import _is_hdf5_mat
from trms.data.logs.records import _check_required, _Column, _RawLog

_MAT_TOKEN = re.compile(
    r"\s*(?:\.(?P<field>[A-Za-z_]\w*)|\[(?P<bracket>[^\]]*)\]|\((?P<paren>[^)]*)\))"
)
_MAT_NAME = re.compile(r"\s*(?P<name>[A-Za-z_]\w*)")


def _loadmat(path: Path, fh: BinaryIO, head: bytes) -> dict[str, Any]:
    """scipy.io.loadmat of the opened file, every failure turned into a one-line LogFormatError."""
    if _is_hdf5_mat(head):
        raise LogFormatError(
            "MATLAB v7.3 (HDF5) .mat files are not supported (h5py is not a dependency): "
            "re-save in MATLAB with save(file, '-v7')",
            path=path,
        )
    try:
        data = scipy.io.loadmat(fh, squeeze_me=False, struct_as_record=True)
    except NotImplementedError as exc:
        raise LogFormatError(
            f"unsupported .mat version ({exc}): re-save in MATLAB with save(file, '-v7')",
            path=path,
        ) from exc
    except MemoryError:
        raise
    except Exception as exc:  # noqa: BLE001 - scipy raises many types on garbage input
        raise LogFormatError(
            f"not a valid MATLAB .mat file ({type(exc).__name__}: {_shorten(str(exc), 80)})",
            path=path,
        ) from exc
    return {k: v for k, v in data.items() if not k.startswith("__")}


def _describe_mat(variables: Mapping[str, Any]) -> str:
    """One-line inventory of a .mat file, so the user can write a column_map from the message."""
    parts = []
    for name, value in variables.items():
        if isinstance(value, np.ndarray) and value.dtype.names:
            if value.size == 1 and "signals" in value.dtype.names:
                parts.append(f"{name} (Structure With Time: {_describe_signals(value.flat[0])})")
            else:
                fields_ = ", ".join(value.dtype.names)
                parts.append(f"{name} (struct {_shape(value)}: fields {fields_})")
        elif isinstance(value, np.ndarray):
            parts.append(f"{name} ({_shape(value)} {value.dtype.name})")
    return "; ".join(parts) or "no variables"


def _describe_signals(record: Any) -> str:
    """Signal numbers and labels of a Simulink structure, e.g. "signals(2) 'Pitch Position'"."""
    sigs = record["signals"]
    if not (isinstance(sigs, np.ndarray) and sigs.dtype.names):
        return "signals is not a struct array"
    labels = []
    for k, sig in enumerate(sigs.ravel(order="F"), start=1):
        label = _mat_string(sig["label"]) if "label" in sigs.dtype.names else ""
        labels.append(f"signals({k}) {label!r}")
    return ", ".join(labels)


def _mat_string(value: Any) -> str:
    """MATLAB char arrays arrive as 1-element str arrays; flatten them for messages."""
    if isinstance(value, np.ndarray):
        return "".join(str(v) for v in value.ravel())
    return str(value)


def _shape(value: np.ndarray) -> str:
    return "x".join(str(d) for d in value.shape)


def _parse_mat_path(path: Path, spec: str) -> tuple[str, list[tuple[str, Any]]]:
    """Parse ``SD1.signals(2).values`` / ``Pitch_char[:,0]`` into a name and access steps.

    Steps are ``("field", name)`` or ``("index", [int | None, ...])`` with 0-based ints and
    None for ``:``.  Parentheses are MATLAB 1-based, brackets Python 0-based.
    """
    match = _MAT_NAME.match(spec)
    if match is None:
        raise LogConfigError(f"bad .mat path {spec!r}: must start with a variable name", path=path)
    steps: list[tuple[str, Any]] = []
    pos = match.end()
    while pos < len(spec.rstrip()):
        token = _MAT_TOKEN.match(spec, pos)
        if token is None:
            raise LogConfigError(
                f"bad .mat path {spec!r} at character {pos + 1}: "
                "use .field, (k) 1-based or [k] 0-based indexing",
                path=path,
            )
        if token.group("field"):
            steps.append(("field", token.group("field")))
        else:
            one_based = token.group("paren") is not None
            body = token.group("paren") if one_based else token.group("bracket")
            steps.append(("index", _parse_indices(path, spec, body, one_based)))
        pos = token.end()
    return match.group("name"), steps


def _parse_indices(path: Path, spec: str, body: str, one_based: bool) -> list[int | None]:
    """Index list of one access step; negative and zero MATLAB indices are refused."""
    out: list[int | None] = []
    for item in body.split(","):
        item = item.strip()
        if item == ":":
            out.append(None)
            continue
        if not re.fullmatch(r"\d+", item):
            raise LogConfigError(
                f"bad index {item!r} in .mat path {spec!r}: use integers or ':'", path=path
            )
        k = int(item) - (1 if one_based else 0)
        if k < 0:
            raise LogConfigError(f"index 0 in .mat path {spec!r}: MATLAB indices start at 1",
                                 path=path)
        out.append(k)
    if not 1 <= len(out) <= 2:
        raise LogConfigError(f"use one or two indices in .mat path {spec!r}", path=path)
    return out


def _resolve_mat_path(path: Path, variables: Mapping[str, Any], spec: str) -> np.ndarray:
    """Follow a .mat path to a 1-D float array, with a precise message at the failing step."""
    name, steps = _parse_mat_path(path, spec)
    if name not in variables:
        raise LogFormatError(
            f"variable {name!r} (from {spec!r}) not in file; file contains: "
            f"{_describe_mat(variables)}",
            path=path,
            column=spec,
        )
    value: Any = variables[name]
    done = name
    for kind, arg in steps:
        if kind == "field":
            value = _mat_field(path, value, arg, done, spec)
            done += f".{arg}"
        else:
            value = _mat_index(path, value, arg, done, spec)
            done += "(" + ",".join(":" if k is None else str(k + 1) for k in arg) + ")"
    return _as_vector(path, value, spec)


def _mat_field(path: Path, value: Any, name: str, done: str, spec: str) -> Any:
    """Field access on a 1x1 struct; struct arrays must be indexed first (as in MATLAB)."""
    if not (isinstance(value, np.ndarray) and value.dtype.names):
        raise LogFormatError(f"{done} is not a struct, cannot take .{name} (in {spec!r})",
                             path=path, column=spec)
    if name not in value.dtype.names:
        raise LogFormatError(
            f"struct {done} has no field {name!r} (fields: {', '.join(value.dtype.names)})",
            path=path,
            column=spec,
        )
    if value.size != 1:
        raise LogFormatError(
            f"{done} is a {_shape(value)} struct array: index it, e.g. {done}(1).{name}",
            path=path,
            column=spec,
        )
    return value.flat[0][name]


def _mat_index(path: Path, value: Any, index: list[int | None], done: str, spec: str) -> Any:
    """Index a struct array (one linear MATLAB-order index) or a numeric/cell matrix."""
    if not isinstance(value, np.ndarray):
        raise LogFormatError(f"{done} cannot be indexed (in {spec!r})", path=path, column=spec)
    what = "signal index" if done.endswith(".signals") else "index"
    if value.dtype.names or value.dtype == object:
        if len(index) == 1 and index[0] is not None:
            flat = value.ravel(order="F")
            k = index[0]
            if k >= flat.size:
                raise LogFormatError(
                    f"{what} {k + 1} out of range for {done} ({_shape(value)}, "
                    f"1-based indices 1..{flat.size}) in {spec!r}",
                    path=path,
                    column=spec,
                )
            item = flat[k : k + 1].reshape(1, 1)
            return item if value.dtype.names else item.flat[0]
        if len(index) == 2 and None not in index:
            i, j = index
            if value.ndim != 2 or i >= value.shape[0] or j >= value.shape[1]:
                raise LogFormatError(
                    f"{what} ({i + 1},{j + 1}) out of range for {done} ({_shape(value)}) "
                    f"in {spec!r}",
                    path=path,
                    column=spec,
                )
            item = value[i : i + 1, j : j + 1]
            return item if value.dtype.names else item.flat[0]
        raise LogFormatError(f"select one element of {done} ({_shape(value)}) in {spec!r}",
                             path=path, column=spec)
    matrix = value if value.ndim == 2 else value.reshape(-1, 1)
    if len(index) == 1:
        matrix = matrix.reshape(-1, 1, order="F") if index[0] is not None else matrix
        index = [index[0], 0] if index[0] is not None else [None, None]
    selectors: list[Any] = []
    for axis, k in enumerate(index):
        if k is None:
            selectors.append(slice(None))
        elif k >= matrix.shape[axis]:
            raise LogFormatError(
                f"{what} {k + 1} (1-based) out of range for axis {axis + 1} of {done} "
                f"({_shape(value)}) in {spec!r}",
                path=path,
                column=spec,
            )
        else:
            selectors.append(slice(k, k + 1))
    return matrix[tuple(selectors)]


def _as_vector(path: Path, value: Any, spec: str) -> np.ndarray:
    """Numeric 1-D float64 data from a resolved path; matrices need a column selected."""
    if not isinstance(value, np.ndarray) or value.dtype.names or value.dtype == object:
        raise LogFormatError(f"{spec!r} is not a numeric array", path=path, column=spec)
    if not (np.issubdtype(value.dtype, np.number) or value.dtype == bool):
        raise LogFormatError(f"{spec!r} is not numeric ({value.dtype.name})", path=path,
                             column=spec)
    if np.iscomplexobj(value):
        raise LogFormatError(f"{spec!r} is complex-valued", path=path, column=spec)
    squeezed = np.squeeze(value)
    if squeezed.ndim > 1:
        raise LogFormatError(
            f"{spec!r} is a {_shape(value)} matrix: select one column, e.g. {spec}(:,1)",
            path=path,
            column=spec,
        )
    if squeezed.size == 0:
        raise LogFormatError(f"{spec!r} is empty", path=path, column=spec)
    return np.ascontiguousarray(np.atleast_1d(squeezed), dtype=np.float64)


def _mat_paths(variables: Mapping[str, Any], config: ExperimentConfig) -> dict[str, str]:
    """Channel -> .mat path: column_map first, then top-level variables named like a channel."""
    paths = dict(config.column_map)
    for channel in _ALL_NAMES:
        if channel not in paths and channel in variables:
            paths[channel] = channel
    if TIME not in paths:
        for spec in paths.values():
            root = _MAT_NAME.match(spec)
            name = root.group("name") if root else ""
            var = variables.get(name)
            if (
                isinstance(var, np.ndarray)
                and var.dtype.names
                and "time" in var.dtype.names
                and var.size == 1
                and np.size(var.flat[0]["time"]) > 0
            ):
                paths[TIME] = f"{name}.time"
                break
    return paths


def _read_mat(
    path: Path, fh: BinaryIO, head: bytes, config: ExperimentConfig, max_rows: int,
    required: tuple[str, ...],
) -> _RawLog:
    """Read channels from a .mat file through column_map paths (see ExperimentConfig)."""
    variables = _loadmat(path, fh, head)
    paths = _mat_paths(variables, config)
    listing = _describe_mat(variables)
    if not any(ch != TIME for ch in paths):
        raise LogFormatError(
            f"no channel mapping for this .mat file: give --map / sidecar \"column_map\" "
            f"(e.g. psi=SD1.signals(2).values); file contains: {listing}",
            path=path,
        )
    columns = {
        ch: _Column(values=_resolve_mat_path(path, variables, spec), where=spec, unit=None)
        for ch, spec in paths.items()
    }
    _check_required(path, config, set(paths), listing, required)
    lengths = {ch: col.values.size for ch, col in columns.items()}
    n_rows = lengths.get(TIME, max(lengths.values()))
    for ch, n in lengths.items():
        if n != n_rows:
            ref = columns[TIME].where if TIME in columns else "the other channels"
            raise LogFormatError(
                f"{ch} ({columns[ch].where}) has {n} samples but {ref} has {n_rows}",
                path=path,
                column=columns[ch].where,
            )
    if n_rows > max_rows:
        raise LogDataError(f"too many rows: {n_rows} samples exceed max_rows={max_rows}",
                           path=path)
    notes = [f"{ch} <- {col.where}" for ch, col in columns.items()]
    return _RawLog(columns=columns, n_rows=n_rows, first_line=None, notes=notes, listing=listing)
