"""The CLI's import boundary: the light commands (what the TUI polls) load neither MuJoCo nor numpy nor the
engine's heavy modules, and the parser is built from the one module that registers the command given."""

from __future__ import annotations

import argparse
import importlib
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import cli
from bench.bench_cli import COMMANDS as LIGHT_COMMANDS
from bench.bench_cli import make_db

HEAVY = ("mujoco", "numpy", "sqlite_utils", "rich", "textual")
"""Top-level packages a light command must not import."""
HEAVY_ENGINE = ("engine.sim", "engine.objectives", "engine.evolution", "engine.ga", "engine.jobspec",
                "engine.worker", "engine.daemon_worker", "motions.motion", "robots.spec")
"""Modules of ours that load numpy or MuJoCo."""

PROBE = """
import contextlib, io, json, sys
import cli
out = io.StringIO()
with contextlib.redirect_stdout(out):
    code = cli.main(sys.argv[1:])
heavy = sorted(m for m in sys.modules if m.split(".")[0] in {heavy!r} or m in {engine!r})
print(json.dumps({{"code": code, "stdout": out.getvalue(), "heavy": heavy}}))
"""


@pytest.fixture(scope="module")
def db(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("cli-imports") / "jobs.db"
    make_db(path, jobs=1)
    return path


def probe(db: Path, *args: str) -> dict:
    env = {**os.environ, "IMITATE_DB": str(db)}
    env.pop("IMITATE_HOST", None)
    code = PROBE.format(heavy=HEAVY, engine=HEAVY_ENGINE)
    p = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, env=env,
                       timeout=120)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("args", LIGHT_COMMANDS, ids=" ".join)
def test_light_commands_load_nothing_heavy(db: Path, args: tuple[str, ...]) -> None:
    r = probe(db, *args)
    assert r["code"] == 0
    assert r["heavy"] == [], f"imitate {' '.join(args)} loaded {r['heavy']}"
    json.loads(r["stdout"])  # and printed its JSON


def test_the_light_commands_print_what_they_did_before(db: Path) -> None:
    """The fast path gives the same answers as the full one (every module registered, engine loaded)."""
    for args in LIGHT_COMMANDS[:3]:
        light = json.loads(probe(db, *args)["stdout"])
        env = {**os.environ, "IMITATE_DB": str(db)}
        env.pop("IMITATE_HOST", None)
        code = ("import sys, engine.evolution, cli\n"
                "p = cli.build_parser()\n"
                "a = p.parse_args(sys.argv[1:])\n"
                "sys.exit(a.func(a))")
        p = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, env=env,
                           timeout=120)
        assert p.returncode == 0, p.stderr
        full = json.loads(p.stdout)
        if args[0] == "jobs":  # the ETA moves with the clock
            for row in (*light, *full):
                row.pop("eta_s")
        elif args[0] == "show":
            light.pop("eta_s")
            full.pop("eta_s")
        assert light == full


def test_building_the_whole_parser_loads_nothing_heavy() -> None:
    code = (f"import sys, cli\ncli.build_parser()\n"
            f"print(sorted(m for m in sys.modules if m.split('.')[0] in {HEAVY!r} or m in {HEAVY_ENGINE!r}))")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == "[]"


def _registered(module: str) -> list[str]:
    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers()
    importlib.import_module(f"cli.{module}").register(sub)
    return list(sub.choices)


def test_the_command_table_is_what_the_modules_register() -> None:
    registered = {cmd: mod for mod in cli.COMMAND_MODULES for cmd in _registered(mod)}
    assert registered == cli.COMMANDS
    assert list(registered) == list(cli.COMMANDS)  # --help lists them in the table's order


def test_a_mistyped_command_is_reported_with_every_command(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as e:
        cli.main(["jbos"])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "invalid choice: 'jbos'" in err and all(c in err for c in cli.COMMANDS)
