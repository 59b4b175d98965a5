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


def _is_control(ch: str) -> bool:
    """C0/C1 controls, DEL, lone surrogates (undecodable bytes of a file name) and the
    bidirectional and line-separator characters that could make text read other than it is."""
    code = ord(ch)
    return (code < 0x20 or code == 0x7F or 0x80 <= code < 0xA0 or 0xD800 <= code <= 0xDFFF
            or ch in "\u2028\u2029\u200e\u200f\u202a\u202b\u202c\u202d\u202e\u2066\u2067\u2068\u2069")


def _escape_control(ch: str) -> str:
    code = ord(ch)
    return repr(ch)[1:-1] if code > 0xFF or code < 0x20 or code == 0x7F else f"\\x{code:02x}"


def visible(text: str) -> str:
    """``text`` with every control character written as its escape (``\\n``, ``\\x1b``, ``\\udcff``)."""
    return "".join(_escape_control(ch) if _is_control(ch) else ch for ch in text)


def display(text: str | os.PathLike[str]) -> str:
    """``text`` as one printable terminal line: control characters as escapes and the backslash
    doubled, so that a newline in a file name cannot forge a second line and every escape is
    unambiguous."""
    return visible(os.fspath(text).replace("\\", "\\\\"))


def md_text(text: object) -> str:
    """Markdown (GitHub's, table cells included) that shows ``text`` literally, on one line:
    inline markup and ``|`` backslash-escaped, ``<`` ``>`` ``&`` as HTML entities (no raw HTML),
    control characters as visible escapes. Unescaping it gives back ``text`` (controls aside)."""
    escaped = _MD_SPECIAL.sub(r"\\\1", visible(str(text)))
    return escaped.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def md_cell(text: object) -> str:
    """A Markdown table cell: as :func:`md_text` (which already escapes ``|``)."""
    return md_text(text)


def md_code(text: object) -> str:
    """An inline code span that shows ``text`` literally, whatever backticks it holds."""
    body = visible(str(text))
    fence = "`" * (max((len(m) for m in re.findall(r"`+", body)), default=0) + 1)
    pad = " " if body.startswith("`") or body.endswith("`") else ""
    return f"{fence}{pad}{body}{pad}{fence}"


def html_text(text: object) -> str:
    """HTML text, safe in elements and attributes (quotes escaped), control characters as escapes."""
    return html.escape(visible(str(text)), quote=True)
