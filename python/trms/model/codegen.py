"""Generate the C variable table, the parameter table of docs/parameters.md and the <ModelStructure> of
``modelDescription.xml`` from it (the FMU's documentation is :mod:`trms.model.documentation`).

The C side never spells a value reference, a default or a variable name by hand: it includes
``c_src/trms_vars.h`` / ``trms_vars.c`` written here. The generated files are committed so that
the FMU's ``sources/`` build without Python; ``tests/test_model_description.py`` regenerates
them and fails if they drifted from the XML.

The XML is data: an augmented FMU's modelDescription.xml carries fitted values and a provenance
naming the log it came from, and a path is whatever its owner typed. Nothing from it reaches the
generated C except through :func:`c_token`, which emits only identifiers of declared variables,
finite numbers, a checked GUID, and comment text that cannot end the comment or start a line.
Descriptions and provenances stay out of the C altogether (the XML and the HTML documentation
carry them). The Markdown table cells are escaped by :func:`trms.markup.md_cell`.
"""

from __future__ import annotations

import math
import re
import string
from pathlib import Path
from typing import Literal

from trms.errors import TrmsError
from trms.markup import md_cell
from trms.model import structure
from trms.model.description import (
    MODEL_DESCRIPTION,
    SOURCE_ROOT,
    STATE_NAMES,
    ModelDescriptionError,
    Variable,
    guid,
    variables,
)
from trms.resources import in_checkout

C_SRC = SOURCE_ROOT / "c_src"
HEADER = "/* Generated from modelDescription.xml by `python -m trms codegen`. Do not edit. */\n"


class CodegenError(TrmsError):
    """The generated files cannot be written here."""


_C_TYPES = {"Real": "double", "Integer": "int", "Boolean": "int"}
_KIND = {"Real": "TRMS_REAL", "Integer": "TRMS_INTEGER", "Boolean": "TRMS_BOOLEAN"}
_CAUSALITY = {"input": "TRMS_INPUT", "output": "TRMS_OUTPUT", "parameter": "TRMS_PARAMETER", "local": "TRMS_LOCAL"}

# ---- the one gate from XML data to C text ------------------------------------------------------

CKind = Literal["identifier", "real", "integer", "guid", "comment"]

_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_C_KEYWORDS = frozenset("""auto break case char const continue default do double else enum extern float for goto
if inline int long register restrict return short signed sizeof static struct switch typedef union unsigned
void volatile while _Bool _Complex _Imaginary""".split())
_GUID = re.compile(r"\{[0-9A-Fa-f]{8}-[0-9A-Fa-f]{4}-[0-9A-Fa-f]{4}-[0-9A-Fa-f]{4}-[0-9A-Fa-f]{12}\}")
#: repr() of a finite Python float: digits, one optional fraction, one optional exponent
_REAL = re.compile(r"-?[0-9]+(\.[0-9]+)?(e[+-][0-9]+)?")
_INT_MIN, _INT_MAX = -2**31, 2**31 - 1
#: Printable ASCII that can neither close a /* */ comment nor start one: no '*' at all, no
#: backslash (line splice), no quotes, no '?' (the C99 trigraph ??/ is a backslash), no '#'.
COMMENT_CHARACTERS = frozenset(string.ascii_letters + string.digits + " .,:;()[]+-=^_<>%/")
COMMENT_MAX = 120


def c_token(kind: CKind, value: object, declared: frozenset[str] = frozenset()) -> str:
    """The text that ``value`` may become in generated C, or ModelDescriptionError.

    * ``identifier``: ``[A-Za-z_][A-Za-z0-9_]*``, not a C keyword, and one of ``declared``;
    * ``real``: a finite float as ``repr`` prints it (round-trips like ``%.17g``);
    * ``integer``: a Python int within C's 32-bit int;
    * ``guid``: ``{8-4-4-4-12 hex digits}``;
    * ``comment``: printable ASCII from :data:`COMMENT_CHARACTERS` only (others become ``_``),
      no ``//``, at most :data:`COMMENT_MAX` characters: text for inside ``/* */``.
    """
    if kind == "identifier":
        return _identifier(value, declared)
    if kind == "real":
        return _real(value)
    if kind == "integer":
        return _integer(value)
    if kind == "guid":
        if isinstance(value, str) and _GUID.fullmatch(value):
            return value
        raise ModelDescriptionError(f"GUID {value!r} is not of the form {{xxxxxxxx-xxxx-xxxx-xxxx-xxxxxxxxxxxx}}")
    if kind == "comment":
        return _comment_text(str(value))
    raise ValueError(f"unknown kind {kind!r}")


def _identifier(value: object, declared: frozenset[str]) -> str:
    if not (isinstance(value, str) and _IDENTIFIER.fullmatch(value)) or value in _C_KEYWORDS:
        raise ModelDescriptionError(f"variable name {value!r} is not a C identifier")
    if value not in declared:
        raise ModelDescriptionError(f"{value!r} is not a declared variable")
    return value


def _real(value: object) -> str:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ModelDescriptionError(f"{value!r} is not a number")
    number = float(value)
    text = repr(number)
    if not math.isfinite(number) or not _REAL.fullmatch(text):
        raise ModelDescriptionError(f"{value!r} is not a finite number")
    return text


def _integer(value: object) -> str:
    if isinstance(value, bool) or not isinstance(value, int) or not _INT_MIN <= value <= _INT_MAX:
        raise ModelDescriptionError(f"{value!r} is not an integer within C's int")
    return str(value)


def _comment_text(text: str) -> str:
    out = "".join(c if c in COMMENT_CHARACTERS else "_" for c in text[:COMMENT_MAX])
    while "//" in out:
        out = out.replace("//", "/_")
    return out


def _declared(vs: tuple[Variable, ...]) -> frozenset[str]:
    names = [v.name for v in vs]
    if len(set(names)) != len(names):
        raise ModelDescriptionError("variable names must be unique")
    return frozenset(names)


def _c_literal(v: Variable) -> str:
    if v.type == "Real":
        return c_token("real", v.start)
    return c_token("integer", int(v.start))


def _c_bound(v: Variable, which: str) -> str:
    """A min or max of the bounds table; +-HUGE_VAL where the XML declares none."""
    value = v.min if which == "min" else v.max
    if value is None or v.type == "Boolean":
        return "-HUGE_VAL" if which == "min" else "HUGE_VAL"
    return c_token("real", value)


def _comment(v: Variable) -> str:
    """The unit of a parameter as a C comment (descriptions and provenances stay in the XML)."""
    return f" /* [{c_token('comment', v.unit)}] */" if v.unit else ""


def _by_causality(vs: tuple[Variable, ...], causality: str) -> list[Variable]:
    return [v for v in vs if v.causality == causality]


def _check_contiguous(vs: tuple[Variable, ...]) -> None:
    refs = [v.value_reference for v in vs]
    if refs != list(range(len(vs))):
        raise ValueError("value references must be 0..N-1 in file order; the C table indexes by them")


def render_header(vs: tuple[Variable, ...]) -> str:
    """The cffi-parsable part: enums and the parameter struct (no macros besides the guard)."""
    _check_contiguous(vs)
    declared = _declared(vs)

    def name(v: Variable) -> str:
        return c_token("identifier", v.name, declared)

    def number(k: int) -> str:
        return c_token("integer", k)

    inputs, outputs = _by_causality(vs, "input"), _by_causality(vs, "output")
    params = _by_causality(vs, "parameter")
    lines = [HEADER, "#ifndef TRMS_VARS_H", "#define TRMS_VARS_H", "", "#include <stddef.h>", ""]
    lines.append(f"enum {{ TRMS_N_VARS = {number(len(vs))}, TRMS_NU = {number(len(inputs))}, "
                 f"TRMS_NY = {number(len(outputs))} }};")
    lines.append("")
    lines.append("/* Value references: the index of the variable in modelDescription.xml. */")
    lines.append("typedef enum trms_vr {")
    lines += [f"    TRMS_VR_{name(v)} = {number(v.value_reference)}," for v in vs]
    lines.append("} trms_vr;\n")
    lines.append("/* Positions in the input vector u[] and the output vector y[]. */")
    lines.append("enum {")
    lines += [f"    TRMS_U_{name(v)} = {number(k)}," for k, v in enumerate(inputs)]
    lines += [f"    TRMS_Y_{name(v)} = {number(k)}," for k, v in enumerate(outputs)]
    lines.append("};\n")
    lines.append("/* Every parameter of the FMU; defaults in trms_default_params(), descriptions in")
    lines.append(" * modelDescription.xml. */")
    lines.append("typedef struct trms_params {")
    lines += [f"    {_C_TYPES[v.type]} {name(v)};{_comment(v)}" for v in params]
    lines.append("} trms_params;\n")
    lines.append("typedef enum trms_kind { TRMS_REAL = 0, TRMS_INTEGER = 1, TRMS_BOOLEAN = 2 } trms_kind;")
    lines.append("typedef enum trms_causality { TRMS_INPUT = 0, TRMS_OUTPUT = 1, TRMS_PARAMETER = 2, TRMS_LOCAL = 3 } "
                 "trms_causality;")
    lines.append("")
    lines.append("typedef struct trms_var_info {")
    lines.append("    const char *name;")
    lines.append("    trms_kind kind;")
    lines.append("    trms_causality causality;")
    lines.append("    size_t index; /* byte offset in trms_params, position in u[] / y[], or for a local (a state")
    lines.append("                   * derivative) the position of its state in x[] and dx[] */")
    lines.append("    double min;   /* the min and max of modelDescription.xml; -HUGE_VAL, HUGE_VAL when */")
    lines.append("    double max;   /* it declares none (and for Booleans) */")
    lines.append("} trms_var_info;\n")
    lines.append("extern const trms_var_info trms_vars[TRMS_N_VARS];")
    lines.append("extern const char trms_guid[];")
    lines.append("void trms_default_params(trms_params *p);")
    lines.append("\n#endif")
    return "\n".join(lines) + "\n"


def _state_position(v: Variable, vs: tuple[Variable, ...]) -> int:
    """Where the state that local ``v`` is the derivative of sits in the state vector."""
    if v.type != "Real" or v.derivative is None or not 1 <= v.derivative <= len(vs):
        raise ModelDescriptionError(f"local {v.name!r} must be the derivative of a state (derivative=\"index\")")
    state = vs[v.derivative - 1].name
    if state not in STATE_NAMES:
        raise ModelDescriptionError(f"{v.name!r} is the derivative of {state!r}, which is not a state")
    return STATE_NAMES.index(state)


def _info_row(v: Variable, vs: tuple[Variable, ...], inputs: list[str], outputs: list[str],
              declared: frozenset[str]) -> str:
    name = c_token("identifier", v.name, declared)
    if v.causality == "parameter":
        index = f"offsetof(trms_params, {name})"
    elif v.causality == "input":
        index = c_token("integer", inputs.index(v.name))
    elif v.causality == "local":
        index = c_token("integer", _state_position(v, vs))
    else:
        index = c_token("integer", outputs.index(v.name))
    return (f'    {{"{name}", {_KIND[v.type]}, {_CAUSALITY[v.causality]}, {index}, '
            f'{_c_bound(v, "min")}, {_c_bound(v, "max")}}},')


def render_source(vs: tuple[Variable, ...], model_guid: str) -> str:
    declared = _declared(vs)
    inputs = [v.name for v in _by_causality(vs, "input")]
    outputs = [v.name for v in _by_causality(vs, "output")]
    lines = [HEADER, "#include <math.h>", "", '#include "trms_vars.h"', "",
             f'const char trms_guid[] = "{c_token("guid", model_guid)}";', ""]
    lines.append("const trms_var_info trms_vars[TRMS_N_VARS] = {")
    lines += [_info_row(v, vs, inputs, outputs, declared) for v in vs]
    lines.append("};\n")
    lines.append("void trms_default_params(trms_params *p)")
    lines.append("{")
    lines += [f"    p->{c_token('identifier', v.name, declared)} = {_c_literal(v)};"
              for v in _by_causality(vs, "parameter")]
    lines.append("}")
    return "\n".join(lines) + "\n"


# ---- the parameter table of docs/parameters.md -------------------------------------------------


def range_text(v: Variable) -> str:
    """The declared [min, max] of a variable, empty when it has none."""
    if v.min is None and v.max is None:
        return ""
    lo = "-inf" if v.min is None else f"{v.min:g}"
    hi = "inf" if v.max is None else f"{v.max:g}"
    return f"[{lo}, {hi}]"


def render_parameter_table(vs: tuple[Variable, ...]) -> str:
    """The parameter table of docs/parameters.md (a test checks the file carries exactly this)."""
    rows = ["| parameter | default | range | unit | description | provenance |", "|---|---|---|---|---|---|"]
    declared = _declared(vs)
    for v in vs:
        if v.causality == "parameter":
            cells = [str(v.start), range_text(v), v.unit or "", v.description, v.provenance or ""]
            name = f"`{c_token('identifier', v.name, declared)}`"
            rows.append("| " + " | ".join([name, *map(md_cell, cells)]) + " |")
    return "\n".join(rows) + "\n"


PARAMETER_TABLE = SOURCE_ROOT / "docs" / "parameters.md"
_TABLE_BEGIN, _TABLE_END = "<!-- parameter-table:begin -->\n", "<!-- parameter-table:end -->"


def _docs_with_table(table: str) -> str:
    text = PARAMETER_TABLE.read_text()
    head, sep, rest = text.partition(_TABLE_BEGIN)
    _, sep2, tail = rest.partition(_TABLE_END)
    if not sep or not sep2:
        raise ValueError(f"{PARAMETER_TABLE} lacks the {_TABLE_BEGIN.strip()} / {_TABLE_END} markers")
    return head + _TABLE_BEGIN + table + _TABLE_END + tail


def model_description_text(path: Path = MODEL_DESCRIPTION) -> str:
    """The XML with its <ModelStructure> generated from :mod:`trms.model.structure`."""
    text = path.read_text(encoding="utf-8")
    head, sep, rest = text.partition("  <ModelStructure>")
    _, sep2, tail = rest.partition("  </ModelStructure>")
    if not sep or not sep2:
        raise ModelDescriptionError(f"{path} has no <ModelStructure> element to regenerate")
    return head + structure.render_model_structure(variables(path)) + tail


def generated_files(path: Path = MODEL_DESCRIPTION) -> dict[Path, str]:
    """Every generated file with its content; the source of both `write` and the drift test.
    The documentation's table exists only in a checkout (an installed package has no docs)."""
    vs = variables(path)
    files = {
        C_SRC / "trms_vars.h": render_header(vs),
        C_SRC / "trms_vars.c": render_source(vs, guid(path)),
    }
    if in_checkout():
        files[PARAMETER_TABLE] = _docs_with_table(render_parameter_table(vs))
        files[path] = model_description_text(path)
    return files


def stale_files(path: Path = MODEL_DESCRIPTION) -> list[Path]:
    return [target for target, text in generated_files(path).items()
            if not target.exists() or target.read_text() != text]


def write(path: Path = MODEL_DESCRIPTION) -> list[Path]:
    """Regenerate the stale files; only in a checkout (an installed package is never written to)."""
    if not in_checkout():
        raise CodegenError("codegen regenerates a checkout's files: run it in a clone of the repository")
    files = generated_files(path)
    stale = stale_files(path)
    for target in stale:
        target.write_text(files[target], encoding="utf-8")
    return stale
