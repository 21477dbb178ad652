"""What the CLI's help and piped output tell a user (issue 21 §6): the formats and robots it takes, and
tables that keep their motion names when piped."""

from __future__ import annotations

import pytest

from cli import build_parser
from cli.common import PIPED_WIDTH, stdout_console


def _help(*args: str, capsys: pytest.CaptureFixture[str]) -> str:
    with pytest.raises(SystemExit):
        build_parser(args[0]).parse_args([*args, "--help"])
    return " ".join(capsys.readouterr().out.split())


@pytest.mark.parametrize("command", ["run", "cv", "submit"])
def test_the_pair_options_name_every_robot_found(command: str, capsys: pytest.CaptureFixture[str]) -> None:
    from engine.contract import robot_names

    text = _help(command, capsys=capsys)
    assert "any robot in 'imitate robots' (here " + ", ".join(robot_names()) in text
    assert "imitate robots add DIR" in text


def test_simulate_help_names_every_motion_it_plays(capsys: pytest.CaptureFixture[str]) -> None:
    text = _help("simulate", capsys=capsys)
    for what in (".RCB", "HOAP-2 .csv", "JSON", "NPZ", "NAME:ROBOT"):
        assert what in text


def test_export_help_names_npz(capsys: pytest.CaptureFixture[str]) -> None:
    assert "CSV, JSON or NPZ" in _help("export", capsys=capsys)


def test_a_piped_table_is_wide_enough_for_motion_names(capsys: pytest.CaptureFixture[str],
                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    from rich.table import Table

    monkeypatch.delenv("COLUMNS", raising=False)
    console = stdout_console()
    assert not console.is_terminal and console.width == PIPED_WIDTH
    t = Table("motion", *(f"column {i}" for i in range(8)))
    t.add_row("arm_raise_rotate_both_long_name", *("99.9 %" for _ in range(8)))
    console.print(t)
    assert "arm_raise_rotate_both_long_name" in capsys.readouterr().out
    monkeypatch.setenv("COLUMNS", "100")
    assert stdout_console().width == 100
