"""``imitate --host ssh://… render``: rendered on the host (a real sshd on 127.0.0.1, tests/ssh_server.py),
the files copied here, the report naming the local paths, the bytes those of a local render."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.ssh_server import SshServer, module_sshd

BIN = Path(sys.executable).parent
IMITATE = str(BIN / "imitate")
ARGS = ("render", "kick:khr2hv", "--frames", "3", "--sheet-frames", "2", "--size", "96x72")


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[SshServer]:
    yield from module_sshd(tmp_path_factory, BIN)


def run(*args: str, server: SshServer | None = None,
        cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k not in ("IMITATE_HOST", "IMITATE_REMOTE_COMMAND")}
    if server is not None:
        env["IMITATE_SSH_COMMAND"] = server.ssh_command()
        args = ("--host", server.url, *args)
    return subprocess.run([IMITATE, *args], capture_output=True, text=True, env=env, cwd=cwd, timeout=600)


def test_render_over_ssh_writes_the_files_here(server: SshServer, tmp_path: Path) -> None:
    local = run(*ARGS, "-o", str(tmp_path / "local"), "--json")
    assert local.returncode == 0, local.stderr
    here = tmp_path / "laptop" / "renders"
    r = run(*ARGS, "-o", str(here), "--json", server=server)
    assert r.returncode == 0, r.stderr
    report = json.loads(r.stdout)
    assert report["sheet"] == str(here / "kick-khr2hv-sheet.png")
    assert report["animation"] == str(here / "kick-khr2hv.gif")
    expected = json.loads(local.stdout)
    for key in ("sheet", "animation"):
        assert Path(report[key]).read_bytes() == Path(expected[key]).read_bytes()
    # the human report names the local files too, and the default folder is relative to here
    text = run(*ARGS, "--no-animation", server=server, cwd=tmp_path)
    assert text.returncode == 0, text.stderr
    assert "wrote imitate-render/kick-khr2hv-sheet.png" in text.stdout
    assert (tmp_path / "imitate-render" / "kick-khr2hv-sheet.png").exists()


def test_render_errors_over_ssh_come_from_the_host(server: SshServer, tmp_path: Path) -> None:
    r = run("render", "kick:khr2hv", "--frames", "0", "-o", str(tmp_path), server=server)
    assert r.returncode == 2 and "--frames must be in [1, 1000]" in r.stderr, r.stderr
