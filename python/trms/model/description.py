"""Read ``modelDescription.xml``, the single source of truth for variables and defaults.

Everything the Python side knows about a variable (value reference, causality, unit, start
value, provenance) comes from here; the C side gets the same facts through the header that
:mod:`trms.model.codegen` generates from the same file.
"""

from __future__ import annotations

import functools
import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from trms.errors import TrmsError
from trms.resources import source_root

#: The folder with modelDescription.xml, CMakeLists.txt and c_src/ (:mod:`trms.resources`).
SOURCE_ROOT = source_root()
MODEL_DESCRIPTION = SOURCE_ROOT / "modelDescription.xml"

#: A value of an FMU variable, and values by variable name (parameters, start values): the one
#: mapping type of the project; a function that builds values returns a ``dict[str, Value]``.
Value = float | int | bool
Values = Mapping[str, Value]

#: Order of the continuous states in every state vector of the project (C core, NumPy, FMU state).
STATE_NAMES = ("psi", "phi", "psi_dot", "phi_dot", "omega_m", "omega_t")
INPUT_NAMES = ("u_m", "u_t")


class ModelDescriptionError(TrmsError, RuntimeError):
    """``modelDescription.xml`` is missing or inconsistent."""


@dataclass(frozen=True)
class Variable:
    name: str
    value_reference: int
    type: str  # "Real", "Integer" or "Boolean"
    causality: str
    variability: str
    unit: str | None
    display_unit: str | None
    start: float | int | bool | None
    min: float | None
    max: float | None
    description: str
    provenance: str | None
    derivative: int | None = None  # the 1-based index of the state this variable is the derivative of


def _parse_start(type_name: str, text: str | None) -> float | int | bool | None:
    if text is None:
        return None
    if type_name == "Real":
        return float(text)
    if type_name == "Integer":
        return int(text)
    if type_name == "Boolean":
        return text == "true"
    raise ModelDescriptionError(f"unsupported variable type {type_name!r}")


def _optional_float(text: str | None) -> float | None:
    return None if text is None else float(text)


def _variable(sv: ET.Element) -> Variable:
    type_elem = next(child for child in sv if child.tag in ("Real", "Integer", "Boolean"))
    prov = sv.find("Annotations/Tool[@name='trms']/Provenance")
    return Variable(
        name=sv.attrib["name"],
        value_reference=int(sv.attrib["valueReference"]),
        type=type_elem.tag,
        causality=sv.attrib.get("causality", "local"),
        variability=sv.attrib.get("variability", "continuous"),
        unit=type_elem.attrib.get("unit"),
        display_unit=type_elem.attrib.get("displayUnit"),
        start=_parse_start(type_elem.tag, type_elem.attrib.get("start")),
        min=_optional_float(type_elem.attrib.get("min")),
        max=_optional_float(type_elem.attrib.get("max")),
        description=sv.attrib.get("description", ""),
        provenance=None if prov is None else prov.attrib["source"],
        derivative=None if "derivative" not in type_elem.attrib else int(type_elem.attrib["derivative"]),
    )


@functools.lru_cache(maxsize=None)
def _read(path: Path) -> tuple[ET.Element, tuple[Variable, ...]]:
    if not path.is_file():
        raise ModelDescriptionError(f"{path} not found; run from a checkout of the trms repository")
    root = ET.parse(path).getroot()
    variables = tuple(_variable(sv) for sv in root.iter("ScalarVariable"))
    return root, variables


def variables(path: Path = MODEL_DESCRIPTION) -> tuple[Variable, ...]:
    """All scalar variables, in file order (which is also value-reference order)."""
    return _read(path)[1]


def variable(name: str, path: Path = MODEL_DESCRIPTION) -> Variable:
    for v in variables(path):
        if v.name == name:
            return v
    raise KeyError(f"no variable named {name!r} in {path}")


def guid(path: Path = MODEL_DESCRIPTION) -> str:
    return _read(path)[0].attrib["guid"]


def default_experiment(path: Path = MODEL_DESCRIPTION) -> dict[str, float]:
    elem = _read(path)[0].find("DefaultExperiment")
    return {} if elem is None else {k: float(v) for k, v in elem.attrib.items()}


def parameters(path: Path = MODEL_DESCRIPTION) -> tuple[Variable, ...]:
    return tuple(v for v in variables(path) if v.causality == "parameter")


def default_parameters(path: Path = MODEL_DESCRIPTION) -> dict[str, float | int | bool]:
    """Start values of every parameter, keyed by name (Table 1/2 defaults and solver settings)."""
    return {v.name: v.start for v in parameters(path) if v.start is not None}


def physical_bounds(path: Path = MODEL_DESCRIPTION) -> dict[str, tuple[float, float]]:
    """``(min, max)`` of every Real and Integer parameter, +-inf where the XML declares none: the
    physics' signs and ranges, which the FMU enforces when a value is set (never plausibility)."""
    return {v.name: (-math.inf if v.min is None else v.min, math.inf if v.max is None else v.max)
            for v in parameters(path) if v.type != "Boolean"}


#: The FMU's outputs in value-reference order (the C output vector y[] has the same order).
OUTPUT_NAMES = tuple(v.name for v in variables() if v.causality == "output")
