"""``report.html``: the report as one self-contained page (plots inlined as PNG data URIs, no
script, a content security policy that forbids every request), rendered by jinja2 with
autoescape on, so text from the log (its name, column names, notes) is always escaped."""

from __future__ import annotations

import base64
import functools
from dataclasses import replace
from pathlib import Path

import jinja2

from trms.markup import visible
from trms.pipeline.document import Content

TEMPLATES = Path(__file__).with_name("templates")


@functools.lru_cache(maxsize=1)
def _environment() -> jinja2.Environment:
    return jinja2.Environment(loader=jinja2.FileSystemLoader(TEMPLATES), autoescape=True,
                              undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True,
                              finalize=lambda v: visible(v) if isinstance(v, str) else v)


def _data_uri(path: Path) -> str:
    return "data:image/png;base64," + base64.b64encode(path.read_bytes()).decode("ascii")


def render(content: Content, folder: Path) -> str:
    """The page for ``content``, its figures read from ``folder`` and inlined."""
    figures = [{**f, "src": _data_uri(folder / f["file"]) if f["file"] else ""} for f in content.figures]
    return _environment().get_template("report.html.j2").render(c=replace(content, figures=figures))
