"""Write an augmented FMU: the trms FMU with start values carrying fitted parameters.

An augmented model differs from the reference one only in start values (the fitted nominal
parameters, the accepted effects' parameters and the log's initial state). FMI requires an FMU
to hold its declared start values after fmi2Instantiate, so the augmented FMU carries them twice:
as start values of its modelDescription.xml (with its own GUID, derived from its content; each
changed parameter's provenance says where it came from), and in ``resources/start_values.txt``,
which the binary reads at fmi2Instantiate (``c_src/trms_resources.h``). The binaries and sources
are the base FMU's, copied: nothing is compiled, so augmentation needs no compiler and gives an
FMU for every platform the base FMU ships. The start-value file names the augmented GUID and the
base binary's GUID and ends with an FNV-1a checksum; the binary accepts the augmented GUID only
with a file that matches it, its own GUID and its checksum, and applies it all or nothing.
"""

from __future__ import annotations

import math
import tempfile
import uuid
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Mapping
from pathlib import Path

from trms.errors import TrmsError
from trms.markup import visible
from trms.model import codegen
from trms.model.description import MODEL_DESCRIPTION, default_parameters, guid, parameters
from trms.runtime.binding import fnv1a
from trms.runtime.builder import FMU_PATH, ensure_built, pack_members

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


START_VALUES = "resources/start_values.txt"


def start_values_text(xml: Path, base_guid: str) -> str:
    """resources/start_values.txt for the augmented XML: every parameter whose start value
    differs from the base default, each name and number through :func:`codegen.c_token` (the C
    reader parses them), then the checksum line (FNV-1a 64, as c_src/trms_resources.c computes it)."""
    defaults = default_parameters()
    declared = frozenset(defaults)
    lines = ["trms-start-values 1", f"guid {codegen.c_token('guid', guid(xml))}",
             f"base {codegen.c_token('guid', base_guid)}"]
    for v in parameters(xml):
        if v.start == defaults.get(v.name):
            continue
        name = codegen.c_token("identifier", v.name, declared)
        if v.type == "Boolean":
            lines.append(f"{name} {'true' if v.start else 'false'}")
        else:
            lines.append(f"{name} {codegen.c_token('real' if v.type == 'Real' else 'integer', v.start)}")
    body = ("\n".join(lines) + "\n").encode("ascii")
    return body.decode("ascii") + f"checksum {fnv1a(body):016x}\n"


def _base_members(base: Path) -> dict[str, bytes]:
    """The base FMU's binaries and sources, byte for byte."""
    with zipfile.ZipFile(base) as zf:
        return {name: zf.read(name) for name in zf.namelist()
                if name.startswith(("binaries/", "sources/")) and not name.endswith("/")}


def write_augmented_fmu(values: Mapping[str, float | int | bool], source: str, target: Path,
                        base: Path = FMU_PATH, note: str = "") -> Path:
    """The augmented FMU at ``target``: the base FMU's binaries with new start values; ``note``
    is appended to the model's description (:func:`model_description_with`)."""
    if base == FMU_PATH:
        ensure_built()
    with zipfile.ZipFile(base) as zf:
        base_guid = ET.fromstring(zf.read("modelDescription.xml")).attrib["guid"]
    with tempfile.TemporaryDirectory() as tmp:
        xml = Path(tmp) / "modelDescription.xml"
        xml.write_text(model_description_with(values, source, note=note), encoding="utf-8")
        members: dict[str, Path | str | bytes] = {**_base_members(base), START_VALUES: start_values_text(xml, base_guid)}
        return pack_members(members, target, model_description=xml)
