"""Write an augmented FMU: the same binary, with start values carrying fitted parameters.

The FMU's behaviour is fixed by its binary and its parameters; an augmented model differs only in
start values (the fitted nominal parameters, the accepted effects' parameters and the log's
initial state), so it is the built ``trms.so`` packed with a modelDescription.xml whose
``start`` attributes are replaced. Each changed parameter's provenance says where it came from.
"""

from __future__ import annotations

import math
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from pathlib import Path

from .model_description import MODEL_DESCRIPTION, default_parameters
from .packaging import BUILD_DIR, BuildError, pack_fmu

FITTED_PROVENANCE = "fitted: trms diagnose on {source}"


class AugmentError(ValueError):
    """A value cannot be written as a start value (unknown name, wrong type, not finite)."""


def _start_text(type_name: str, value: float | int | bool, name: str) -> str:
    if type_name == "Boolean":
        return "true" if bool(value) else "false"
    if type_name == "Integer":
        return str(int(value))
    number = float(value)
    if not math.isfinite(number):
        raise AugmentError(f"fitted value of {name} is not finite: {value}")
    return repr(number)


def _set_provenance(sv: ET.Element, text: str) -> None:
    ann = sv.find("Annotations")
    if ann is None:
        ann = ET.SubElement(sv, "Annotations")
    tool = ann.find("Tool[@name='trms']")
    if tool is None:
        tool = ET.SubElement(ann, "Tool", name="trms")
    prov = tool.find("Provenance")
    if prov is None:
        prov = ET.SubElement(tool, "Provenance")
    prov.set("source", text)


def model_description_with(values: Mapping[str, float | int | bool], source: str,
                           template: Path = MODEL_DESCRIPTION) -> str:
    """The XML text with every parameter in ``values`` that differs from its default as start value."""
    tree = ET.parse(template)
    defaults = default_parameters(template)
    by_name = {sv.attrib["name"]: sv for sv in tree.getroot().iter("ScalarVariable")}
    for name, value in values.items():
        if name not in by_name or name not in defaults:
            raise AugmentError(f"{name} is not a parameter of the FMU")
        if value == defaults[name]:
            continue
        sv = by_name[name]
        type_elem = next(child for child in sv if child.tag in ("Real", "Integer", "Boolean"))
        type_elem.set("start", _start_text(type_elem.tag, value, name))
        _set_provenance(sv, FITTED_PROVENANCE.format(source=source))
    ET.indent(tree)
    return ET.tostring(tree.getroot(), encoding="unicode", xml_declaration=True) + "\n"


def write_augmented_fmu(values: Mapping[str, float | int | bool], source: str, target: Path,
                        build_dir: Path = BUILD_DIR) -> Path:
    binary = build_dir / "trms.so"
    if not binary.is_file():
        raise BuildError(f"{binary} not found: run `python3 build.py` first")
    with tempfile.TemporaryDirectory() as tmp:
        xml = Path(tmp) / "modelDescription.xml"
        xml.write_text(model_description_with(values, source))
        return pack_fmu(binary, target, model_description=xml)
