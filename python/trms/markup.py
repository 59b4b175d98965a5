"""Escaping writers for text that comes from data (file names, column names, notes).

Untrusted text reaches a terminal line, Markdown or HTML only through these functions:

- :func:`display`: one printable line; control characters and undecodable bytes become escapes,
  so a newline in a file name cannot forge a second output line;
- :func:`md_text` / :func:`md_cell`: Markdown that renders the text literally (no markup, no
  raw HTML, no table breaks);
- :func:`html_text`: HTML text and attribute content.
"""

from __future__ import annotations

import html
import os
import re

#: Characters that start inline Markdown (emphasis, code, links, tables, strike-through); block
#: markup (headings, lists) only starts a line, and md_text is never placed at a line's start.
_MD_SPECIAL = re.compile(r"([\\`*_\[\]|~])")


def display(text: str | os.PathLike[str]) -> str:
    """``text`` as one printable line: control characters, surrogate-escaped bytes and the
    backslash itself written as escapes (``\\n``, ``\\x1b``, ``\\udcff``)."""
    out = []
    for ch in os.fspath(text):
        code = ord(ch)
        if ch == "\\":
            out.append("\\\\")
        elif code < 0x20 or code == 0x7F or 0x80 <= code < 0xA0 or 0xD800 <= code <= 0xDFFF \
                or ch in "\u2028\u2029\u200e\u200f\u202a\u202b\u202c\u202d\u202e":
            out.append(repr(ch)[1:-1] if code > 0xFF or code < 0x20 or code == 0x7F else f"\\x{code:02x}")
        else:
            out.append(ch)
    return "".join(out)


def md_text(text: object) -> str:
    """Markdown that shows ``text`` literally, on one line: Markdown punctuation backslash-escaped,
    ``<`` ``>`` ``&`` as HTML entities (so no raw HTML), control characters escaped."""
    escaped = _MD_SPECIAL.sub(r"\\\1", display(str(text)))
    return escaped.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def md_cell(text: object) -> str:
    """A Markdown table cell: as :func:`md_text` (which already escapes ``|``)."""
    return md_text(text)


def md_code(text: object) -> str:
    """An inline code span that shows ``text`` literally, whatever backticks it holds."""
    body = display(str(text))
    fence = "`" * (max((len(m) for m in re.findall(r"`+", body)), default=0) + 1)
    pad = " " if body.startswith("`") or body.endswith("`") else ""
    return f"{fence}{pad}{body}{pad}{fence}"


def html_text(text: object) -> str:
    """HTML-escaped text (quotes included, so it is safe in attributes), control characters escaped."""
    return html.escape(display(str(text)), quote=True)
