"""Every command over SSH, against a real sshd on 127.0.0.1 (tests/ssh_server.py): the same output and exit
code as locally, the daemon and the queue driven from "the laptop", exports written locally, quoting, and
the failures a user meets (imitate missing, authentication refused, host unreachable, daemon not running).

If sshd cannot run here the tests fail with the reason; they never skip.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import pytest

from cli import build_parser
from db import Store
from engine import daemon
from motions import formats
from tests.conftest import ARM_S, ARM_T, synthetic_source
from tests.ssh_server import SshServer, module_sshd

BIN = Path(sys.executable).parent
IMITATE = [str(BIN / "imitate")] if (BIN / "imitate").exists() else [sys.executable, "-m", "cli"]


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[SshServer]:
    yield from module_sshd(tmp_path_factory, BIN)


@pytest.fixture(scope="module")
def lab(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A "lab machine" folder: motion files (in a folder whose name needs quoting) and a database."""
    root = tmp_path_factory.mktemp("lab")
    motions = root / "it's $HOME dir"
    motions.mkdir()
    for name in "ab":
        for robot in ("hoap2", "khr2hv"):
            formats.write_json(synthetic_source(name, robot), motions / f"{name}.{robot}.json")
    job = root / "laptop" / "job.toml"
    job.parent.mkdir()
    d = {"label": "over ssh", "method": "similarity", "train": [str(motions / "a.hoap2.json")],
         "test": [str(motions / "b.hoap2.json")], "teacher_joints": list(ARM_T),
         "student_joints": list(ARM_S),
         "generations": 30, "seed": 5}
    job.write_text("\n".join(f"{k} = {json.dumps(v)}" for k, v in d.items()) + "\n[ga]\npopulation = 12\n")
    return {"root": root, "motions": motions, "job": job, "db": root / "lab.db"}


def local_env() -> dict[str, str]:
    env = {k: v for k,
           v in os.environ.items() if k not in ("IMITATE_DB", "XDG_DATA_HOME", "COLUMNS", "IMITATE_HOST",
                                                             "IMITATE_REMOTE_COMMAND", "IMITATE_SSH_COMMAND")}
    return env


def imitate(*args: str, server: SshServer | None = None, env: dict[str, str] | None = None,
            cwd: Path | None = None, ssh: str | None = None) -> subprocess.CompletedProcess[str]:
    e = local_env() | (env or {})
    if server is not None:
        e["IMITATE_SSH_COMMAND"] = ssh or server.ssh_command()
        args = ("--host", server.url, *args)
    return subprocess.run([*IMITATE, *args], env=e, capture_output=True, text=True, cwd=cwd, timeout=120)


def remote_json(server: SshServer, *args: str) -> Any:
    r = imitate(*args, "--json", server=server)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def test_every_command_answers_over_ssh_as_it_does_locally(server: SshServer):
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    commands = [[c, "--help"] for c in sub.choices]
    commands += [["robots", "--json"], ["robots", "show", "khr2hv"], ["motions", "--json"],
                 ["daemon", "status"]]

    def both(args: list[str]) -> tuple[list[str], subprocess.CompletedProcess[str],
                                       subprocess.CompletedProcess[str]]:
        return args, imitate(*args, server=server), imitate(*args)

    with ThreadPoolExecutor(max_workers=3) as pool:
        for args, remote, local in pool.map(both, commands):
            assert (remote.returncode, remote.stdout) == (local.returncode, local.stdout), (args,
                                                                                            remote.stderr)
            assert remote.returncode == 0, (args, remote.stderr)
    assert len(commands) > 20


def test_the_daemon_and_the_queue_driven_over_ssh(server: SshServer, lab: dict[str, Path]):
    db = str(lab["db"])
    try:
        r = imitate("daemon", "stop", "--db", db, server=server)
        assert r.returncode == 1 and "no daemon is running for" in r.stderr
        # a job file on the laptop is sent over ssh; its motion files live on the lab machine
        r = imitate("submit", "job.toml", "--db", db, "--json", server=server, cwd=lab["job"].parent)
        assert r.returncode == 0, r.stderr
        first = json.loads(r.stdout)["ids"]
        assert "no daemon is running" in r.stderr
        second = remote_json(server, "submit", str(lab["job"]), "--db", db, "--seed", "6")["ids"]
        assert remote_json(server, "pause", str(second[0]), "--db",
                           db) == [{"id": second[0], "status": "paused"}]

        started = remote_json(server, "daemon", "start", "--workers", "1", "--db", db)
        st = remote_json(server, "daemon", "status", "--db", db)
        assert st["running"] and st["pid"] == started["pid"] and st["workers"] == 1
        r = imitate("daemon", "start", "--db", db, server=server)
        assert r.returncode == 2 and "already running" in r.stderr

        r = imitate("logs", str(first[0]), "--follow", "--db", db, server=server)  # returns when the job ends
        assert r.returncode == 0 and r.stdout.splitlines()[-1].endswith("done"), r.stdout
        jobs = remote_json(server, "jobs", "--db", db)
        assert [(j["id"], j["status"]) for j in jobs] == [(first[0], "done"), (second[0], "paused")]
        assert remote_json(server, "resume", str(second[0]), "--db", db)[0]["status"] == "queued"
        shown = remote_json(server, "show", str(first[0]), "--history", "--db", db)
        assert len(shown["history"]) == 30 and shown["status"] == "done"
        assert remote_json(server, "logs", str(first[0]), "--db", db)[-1]["message"] == "done"

        # export: run on the host, the file lands here; the motion path needs shell quoting
        motion = str(lab["motions"] / "b.hoap2.json")
        out = lab["root"] / "laptop" / "exports" / "b.RCB"
        rep = remote_json(server, "export", str(first[0]), "--motion", motion, "-o", str(out), "--db", db)
        assert rep["path"] == str(out) and out.is_file()
        here = lab["root"] / "b-local.RCB"
        local = imitate("export", str(first[0]), "--motion", motion, "-o", str(here), "--db", db, "--json")
        assert local.returncode == 0, local.stderr
        assert out.read_bytes() == here.read_bytes()
        assert {k: v for k, v in json.loads(local.stdout).items() if k != "path"} == \
            {k: v for k, v in rep.items() if k != "path"}
        r = imitate("export", str(first[0]), "--motion", motion, "-o", "exports/b.csv", "--db", db,
                    server=server,
                    cwd=lab["root"] / "laptop")
        assert (
            r.returncode == 0
            and str(Path("exports/b.csv")) in r.stdout
            and "/tmp/imitate-export" not in r.stdout
        )
        assert formats.read_csv(lab["root"] / "laptop" / "exports" / "b.csv").robot == "khr2hv"

        deadline = time.monotonic() + 60
        while remote_json(server, "show", str(second[0]), "--db", db)["status"] != "done":
            assert time.monotonic() < deadline
            time.sleep(0.5)
        stopped = remote_json(server, "daemon", "stop", "--db", db)
        assert stopped == {"stopped": True, "pid": started["pid"]}
        assert not remote_json(server, "daemon", "status", "--db", db)["running"]
    finally:
        if daemon.status(db)["running"]:
            daemon.stop(db, timeout_s=30, now=True)


def test_remote_failures_get_a_clear_message(server: SshServer, lab: dict[str, Path], tmp_path: Path):
    r = imitate("jobs", "--remote-imitate", "/opt/nowhere/imitate", server=server)
    assert r.returncode == 127
    assert "imitate was not found on" in r.stderr and "--remote-imitate" in r.stderr
    r = imitate("jobs", server=server, ssh=server.ssh_command(stranger=True))
    assert r.returncode == 255 and "authentication failed" in r.stderr and "Permission denied" in r.stderr
    closed = f"ssh://{server.user}@127.0.0.1:{_closed_port()}"
    r = imitate("--host", closed, "jobs", env={"IMITATE_SSH_COMMAND": server.ssh_command()})
    assert r.returncode == 255 and "cannot reach" in r.stderr and "Connection refused" in r.stderr
    r = imitate("--host", "http://example.org/x", "jobs")
    assert r.returncode == 2 and "expected ssh://user@host[:port]" in r.stderr
    r = imitate("show", "77", "--db", str(tmp_path / "none.db"), server=server)
    assert r.returncode == 2 and "no imitate database at" in r.stderr  # imitate's own errors pass through


def test_imitate_host_and_remote_command_from_the_environment(server: SshServer, lab: dict[str, Path]):
    db = lab["root"] / "env.db"
    with Store(db) as s:
        s.log(None, "created")
    env = {"IMITATE_HOST": server.url, "IMITATE_SSH_COMMAND": server.ssh_command(),
           "IMITATE_REMOTE_COMMAND": f"IMITATE_DB='{db}' {BIN / 'imitate'}"}
    r = imitate("daemon", "status", "--json", env=env)
    assert r.returncode == 0 and json.loads(r.stdout)["db"] == str(db)
    r = imitate("--host", "local", "daemon", "status", "--json", env=env | {"IMITATE_DB": str(lab["db"])})
    assert r.returncode == 0 and json.loads(r.stdout)["db"] == str(lab["db"])  # --host local runs here


def _closed_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


# ---------------------------------------------------------------------------------------------- silent hosts
@pytest.fixture
def silent_host() -> Iterator[str]:
    """A listener on 127.0.0.1 that accepts TCP connections and never says a word; its ``ssh://`` URL."""
    import socket
    import threading

    lsock = socket.socket()
    lsock.bind(("127.0.0.1", 0))
    lsock.listen(8)
    accepted: list[socket.socket] = []

    def accept() -> None:
        while True:
            try:
                conn, _ = lsock.accept()
            except OSError:
                return
            accepted.append(conn)

    threading.Thread(target=accept, daemon=True).start()
    yield f"ssh://nobody@127.0.0.1:{lsock.getsockname()[1]}"
    lsock.close()
    for c in accepted:
        c.close()


def _children(pid: int) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                if int((d / "stat").read_text().rsplit(")", 1)[1].split()[1]) == pid:
                    out.append(int(d.name))
            except (OSError, IndexError, ValueError):
                pass
    return out


def _alive(pid: int) -> bool:
    try:
        return (Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]) != "Z"
    except OSError:
        return False


def _ssh_cmd(tmp_path: Path) -> str:
    cfg = tmp_path / "ssh_config"
    cfg.write_text("Host *\n  UserKnownHostsFile /dev/null\n  GlobalKnownHostsFile /dev/null\n"
                   "  StrictHostKeyChecking yes\n  IdentityAgent none\n  LogLevel ERROR\n")
    return f"ssh -F {cfg}"


def test_a_host_that_accepts_and_never_answers_times_out_with_its_name(silent_host: str, tmp_path: Path):
    r = imitate("--host", silent_host, "jobs", env={"IMITATE_SSH_COMMAND": _ssh_cmd(tmp_path),
                                                    "IMITATE_SSH_CONNECT_TIMEOUT": "2"})
    assert r.returncode == 255
    lines = r.stderr.strip().splitlines()
    assert len(lines) <= 2 and "Traceback" not in r.stderr, r.stderr
    assert f"{silent_host} did not answer within 2 s (IMITATE_SSH_CONNECT_TIMEOUT)" in r.stderr, r.stderr
    r = imitate("--host", silent_host, "jobs", env={"IMITATE_SSH_CONNECT_TIMEOUT": "soon"})
    assert r.returncode == 2 and "IMITATE_SSH_CONNECT_TIMEOUT must be a whole number" in r.stderr


def test_the_timeouts_reach_ssh_and_an_option_of_imitate_ssh_command_wins(monkeypatch: pytest.MonkeyPatch):
    from cli import ssh

    host = ssh.parse_host("ssh://u@h:2")
    monkeypatch.setenv("IMITATE_SSH_COMMAND", "ssh -o ConnectTimeout=33")
    monkeypatch.setenv("IMITATE_SSH_ALIVE_INTERVAL", "7")
    argv = ssh.ssh_argv(host, "imitate jobs")
    opts = [argv[i + 1] for i, a in enumerate(argv) if a == "-o"]
    assert opts[0] == "ConnectTimeout=33" and "ConnectTimeout=10" in opts  # ssh takes the first one given
    assert "ServerAliveInterval=7" in opts and "ServerAliveCountMax=4" in opts and "BatchMode=yes" in opts


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_no_ssh_process_outlives_imitate(silent_host: str, tmp_path: Path, sig: signal.Signals):
    e = local_env() | {"IMITATE_SSH_COMMAND": _ssh_cmd(tmp_path), "IMITATE_SSH_CONNECT_TIMEOUT": "120"}
    p = subprocess.Popen([*IMITATE, "--host", silent_host, "jobs"], env=e, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while not (kids := _children(p.pid)):
            assert p.poll() is None and time.monotonic() < deadline, p.stderr.read() if p.stderr else ""
            time.sleep(0.05)
        os.kill(p.pid, sig)  # only imitate: the TUI's timeout, or a kill, does just that
        p.wait(timeout=30)
        deadline = time.monotonic() + 30
        while any(_alive(k) for k in kids):
            assert time.monotonic() < deadline, f"ssh {kids} outlived imitate ({sig.name})"
            time.sleep(0.05)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()


def test_ctrl_c_during_logs_follow_over_ssh_just_stops(server: SshServer, lab: dict[str, Path]):
    db = lab["root"] / "follow.db"
    with Store(db) as s:
        job = s.create_job({"experiment": "custom", "method": "similarity", "generations": 3, "seed": 0})
    e = local_env() | {"IMITATE_SSH_COMMAND": server.ssh_command()}
    p = subprocess.Popen([*IMITATE, "--host", server.url, "logs", str(job), "--follow", "--db", str(db)],
                         env=e,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        assert p.stdout is not None
        first = p.stdout.readline()  # the job's first event: the follow is running on the host
        assert "job created" in first
        os.killpg(p.pid, signal.SIGINT)  # Ctrl-C: the terminal signals the foreground process group
        _, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
    assert p.returncode in (0, 130), err
    assert "ssh failed" not in err and "exit 255" not in err and "Traceback" not in err, err
    deadline = time.monotonic() + 30  # the host's `imitate logs --follow` ends too (its ssh session closed)
    while any(str(db) in (Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="replace")
                          if Path(f"/proc/{pid}/cmdline").exists() else "")
              for pid in (int(d.name) for d in Path("/proc").iterdir() if d.name.isdigit()) if _alive(pid)):
        assert time.monotonic() < deadline, "the remote logs --follow is still running"
        time.sleep(0.1)


def test_a_refused_remote_export_names_the_requested_output(server: SshServer, tmp_path: Path):
    """The export runs into a temporary folder on the host; a refusal names the user's OUT, not the
    folder."""
    for source, out, why in (("kick", "exports/kick.txt", "cannot tell the format"),
                             ("kick:hoap2", "exports/kick.RCB", "drives the KHR-2HV only")):
        r = imitate("export", source, "-o", out, server=server, cwd=tmp_path)
        assert r.returncode == 2, r.stderr
        assert why in r.stderr and f"{out}:" in r.stderr, r.stderr
        assert "imitate-export" not in r.stderr + r.stdout, r.stderr
        assert not (tmp_path / out).exists()


def test_a_local_job_file_travels_whatever_option_comes_before_it(server: SshServer, lab: dict[str, Path],
                                                                  tmp_path: Path):
    """``submit --teacher hoap2 job.toml`` and ``submit --seed 9 job.toml`` send the laptop's file (the
    options are learnt from the parser); the host has no job.toml in its home folder."""
    db = str(tmp_path / "q.db")
    for opts in (["--teacher", "hoap2"], ["--seed", "9"], ["--generations=7"]):
        r = imitate("submit", *opts, "job.toml", "--db", db, "--json", server=server, cwd=lab["job"].parent)
        assert r.returncode == 0, (opts, r.stderr)
    jobs = remote_json(server, "jobs", "--db", db)
    assert [j["label"] for j in jobs] == ["over ssh"] * 3, jobs
    specs = [remote_json(server, "show", str(j["id"]), "--db", db)["spec"] for j in jobs]
    assert sorted(s["seed"] for s in specs) == [5, 5, 9]
    assert sorted(s["generations"] for s in specs) == [7, 30, 30]


def test_the_host_gets_its_data_folder_and_warns_about_the_home_fallback(server: SshServer, tmp_path: Path):
    r = imitate("daemon", "status", "--json", server=server)
    assert r.returncode == 0, r.stderr
    assert "warning: no --db, IMITATE_DB or IMITATE_DATA_DIR on this host" in r.stderr
    assert "--remote-env IMITATE_DATA_DIR=DIR" in r.stderr
    data = tmp_path / "lab data"
    r = imitate("--remote-env", f"IMITATE_DATA_DIR={data}", "daemon", "status", "--json", server=server)
    assert r.returncode == 0 and json.loads(r.stdout)["db"] == str(data / "imitate.db"), r.stderr
    assert "warning" not in r.stderr
    r = imitate("daemon", "status", "--json")  # run here: no warning, whatever the database
    assert "warning" not in r.stderr


def test_the_hints_name_the_port_and_user_of_the_host(server: SshServer, tmp_path: Path):
    r = imitate("jobs", server=server, ssh=server.ssh_command(stranger=True))
    assert r.returncode == 255 and f"`ssh-copy-id -p {server.port} {server.user}@127.0.0.1`" in r.stderr
    ssh = f"{server.ssh_command()} -o UserKnownHostsFile={tmp_path / 'empty'}"
    r = imitate("jobs", server=server, ssh=ssh)
    assert r.returncode == 255 and "host key is unknown" in r.stderr, r.stderr
    assert f"-p {server.port} {server.user}@127.0.0.1`" in r.stderr, r.stderr


def test_the_tui_passes_remote_imitate_and_remote_env_to_the_host(server: SshServer, lab: dict[str, Path],
                                                                   tmp_path: Path,
                                                                   monkeypatch: pytest.MonkeyPatch):
    from tests.tui_support import snapshot_db
    from tui.app import build_parser as tui_parser
    from tui.app import remote_options, source_for
    from tui.data import LocalSource
    from tui.data.errors import DataError

    db = snapshot_db(tmp_path / "tui.db")
    for k in ("IMITATE_DB", "IMITATE_REMOTE_COMMAND", "IMITATE_HOST"):
        monkeypatch.delenv(k, raising=False)
    monkeypatch.setenv("IMITATE_SSH_COMMAND", server.ssh_command())

    def source(*extra: str) -> Any:
        args = tui_parser().parse_args(["--host", server.url, *extra])
        return source_for(args.db, args.host, remote_options(args))

    src = source("--remote-imitate", str(BIN / "imitate"), "--remote-env", f"IMITATE_DB={db}")
    here = LocalSource(db)
    try:
        assert [j.id for j in src.jobs()] == [j.id for j in here.jobs()]
        calls: list[list[str]] = []
        run = src.cli.run
        src.cli.run = lambda args, db=True: calls.append(list(args)) or run(args, db=db)  # type: ignore
        assert src.job(2) == here.job(2) and src.events(2, after_id=1) == here.events(2, after_id=1)
        assert len(calls) == 1, calls  # the job screen's poll: one ssh call
        assert src.master is not None and src.master.socket is not None and src.master.socket.exists()
        master = src.master._proc
        assert master is not None and _alive(master.pid)
        folder = src.master.socket.parent
    finally:
        src.close()
    assert not _alive(master.pid) and not folder.exists()  # closed with the TUI
    with pytest.raises(DataError, match="imitate was not found on"):
        source("--remote-imitate", "/opt/nowhere/imitate").jobs()
    with pytest.raises(DataError, match="need --host"):
        source_for(None, None, ["--remote-env", "A=1"])


def test_the_tuis_shared_connection_ends_when_the_tui_dies(server: SshServer, tmp_path: Path):
    """The ssh master the TUI's source starts is killed by the kernel when the TUI's process dies."""
    code = ("import os, sys; from tui.data.remote import CliSource; "
            f"s = CliSource(host={server.url!r}, db={str(tmp_path / 'none.db')!r}); s.master.env(); "
            "print(s.master._proc.pid, flush=True); sys.stdin.read()")
    env = local_env() | {"IMITATE_SSH_COMMAND": server.ssh_command()}
    p = subprocess.Popen([sys.executable, "-c", code], env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                         text=True, cwd=Path(__file__).parent.parent)
    try:
        assert p.stdout is not None
        pid = int(p.stdout.readline())
        assert _alive(pid)
    finally:
        p.kill()
        p.wait()
    deadline = time.monotonic() + 10
    while _alive(pid):
        assert time.monotonic() < deadline, "the ssh master outlived the TUI"
        time.sleep(0.05)
