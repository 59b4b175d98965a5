"""The command lines: the product's commands, the development tools behind their own entry point,
and a tool whose extra is missing named in one line."""

from __future__ import annotations

import subprocess
import sys

import pytest

from trms.tools import COMMANDS
from trms.tools import __main__ as tools_cli


def test_product_help_lists_the_user_commands_and_points_to_the_tools() -> None:
    proc = subprocess.run([sys.executable, "-m", "trms", "--help"], capture_output=True, text=True)
    assert proc.returncode == 0
    for command in ("build", "demo", "params", "diagnose", "calibrate-tras", "design", "synth", "codegen"):
        assert command in proc.stdout
    assert "development tools" in proc.stdout


def test_tools_entry_point_lists_its_commands() -> None:
    proc = subprocess.run([sys.executable, "-m", "trms.tools"], capture_output=True, text=True)
    assert proc.returncode == 2 and all(c in proc.stderr for c in COMMANDS)


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_each_tool_parses_its_options_through_the_product_cli(command: str) -> None:
    proc = subprocess.run([sys.executable, "-m", "trms", command, "--help"], capture_output=True, text=True)
    assert proc.returncode == 0 and proc.stdout.startswith(f"usage: trms {command}")


def test_missing_dev_extra_is_one_line(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    def no_hypothesis(name: str):  # type: ignore[no-untyped-def]
        raise ModuleNotFoundError("No module named 'hypothesis'", name="hypothesis")

    monkeypatch.setattr(tools_cli.importlib, "import_module", no_hypothesis)
    assert tools_cli.main(["fuzz", "--examples", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["trms fuzz: error: trms fuzz needs hypothesis: pip install 'trms[dev]'"]
