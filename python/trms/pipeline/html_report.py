"""``report.html``: the report (one log's, or several logs' joint one) as one self-contained page
(plots inlined as PNG data URIs, no script, a content security policy that forbids every
request), rendered by jinja2 with autoescape on, so text from the log (its name, column names,
notes) is always escaped. Both pages extend ``page.html.j2`` (the head, its policy and style)."""

from __future__ import annotations

import base64
import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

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


def _inlined(figures: Sequence[Mapping[str, str]], folder: Path) -> list[dict[str, str]]:
    """The figures with their PNG files read from ``folder`` as data URIs (``src``)."""
    return [{**f, "src": _data_uri(folder / f["file"]) if f.get("file") else ""} for f in figures]


def render(content: Content, folder: Path) -> str:
    """The page for ``content``, its figures read from ``folder`` and inlined."""
    return _environment().get_template("report.html.j2").render(
        c=replace(content, figures=_inlined(content.figures, folder)))


def render_joint(summary: Mapping[str, Any], tables: str, figures: Sequence[Mapping[str, str]], folder: Path) -> str:
    """The page of a joint diagnosis (:mod:`trms.pipeline.multilog`) from its report.json content."""
    def number(x: object) -> str:
        return f"{x:.4g}" if isinstance(x, (int, float)) and math.isfinite(x) else "-"

    logs = [{"log": g["log"], "own_verdict": g["own_verdict"], "own_effects": " + ".join(g["own_effects"]) or "-",
             "holdout": number(g["joint"]["holdout_noise_ratio"]),
             "consistent": "yes" if g["joint"]["consistent_with_noise"] else "no"} for g in summary["logs"]]
    sets = [{"names": " + ".join(s["names"]) or "nominal model", "pooled": number(s.get("pooled_holdout_noise_ratio")),
             "per_log": ", ".join(number(x["holdout_noise_ratio"]) for x in s.get("logs", []))}
            for s in summary["joint"]["sets"]]
    parameters = [{"name": n, "value": f"{v:.6g}", "se": number(summary["standard_errors"].get(n))}
                  for n, v in summary["parameters"].items()]
    content = {"logs": logs, "verdict": summary["verdict"], "statement": summary["statement"], "sets": sets,
               "parameters": parameters, "tables": tables, "notes": list(summary["notes"]),
               "figures": _inlined(figures, folder)}
    return _environment().get_template("joint.html.j2").render(c=content)
