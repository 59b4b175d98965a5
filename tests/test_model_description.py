"""modelDescription.xml is the single source of truth: the C table, the defaults and the
FMU's source list must agree with it, and every variable carries what a user needs."""

from __future__ import annotations

import math
import re

import pytest

from trms.model import codegen, documentation
from trms.model.description import SOURCE_ROOT, STATE_NAMES, default_parameters, parameters, variables
from trms.runtime import core

REQUIRED_PARAMETERS = """I_m1 I_t1 I_psi I_phi I_c f_vpsi f_cpsi f_vphi f_cphi f_vm f_vt C_Tm_pos C_Tm_neg
C_Rm_pos C_Rm_neg C_Qm_pos C_Qm_neg C_Tt_pos C_Tt_neg C_Rt C_Qt C_c phi_0 G_c G_s H_c H_s l_m l_t R_m R_t
k_vm k_vt k_tm k_tt k_um k_ut u_max psi_start phi_start psi_dot_start phi_dot_start omega_m_start
omega_t_start rel_tol abs_tol""".split()
OUTPUT_UNITS = {"psi": "rad", "phi": "rad", "psi_dot": "rad/s", "phi_dot": "rad/s", "omega_m": "rad/s",
                "omega_t": "rad/s", "i_m": "A", "i_t": "A"}


def test_generated_c_matches_xml() -> None:
    for path, text in codegen.generated_files().items():
        assert path.read_text() == text, f"{path.name} is stale: run `python -m trms codegen`"


def test_c_table_matches_every_variable(built) -> None:
    ffi, lib = core.library()
    kinds = {"Real": lib.TRMS_REAL, "Integer": lib.TRMS_INTEGER, "Boolean": lib.TRMS_BOOLEAN}
    causalities = {"input": lib.TRMS_INPUT, "output": lib.TRMS_OUTPUT, "parameter": lib.TRMS_PARAMETER,
                   "local": lib.TRMS_LOCAL}
    assert lib.TRMS_N_VARS == len(variables())
    for v in variables():
        row = lib.trms_vars[v.value_reference]
        assert ffi.string(row.name).decode() == v.name
        assert row.kind == kinds[v.type]
        assert row.causality == causalities[v.causality]
        if v.causality == "local":  # a state derivative: its index is its state's position in x[]
            assert row.index == STATE_NAMES.index(variables()[v.derivative - 1].name), v.name


def test_c_bounds_table_equals_xml_min_max(built) -> None:
    """The compiled table the setters and trms_check_params use holds the XML's min and max."""
    _, lib = core.library()
    bounded = 0
    for v in variables():
        row = lib.trms_vars[v.value_reference]
        assert row.min == (-math.inf if v.min is None or v.type == "Boolean" else v.min), v.name
        assert row.max == (math.inf if v.max is None or v.type == "Boolean" else v.max), v.name
        bounded += v.min is not None or v.max is not None
    assert bounded >= 50


def test_start_values_lie_within_min_max() -> None:
    for v in parameters():
        if v.type != "Boolean":
            assert (v.min is None or v.min <= v.start) and (v.max is None or v.start <= v.max), v.name


def test_c_defaults_equal_xml_start_values(built) -> None:
    p = core.make_params()
    for name, start in default_parameters().items():
        assert getattr(p, name) == start, name


def test_guid_compiled_in(built) -> None:
    ffi, lib = core.library()
    from trms.model.description import guid

    assert ffi.string(lib.trms_guid).decode() == guid()


def test_required_names_units_and_documentation() -> None:
    by_name = {v.name: v for v in variables()}
    for name in REQUIRED_PARAMETERS:
        assert by_name[name].causality == "parameter", name
    assert {v.name for v in variables() if v.causality == "input"} == {"u_m", "u_t"}
    assert {v.name: v.unit for v in variables() if v.causality == "output"} == OUTPUT_UNITS
    for name in ("psi", "phi"):
        assert by_name[name].display_unit == "deg"
    for v in variables():
        assert v.description, f"{v.name} has no description"
    for v in parameters():
        assert v.provenance, f"{v.name} has no provenance"
        if v.type == "Real":
            assert v.unit, f"{v.name} has no unit"
    assert by_name["psi_start"].start == 0.0
    assert by_name["u_max"].start == 2.5


def test_source_files_match_cmake() -> None:
    """Both interfaces (<ModelExchange>, <CoSimulation>) list the same sources as CMake."""
    xml = (SOURCE_ROOT / "modelDescription.xml").read_text()
    blocks = re.findall(r"<SourceFiles>(.*?)</SourceFiles>", xml, re.DOTALL)
    cmake = (SOURCE_ROOT / "CMakeLists.txt").read_text()
    model_sources = re.search(r"set\(TRMS_MODEL_SOURCES(.*?)\)", cmake, re.S).group(1).split()
    assert len(blocks) == 2
    for block in blocks:
        listed = re.findall(r'<File name="([^"]+)"/>', block)
        assert sorted(listed) == sorted([s.removeprefix("c_src/") for s in model_sources] + ["fmi2Functions.c"])


@pytest.mark.parametrize("name", ["modelDescription.xml"])
def test_documentation_lists_every_variable(name: str) -> None:
    doc = documentation.render(variables())
    for v in variables():
        assert f"<td>{v.name}</td>" in doc
    assert "(26)" in doc and "(27)" in doc and "(30)" in doc


def test_params_from_geometry_cli_prints_json(capsys) -> None:
    import json

    from trms.cli import main

    assert main(["params", "--from-geometry"]) == 0
    derived = json.loads(capsys.readouterr().out)
    assert set(derived) == {"I_m1", "I_t1", "I_psi", "I_phi", "I_c", "G_c", "G_s", "H_c", "H_s", "psi_eq"}
