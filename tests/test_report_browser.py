"""report.html in a real browser: headless Chromium (Debian's package) driven by playwright.

The page of the demo run must show every section and every plot (each image decoded, with a
non-zero natural size), log nothing to the console and make no request beyond its own file; a
screenshot is written under the test's temporary folder (and copied into ``$TRMS_TEST_ARTEFACTS``
when that is set). A report whose log name is markup must show the name as text and run nothing.

Chromium is found as ``$TRMS_CHROMIUM``, else ``chromium`` on the PATH (``.ci/run`` installs it).
Without it, or without playwright, the tests skip, except under CI (``CI`` set), where they fail.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from trms.data import synth

pytestmark = pytest.mark.browser

SECTIONS = ("verdict", "metrics", "effects", "alternatives", "refit", "candidates", "plots", "notes")
#: A log name that is markup, a script, quotes and non-ASCII at once (the kinds of tests/hostile_paths.py;
#: no slash, which would make it a path).
HOSTILE_NAME = "run<script>window.pwned=1;<img src=x onerror=alert(1)>\"'`ψ°&amp;.csv"


def _chromium() -> str:
    found = os.environ.get("TRMS_CHROMIUM") or shutil.which("chromium") or shutil.which("chromium-browser")
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        found = None
    if found is None:
        message = "needs playwright and Chromium (apt-get install chromium; .ci/run installs both)"
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)
    return found


@dataclass
class Visit:
    """A page opened in the browser, with everything it logged and requested."""

    page: object
    console: list[str] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)
    requests: list[str] = field(default_factory=list)
    dialogs: list[str] = field(default_factory=list)


@pytest.fixture(scope="module")
def browser() -> Iterator[object]:
    executable = _chromium()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        # --no-sandbox: CI runs as root, where Chromium's sandbox refuses to start
        b = p.chromium.launch(executable_path=executable, headless=True, args=["--no-sandbox"])
        yield b
        b.close()


def visit(browser, page_path: Path) -> Visit:
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    v = Visit(page)
    page.on("console", lambda m: v.console.append(f"{m.type}: {m.text}"))
    page.on("pageerror", lambda e: v.errors.append(str(e)))
    page.on("request", lambda r: v.requests.append(r.url))
    page.on("dialog", lambda d: (v.dialogs.append(d.message), d.dismiss()))
    page.goto(page_path.resolve().as_uri(), wait_until="load")
    return v


def test_demo_report_renders_every_section_and_plot(browser, demo_report, tmp_path: Path) -> None:
    out, report = demo_report
    v = visit(browser, out / "report.html")
    page = v.page
    for section in SECTIONS:
        box = page.locator(f"section#{section}")
        assert box.is_visible(), section
        assert len(box.inner_text().strip()) > len(section), section
    images = page.evaluate("Array.from(document.images).map(i => [i.complete, i.naturalWidth, i.naturalHeight])")
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert len(images) == len(pngs) == 5
    assert all(done and w > 100 and h > 100 for done, w, h in images), images
    assert "pitch_quadratic_drag" in page.locator("section#effects").inner_text()
    assert "±" in page.locator("section#effects").inner_text()
    assert page.locator("section#candidates tr").count() == len(report["candidates"]) + 1
    assert v.console == [] and v.errors == [] and v.dialogs == []
    assert v.requests == [(out / "report.html").resolve().as_uri()]
    shot = tmp_path / "report.png"
    page.screenshot(path=str(shot), full_page=True)
    assert shot.stat().st_size > 50_000
    artefacts = os.environ.get("TRMS_TEST_ARTEFACTS")
    if artefacts:
        Path(artefacts).mkdir(parents=True, exist_ok=True)
        shutil.copy(shot, Path(artefacts) / "demo_report.png")
    page.close()


@pytest.fixture(scope="module")
def hostile_report(built, tmp_path_factory) -> Path:
    """The first 20 s of the demo log under a name that is markup; one round of discovery."""
    folder = tmp_path_factory.mktemp("hostile")
    lines = synth.default_log_path().read_text().splitlines()
    log = folder / HOSTILE_NAME
    log.write_text("\n".join(lines[:2002]) + "\n", encoding="utf-8")
    out = folder / "out"
    proc = subprocess.run([sys.executable, "-m", "trms", "diagnose", str(log), "--out", str(out), "--max-effects", "1"],
                          check=False, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return out


def test_a_log_named_like_markup_is_shown_as_text_and_runs_nothing(browser, hostile_report: Path) -> None:
    v = visit(browser, hostile_report / "report.html")
    page = v.page
    assert HOSTILE_NAME in page.locator("h1").inner_text()
    assert HOSTILE_NAME in page.title()
    assert page.evaluate("window.pwned === undefined")
    assert page.locator("script").count() == 0
    assert page.locator("img").count() == len(list(hostile_report.glob("*.png")))
    assert v.console == [] and v.errors == [] and v.dialogs == []
    assert all(url.startswith("file:") for url in v.requests)
    md = (hostile_report / "report.md").read_text(encoding="utf-8")
    assert "<script>" not in md and "<img" not in md.replace("![", "") and "ψ°" in md
    page.close()
