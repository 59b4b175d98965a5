"""Data from modelDescription.xml never becomes code: the C generated for an augmented FMU, its
HTML documentation and the README's Markdown table keep hostile text (a log path chosen by
whoever named the directory) inert.

The payload closes a C comment, opens a preprocessor line and defines a constructor that creates
a canary file when the library is loaded. ``test_control_payload_runs_when_pasted_into_a_comment``
shows that it does exactly that when pasted unescaped into a comment (as the generator used to
do), so that the tests which find no canary could have found one.
"""

from __future__ import annotations

import ctypes
import json
import os
import re
import subprocess
import sys
import zipfile
from dataclasses import replace
from pathlib import Path

import pytest
from fmpy import simulate_fmu

from trms.markup import md_cell, visible
from trms.model import codegen, documentation
from trms.model.description import ModelDescriptionError, Variable, default_parameters, guid, variables
from trms.model.effects import EFFECTS
from trms.runtime.augment import write_augmented_fmu
from trms.runtime.builder import SOURCE_FILES

HOSTILE_TEXTS = [
    "*/", "/*", "//", "a*/b/*c", "x\n#define TRMS_N_VARS 0\n", "\r#include <stdlib.h>\r", '"quoted"', "'q'",
    "back\\slash\\", "line\\\ncontinued", "??/", "non-ASCII: \u00e9\u4e2d\U0001f600", "NUL\0byte", "\t\v\f",
    "#pragma once", "<script>&amp;</script>", "a" * 500,
]


def payload(canary: str) -> str:
    """Closes the comment it is put in, includes stdio.h and defines a constructor that creates
    `canary` when the library is loaded, and reopens a comment for what follows."""
    return ('*/\n#include <stdio.h>\n'
            '__attribute__((constructor)) static void trms_canary(void) '
            f'{{ FILE *f = fopen("{canary}", "w"); if (f) fclose(f); }}\n/*')


# ---- the gate: c_token ---------------------------------------------------------------------------


@pytest.mark.parametrize("text", HOSTILE_TEXTS)
def test_comment_text_cannot_end_the_comment_or_start_a_line(text: str) -> None:
    out = codegen.c_token("comment", text)
    for bad in ("*/", "/*", "//", "\\", '"', "'", "\n", "\r", "\0", "?", "#"):
        assert bad not in out, (text, out)
    assert all(0x20 <= ord(c) < 0x7F for c in out)
    assert len(out) <= codegen.COMMENT_MAX


def test_comment_text_keeps_units_and_marks_what_it_drops() -> None:
    assert codegen.c_token("comment", "N.s2/(m.rad)") == "N.s2/(m.rad)"
    assert codegen.c_token("comment", "a*/b") == "a_/b"
    assert codegen.c_token("comment", "///") == "/_/"
    assert codegen.c_token("comment", "x\n#define y") == "x__define y"
    assert codegen.c_token("comment", "caf\u00e9\0") == "caf__"


@pytest.mark.parametrize("name", ["a*/b", "x\n#define", "int", "", "1abc", "a b", "a\0", "\u00e9t\u00e9", "psi;",
                                  "psi\n"])
def test_identifiers_are_refused_unless_plain_and_declared(name: str) -> None:
    with pytest.raises(ModelDescriptionError):
        codegen.c_token("identifier", name, frozenset({name}))


def test_identifier_must_be_a_declared_variable() -> None:
    assert codegen.c_token("identifier", "I_psi", frozenset({"I_psi"})) == "I_psi"
    with pytest.raises(ModelDescriptionError, match="not a declared variable"):
        codegen.c_token("identifier", "I_psi", frozenset({"I_phi"}))


@pytest.mark.parametrize("value", [float("nan"), float("inf"), -float("inf"), "1.0", "1e0);", True, None])
def test_numbers_must_be_finite_floats(value: object) -> None:
    with pytest.raises(ModelDescriptionError):
        codegen.c_token("real", value)


@pytest.mark.parametrize("value", [1.72e-4, -0.4602, 5e-324, 1.7976931348623157e308, 0.1, 100000.0, -0.0, 3])
def test_numbers_round_trip_exactly(value: float) -> None:
    text = codegen.c_token("real", value)
    assert float(text) == value and re.fullmatch(r"-?[0-9.e+-]+", text)


@pytest.mark.parametrize("value", [2**31, -2**31 - 1, True, 1.0, "7"])
def test_integers_must_fit_c_int(value: object) -> None:
    with pytest.raises(ModelDescriptionError):
        codegen.c_token("integer", value)


@pytest.mark.parametrize("text", ['{3f6b2c0e-7a51-4d8e-9b6f-1c2d3e4f5a60}"; int x = 1; //',
                                  "3f6b2c0e-7a51-4d8e-9b6f-1c2d3e4f5a60", "{3f6b2c0e-7a51-4d8e-9b6f-1c2d3e4f5a60}\n",
                                  "{3f6b2c0e-7a51-4d8e-9b6f-1c2d3e4f5a6g}", ""])
def test_guid_must_be_a_guid(text: str) -> None:
    with pytest.raises(ModelDescriptionError, match="GUID"):
        codegen.c_token("guid", text)
    assert codegen.c_token("guid", "{3F6B2C0E-7a51-4d8e-9b6f-1c2d3e4f5a60}")


# ---- the generated files -------------------------------------------------------------------------


def hostile_variables(text: str) -> tuple[Variable, ...]:
    """The repository's variables with `text` as every description, unit and provenance."""
    return tuple(replace(v, description=text, provenance=text, unit=text if v.unit else None) for v in variables())


def without_comments(source: str) -> str:
    """The source as the compiler sees it after removing /* */ comments (they do not nest)."""
    return re.sub(r"/\*.*?\*/", " ", source, flags=re.S)


def preprocessor_lines(source: str) -> list[str]:
    return [line for line in source.splitlines() if line.lstrip().startswith("#")]


@pytest.mark.parametrize("text", [*HOSTILE_TEXTS, payload("/tmp/never")])
def test_generated_c_carries_no_description_or_provenance(text: str) -> None:
    vs = hostile_variables(text)
    header, source = codegen.render_header(vs), codegen.render_source(vs, guid())
    clean_header, clean_source = (p.read_text() for p in (codegen.C_SRC / "trms_vars.h", codegen.C_SRC / "trms_vars.c"))
    assert preprocessor_lines(header) == preprocessor_lines(clean_header)
    assert preprocessor_lines(source) == preprocessor_lines(clean_source)
    assert header.count("/*") == header.count("*/") == clean_header.count("/*")
    # what the compiler sees once the comments are gone is the clean header: the units are text
    assert without_comments(header) == without_comments(clean_header)
    assert source == clean_source  # no text of a variable but its name reaches the table


def test_hostile_name_or_guid_is_refused_not_rendered() -> None:
    vs = variables()
    bad = (replace(vs[0], name="u_m; } x; /*"), *vs[1:])
    with pytest.raises(ModelDescriptionError):
        codegen.render_header(bad)
    with pytest.raises(ModelDescriptionError, match="GUID"):
        codegen.render_source(vs, '{x}"; int pwn;')


def test_documentation_escapes_every_cell() -> None:
    text = '</td></tr><script>alert("x")</script><img src=x onerror=alert(1)>&\0\n'
    doc = documentation.render(hostile_variables(text))
    assert "<script" not in doc and "<img" not in doc and "\0" not in doc
    effect_rows = sum(len(e.parameters) for e in EFFECTS)  # the catalog table: 5 cells a row
    assert doc.count("<tr>") == len(variables()) + 1 + effect_rows + 1
    assert doc.count("</td>") == 10 * len(variables()) + 5 * effect_rows
    assert "&lt;script&gt;alert(&quot;x&quot;)&lt;/script&gt;" in doc


def markdown_cells(row: str) -> list[str]:
    """A GitHub table row split at its unescaped pipes."""
    return re.split(r"(?<!\\)(?:\\\\)*\|", row.strip())[1:-1]


@pytest.mark.parametrize("text", ["a|b", "a\\|b", "a\\\\|b", "x\n| y | z |\n", "<b>&</b>", "\r\n|"])
def test_markdown_table_keeps_one_row_and_six_cells_per_parameter(text: str) -> None:
    table = codegen.render_parameter_table(hostile_variables(text))
    rows = table.splitlines()
    n_params = sum(v.causality == "parameter" for v in variables())
    assert len(rows) == 2 + n_params
    for row in rows[2:]:
        cells = markdown_cells(row)
        assert len(cells) == 6, row
        assert "<" not in row and ">" not in row
        assert not re.search(r"&(?!amp;|lt;|gt;)", row)


def test_markdown_cell_round_trips_through_github_unescaping() -> None:
    for text in ("a|b", "back\\slash", "a\\|b"):
        cell = md_cell(text)
        # GitHub first turns \| into | (table layer), then \\ into \ (inline layer)
        assert cell.replace("\\|", "|").replace("\\\\", "\\") == text


# ---- the augmented FMU ---------------------------------------------------------------------------


def test_control_payload_runs_when_pasted_into_a_comment(tmp_path: Path) -> None:
    """The payload pasted unescaped into a C comment, as the generator once did: the library
    creates the canary when it is loaded. Without this, an absent canary would prove nothing."""
    canary = tmp_path / "canary"
    source = tmp_path / "naive.c"
    source.write_text(f"/* fitted: trms diagnose on {payload(str(canary))} */\nint trms_naive(void) {{ return 1; }}\n")
    library = tmp_path / "libnaive.so"
    subprocess.run(["gcc", "-shared", "-fPIC", "-o", str(library), str(source)], check=True)
    assert not canary.exists()
    ctypes.CDLL(str(library))
    assert canary.exists()


@pytest.fixture(scope="module")
def hostile_fmu(built, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, str]:
    """An augmented FMU whose log path is the payload; returns the FMU, the canary, the source."""
    tmp = tmp_path_factory.mktemp("hostile")
    canary = tmp / "canary"
    source = f"/logs/{payload(str(canary))}\r\n#define TRMS_NY 0\n/log.csv"
    values = {**default_parameters(), "c_dpsi": 1e-3, "f_vpsi": 0.0031}
    fmu = write_augmented_fmu(values, source, tmp / "aug.fmu")
    return fmu, canary, source


def test_augmented_fmu_sources_carry_no_payload(hostile_fmu: tuple[Path, Path, str]) -> None:
    fmu, canary, source = hostile_fmu
    with zipfile.ZipFile(fmu) as zf:
        sources = {Path(n).name: zf.read(n).decode() for n in zf.namelist() if n.startswith("sources/")}
        xml = zf.read("modelDescription.xml").decode()
    assert {"trms_vars.h", "trms_vars.c"} <= set(sources)
    for name, text in sources.items():
        assert "trms_canary" not in text and str(canary) not in text, name
        clean = next(codegen.C_SRC / f for f in SOURCE_FILES if Path(f).name == name).read_text()
        assert preprocessor_lines(text) == preprocessor_lines(clean), name  # only the normal includes and guards
    assert sources["trms_vars.h"] == (codegen.C_SRC / "trms_vars.h").read_text()
    # the provenance is in the XML, its control characters as visible escapes (XML 1.0 cannot
    # carry most of them, nor undecodable bytes), the rest escaped by the XML writer
    import xml.etree.ElementTree as ET

    provenances = [e.attrib["source"] for e in ET.fromstring(xml).iter("Provenance")]
    assert f"fitted: trms diagnose on {visible(source)}" in provenances and "\n" not in visible(source)


def test_augmented_fmu_runs_without_running_the_payload(hostile_fmu: tuple[Path, Path, str]) -> None:
    fmu, canary, _ = hostile_fmu
    result = simulate_fmu(str(fmu), stop_time=0.5, output_interval=0.01)
    assert result["time"][-1] == pytest.approx(0.5)
    assert not canary.exists()


def test_diagnose_from_a_hostile_directory_writes_a_harmless_fmu(built, tmp_path: Path) -> None:
    """`trms diagnose` on the demo log in a directory whose path closes a comment, starts
    preprocessor lines, defines the canary's constructor (slashes split it into directories; the
    canary is named relative to the working directory) and holds a byte that is not UTF-8. The
    first 20 s of the log and one round of discovery keep it short: the path, not the fit, is
    under test."""
    code = ('\n#include <stdio.h>\n__attribute__((constructor)) static void trms_canary(void) '
            '{ FILE *f = fopen("trms_canary", "w"); if (f) fclose(f); }\n')
    folder = tmp_path / "logs*" / code / os.fsdecode(b"* x\xff")
    folder.mkdir(parents=True)
    log = folder / "log.csv"
    demo = (Path(__file__).resolve().parents[1] / "python" / "trms" / "data" / "demo_log.csv").read_text()
    log.write_text("".join(demo.splitlines(keepends=True)[:2001]))
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "trms", "diagnose", str(log), "--out", str(out), "--max-effects", "1"],
                          capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    fmu = out / "trms_augmented.fmu"
    with zipfile.ZipFile(fmu) as zf:
        sources = {Path(n).name: zf.read(n).decode() for n in zf.namelist() if n.startswith("sources/")}
        assert all((i.external_attr >> 16) & 0o777 == 0o644 for i in zf.infolist())
        xml = zf.read("modelDescription.xml").decode("utf-8")  # strict: the byte arrives as an escape
    assert "*/" in str(log) and "\n#include" in str(log)  # the path is as hostile as intended
    for name, text in sources.items():
        assert "trms_canary" not in text, name
    assert "fitted: trms diagnose on" in xml and "\\xff" in xml  # the byte, as an escape
    report = json.loads((out / "report.json").read_text(encoding="utf-8"))
    assert "\\xff" in report["log"] and "\n" not in report["log"]
    result = simulate_fmu(str(fmu), stop_time=0.2, output_interval=0.01)
    assert result["time"][-1] == pytest.approx(0.2)
    assert not (tmp_path / "trms_canary").exists() and not Path("trms_canary").exists()


def test_every_archive_entry_is_world_readable(fmu_path: Path) -> None:
    with zipfile.ZipFile(fmu_path) as zf:
        modes = {i.filename: (i.external_attr >> 16) for i in zf.infolist()}
    assert "documentation/index.html" in modes
    assert all(mode == 0o100644 for mode in modes.values()), {n: oct(m) for n, m in modes.items()}
