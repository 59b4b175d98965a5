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
import unicodedata

#: Characters that start inline Markdown (emphasis, code, links, tables, strike-through); block
#: markup (headings, lists) only starts a line, and md_text is never placed at a line's start.
_MD_SPECIAL = re.compile(r"([\\`*_\[\]|~])")


#: Unicode categories shown as escapes: controls (C0, DEL, C1), format characters (e.g. the
#: bidirectional overrides that reorder what a terminal shows), surrogates, unassigned code
#: points and the line and paragraph separators (str.splitlines breaks lines at them).
_UNSAFE_CATEGORIES = frozenset({"Cc", "Cf", "Cs", "Cn", "Zl", "Zp"})
_SHORT_ESCAPES = {"\n": "\\n", "\r": "\\r", "\t": "\\t"}


def _escape_char(char: str) -> str:
    """One character as shown: itself if printable, else a Python-style escape."""
    code = ord(char)
    if 0xDC80 <= code <= 0xDCFF:  # an undecodable byte kept by os.fsdecode (surrogateescape)
        return f"\\x{code - 0xDC00:02x}"
    if char in _SHORT_ESCAPES:
        return _SHORT_ESCAPES[char]
    if unicodedata.category(char) not in _UNSAFE_CATEGORIES:
        return char
    if code < 0x100:
        return f"\\x{code:02x}"
    return f"\\u{code:04x}" if code < 0x10000 else f"\\U{code:08x}"


def visible(text: str) -> str:
    """``text`` with control and other invisible characters as escapes (one line, safe to print)."""
    return text if text.isprintable() else "".join(map(_escape_char, text))


def display(path: str | bytes | os.PathLike[str] | os.PathLike[bytes]) -> str:
    """A path (or any text) as one printable line: printable characters (non-ASCII, ``*/``,
    quotes, ``<>&``) as they are; control and format characters and bytes that are not valid in
    the file system encoding as escapes (``\\n``, ``\\x1b``, ``\\xff``, ``\\u202e``); a backslash as
    ``\\\\``, so that the rendering is unambiguous. Ordinary paths are returned unchanged."""
    text = os.fsdecode(path)
    if text.isprintable() and "\\" not in text:
        return text
    return "".join("\\\\" if c == "\\" else _escape_char(c) for c in text)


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
