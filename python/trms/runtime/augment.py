"""Write an augmented FMU: the trms FMU with start values carrying fitted parameters.

An augmented model differs from the reference one only in start values (the fitted nominal
parameters, the accepted effects' parameters and the log's initial state). FMI requires an FMU
to hold its declared start values after fmi2Instantiate, and the C defaults are generated from
the XML (:mod:`trms.model.codegen`), so the augmented FMU is built the way the reference one is: an
augmented modelDescription.xml (with its own GUID, derived from its content), the variable table
generated from it, the same C sources, compiled by gcc. Each changed parameter's provenance says
where it came from.
"""

from __future__ import annotations

import math
import shutil
import tempfile
import uuid
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from pathlib import Path

from trms.errors import TrmsError
from trms.markup import visible
from trms.model import codegen
from trms.model.description import MODEL_DESCRIPTION, default_parameters, guid, variables
from trms.runtime.builder import SOURCE_FILES, compile_fmu_binary, pack_fmu

FITTED_PROVENANCE = "fitted: trms diagnose on {source}"


class AugmentError(TrmsError, ValueError):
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
                           template: Path = MODEL_DESCRIPTION, note: str = "") -> str:
    """The XML text with every parameter in ``values`` that differs from its default as start
    value; ``note`` (plain text, escaped by the XML writer) is appended to the model's description."""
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
        # the log's path is data: control characters and undecodable bytes as visible escapes,
        # the rest escaped by the XML writer
        _set_provenance(sv, FITTED_PROVENANCE.format(source=visible(source)))
    root = tree.getroot()
    if note:
        root.set("description", f"{root.get('description', '')} {visible(note)}".strip())
    root.set("guid", "{%s}" % uuid.uuid5(uuid.UUID(guid(template).strip("{}")), ET.tostring(root, encoding="unicode")))
    ET.indent(tree)
    return ET.tostring(root, encoding="unicode", xml_declaration=True) + "\n"


def _generated_sources(xml: Path, folder: Path) -> Path:
    """The FMU's C sources with the variable table generated from the augmented XML."""
    for name in SOURCE_FILES:
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(codegen.C_SRC / name, folder / name)
    vs = variables(xml)
    (folder / "trms_vars.h").write_text(codegen.render_header(vs))
    (folder / "trms_vars.c").write_text(codegen.render_source(vs, guid(xml)))
    return folder


def write_augmented_fmu(values: Mapping[str, float | int | bool], source: str, target: Path,
                        note: str = "") -> Path:
    with tempfile.TemporaryDirectory() as tmp:
        xml = Path(tmp) / "modelDescription.xml"
        xml.write_text(model_description_with(values, source, note=note), encoding="utf-8")
        sources = _generated_sources(xml, Path(tmp) / "sources")
        binary = compile_fmu_binary(sources, Path(tmp) / "trms.so")
        return pack_fmu(binary, target, model_description=xml, sources=sources)
