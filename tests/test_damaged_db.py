"""Damaged, empty, truncated and foreign database files: ``jobs``, ``show``, ``logs``, ``submit`` and
``daemon start`` answer with one line naming the file and what to do, never a traceback; a fuzz pass
(hypothesis) over truncations, flipped bytes, overwritten pages and zero-filled files does the same."""

from __future__ import annotations

import contextlib
import io
import os
import re
import sqlite3
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from cli import main
from db import Store, StoreError, database_error
from engine import daemon
from engine.evolution import Evolution
from engine.worker import run_job
from tests.conftest import synthetic_source
from tests.test_store import SPEC

PAGE = 4096


@pytest.fixture(scope="module")
def good_db(tmp_path_factory: pytest.TempPathFactory) -> bytes:
    """The bytes of a sound database with two jobs, a few generations and events, checkpointed into one
    file."""
    path = tmp_path_factory.mktemp("good") / "good.db"
    with Store(path) as s:
        a = s.create_job(SPEC.with_(generations=8).to_json())
        s.create_job(SPEC.with_(label="second").to_json())
        s.claim_job("w")
        assert run_job(s, a, "w", evolution=Evolution(SPEC.with_(generations=8), source=synthetic_source)
                       ).status == "done"
        s.log(a, "a message")
        s.conn.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    for suffix in ("-wal", "-shm"):
        with contextlib.suppress(FileNotFoundError):
            os.unlink(str(path) + suffix)
    data = path.read_bytes()
    assert len(data) >= 8 * PAGE
    return data


def run_cli(*args: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(list(args))
        except SystemExit as e:  # argparse
            code = int(e.code or 0)
    return code, out.getvalue(), err.getvalue()


def assert_one_line_or_ok(path: Path, code: int, err: str) -> None:
    assert "Traceback" not in err, err
    if code != 0:
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert code == 2 and len(lines) == 1 and lines[0].startswith("imitate: error: "), err
        assert str(path) in lines[0] or "database" in lines[0], err


def write(tmp: Path, name: str, data: bytes) -> Path:
    p = tmp / name
    for suffix in ("", "-wal", "-shm"):
        with contextlib.suppress(FileNotFoundError):
            os.unlink(str(p) + suffix)
    p.write_bytes(data)
    return p


def mutants(good: bytes) -> dict[str, bytes]:
    rng = np.random.default_rng(7)
    flipped = bytearray(good)
    for i in rng.integers(100, len(good), 40):
        flipped[i] ^= 0xFF
    page2 = bytearray(good)
    page2[PAGE:2 * PAGE] = bytes(rng.integers(0, 256, PAGE, dtype=np.uint8))
    header = bytearray(good)
    header[:16] = b"not sqlite at al"
    return {
        "empty": b"",
        "zeros": bytes(len(good)),
        "text": b"this is a shopping list\n" * 50,
        "truncated-half": good[: len(good) // 2],
        "truncated-header": good[:50],
        "truncated-one-page": good[:PAGE],
        "flipped-bytes": bytes(flipped),
        "random-page-2": bytes(page2),
        "bad-header": bytes(header),
    }


@pytest.mark.parametrize("kind", ["empty", "zeros", "text", "truncated-half", "truncated-header",
                                  "truncated-one-page", "flipped-bytes", "random-page-2", "bad-header"])
def test_every_command_answers_a_damaged_file_in_one_line(tmp_path: Path, good_db: bytes, kind: str):
    path = write(tmp_path, "bad.db", mutants(good_db)[kind])
    for args in (["jobs"], ["jobs", "--json"], ["show", "1"], ["logs", "1"], ["cancel", "2"],
                 ["submit", "stable", "--generations", "2", "--method", "similarity"]):
        code, _, err = run_cli(*args, "--db", str(path))
        assert_one_line_or_ok(path, code, err)
    if kind in ("text", "truncated-half", "truncated-header", "bad-header", "zeros"):
        code, _, err = run_cli("jobs", "--db", str(path))
        assert code == 2 and str(path) in err, err


def test_an_empty_file_is_not_taken_for_a_database_by_readers(tmp_path: Path):
    path = write(tmp_path, "empty.db", b"")
    code, _, err = run_cli("jobs", "--db", str(path))
    assert code == 2 and f"database {path} is empty, not an imitate database" in err, err


def test_another_programs_database_is_refused_not_migrated(tmp_path: Path):
    path = tmp_path / "other.db"
    conn = sqlite3.connect(path)
    conn.execute("CREATE TABLE recipes (name TEXT)")
    conn.commit()
    conn.close()
    for args in (["jobs"], ["submit", "stable", "--generations", "2", "--method", "similarity"]):
        code, _, err = run_cli(*args, "--db", str(path))
        assert code == 2 and "has other tables (recipes), not an imitate database" in err, err
    conn = sqlite3.connect(path)
    assert [r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")] == ["recipes"]
    conn.close()


def _damaged_only_quick_check_sees(tmp_path: Path, good: bytes) -> Path:
    """A copy of ``good`` with one page overwritten that opening and ``jobs`` do not notice but
    ``PRAGMA quick_check`` does."""
    rng = np.random.default_rng(3)
    for n in range(2, len(good) // PAGE):
        data = bytearray(good)
        data[n * PAGE:(n + 1) * PAGE] = bytes(rng.integers(0, 256, PAGE, dtype=np.uint8))
        path = write(tmp_path, "pages.db", bytes(data))
        try:
            with Store(path, readonly=True) as s:
                s.jobs()
                if s.quick_check():
                    return path
        except StoreError:
            continue
    raise AssertionError("no page found whose damage only quick_check reports")


def test_daemon_start_refuses_a_damaged_file_after_quick_check(tmp_path: Path, good_db: bytes):
    path = _damaged_only_quick_check_sees(tmp_path, good_db)
    with pytest.raises(daemon.DaemonError, match=r"is damaged \(PRAGMA quick_check: "):
        daemon.open_checked(path).close()
    r = subprocess.run([sys.executable, "-m", "cli", "daemon", "start", "--workers", "1", "--db", str(path)],
                       capture_output=True, text=True, timeout=120, env={**os.environ, "IMITATE_HOST": ""})
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and str(path) in lines[0] and "Traceback" not in r.stderr, r.stderr
    assert not daemon.status(path)["running"]
    sound = write(tmp_path, "sound.db", good_db)
    daemon.open_checked(sound).close()


COMMANDS: tuple[tuple[str, ...], ...] = (
    ("jobs",), ("jobs", "--json"), ("show", "1"), ("logs", "1"), ("cancel", "2"),
    ("submit", "stable", "--generations", "2", "--method", "similarity"))
"""Readers and writers: one rule for the file they are given (db/checked.py)."""


def _one_rule(path: Path, expect: str) -> None:
    """Every command and ``daemon start`` refuse ``path`` with one line containing ``expect``; nothing
    writes to it."""
    before = path.read_bytes()
    for args in COMMANDS:
        code, _, err = run_cli(*args, "--db", str(path))
        assert code == 2 and expect in err and str(path) in err, (args, err)
        assert_one_line_or_ok(path, code, err)
    with pytest.raises(daemon.DaemonError, match=re.escape(expect)):
        daemon.open_checked(path).close()
    assert path.read_bytes() == before


def test_a_database_damaged_in_its_middle_is_refused_by_every_command_alike(tmp_path: Path,
                                                                             good_db: bytes) -> None:
    path = _damaged_only_quick_check_sees(tmp_path, good_db)  # `jobs` alone would not notice
    _one_rule(path, "is damaged (PRAGMA quick_check: ")


def test_a_zero_length_file_is_refused_by_every_command_alike(tmp_path: Path) -> None:
    path = write(tmp_path, "zero.db", b"")
    _one_rule(path, "is empty, not an imitate database")
    assert not Path(str(path) + "-wal").exists()
    new = tmp_path / "new.db"  # no file at all: a writer starts a new database, a reader says there is none
    code, _, err = run_cli("jobs", "--db", str(new))
    assert code == 2 and "no imitate database" in err, err
    code, _, err = run_cli("submit", "stable", "--generations", "2", "--method", "similarity",
                           "--db", str(new))
    assert code == 0, err
    code, out, err = run_cli("jobs", "--db", str(new))
    assert code == 0 and "queued" in out, (out, err)


# ---------------------------------------------------------------------------------------------- fuzz
_GOOD: list[bytes] = []


def damage(good: bytes, how: tuple[str, int, int, bytes]) -> bytes:
    """Apply one drawn damage ``(kind, position, count, bytes)`` to a sound file."""
    kind, pos, count, junk = how
    data = bytearray(good)
    pos %= len(good)
    if kind == "truncate":
        return bytes(data[:pos])
    if kind == "flip":
        for k in range(count):
            data[(pos + 977 * k) % len(good)] ^= junk[k % len(junk)] or 1
        return bytes(data)
    if kind in ("page", "zero-page"):
        n = pos // PAGE
        data[n * PAGE:(n + 1) * PAGE] = bytes(PAGE) if kind == "zero-page" else (junk * PAGE)[:PAGE]
        return bytes(data)
    if kind == "zeros":
        return bytes(pos)
    return junk + bytes(data[100:])  # another header


def test_sqlite_messages_that_quote_damaged_schema_text_stay_one_line(tmp_path: Path) -> None:
    """SQLite quotes the damaged part of a schema in its message, newlines included (a fuzzed database
    once gave 'unrecognized token: "[XT' and the rest of the CREATE TABLE)."""
    path = tmp_path / "x.db"
    message = 'malformed database schema (jobs) - unrecognized token: "[XT\n    -- done\n, v)'
    err = database_error(path, sqlite3.DatabaseError(message))
    assert "\n" not in str(err) and str(path) in str(err) and "unrecognized token" in str(err)


@settings(max_examples=80, deadline=None, derandomize=True, database=None,
          phases=[Phase.explicit, Phase.reuse, Phase.generate],
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(how=st.tuples(st.sampled_from(["truncate", "flip", "page", "zero-page", "zeros", "header"]),
                     st.integers(0, 2**31), st.integers(1, 40), st.binary(min_size=1, max_size=64)))
def test_fuzz_damaged_databases_never_give_a_traceback(tmp_path: Path, good_db: bytes,
                                                       how: tuple[str, int, int, bytes]):
    path = write(tmp_path, "fuzz.db", damage(good_db, how))
    for args in (["jobs", "--json"], ["jobs"], ["show", "1", "--history"], ["show", "1", "--json"],
                 ["logs", "1"]):
        code, _, err = run_cli(*args, "--db", str(path))
        assert_one_line_or_ok(path, code, err)
    try:
        daemon.open_checked(path).close()
    except daemon.DaemonError as e:
        assert str(path) in str(e) and "\n" not in str(e)
    try:
        with Store(path) as s:
            s.create_job(SPEC.to_json())
    except StoreError as e:
        assert str(path) in str(e)
