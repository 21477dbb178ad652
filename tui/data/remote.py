"""The CLI source: everything through ``imitate [--host H] ... --json`` (a remote daemon's jobs over ssh).

With a host, every CLI call of the source shares one ssh connection (:class:`SshMaster`: OpenSSH's
multiplexing, a ``ControlMaster`` the source owns), so a poll pays no key exchange or authentication.
"""

from __future__ import annotations

import contextlib
import json
import os
import shlex
import subprocess
import tempfile
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from tui.data.cli import Cli, cli_error
from tui.data.errors import DataError
from tui.data.jobs import Event, JobDetail, JobSummary
from tui.data.source import ACTIONS, CliActions

EVENTS_KEPT_S = 1.0
"""How long (s) the log read with a job stays fresh for the :meth:`CliSource.events` that follows."""
MASTER_START_S = 10.0
"""Longest wait (s) for the shared connection; without it each call connects on its own."""


class SshMaster:
    """One ssh connection to ``host`` that the CLI's ssh clients share (``-S SOCKET -o ControlMaster=no``).

    Started at the first :meth:`env` (in a thread that lives as long as it, so that the kernel ends it when
    the TUI dies: ``PR_SET_PDEATHSIG``), ended by :meth:`close`. If it cannot start (a refused key, an
    unknown host key), :meth:`env` gives nothing and each call connects itself and reports the failure."""

    def __init__(self, host: str) -> None:
        self.host = host
        self._lock = threading.Lock()
        self._dir: str | None = None
        self._proc: subprocess.Popen[bytes] | None = None
        self._failed = False

    @property
    def socket(self) -> Path | None:
        return Path(self._dir) / "master" if self._dir else None

    def env(self) -> dict[str, str]:
        """``IMITATE_SSH_COMMAND`` for a client of the shared connection (empty: connect alone)."""
        with self._lock:
            if self._proc is None and not self._failed:
                self._start()
            alive = self._proc is not None and self._proc.poll() is None
        if not alive or self.socket is None:
            return {}
        base = os.environ.get("IMITATE_SSH_COMMAND") or "ssh"
        return {"IMITATE_SSH_COMMAND": f"{base} -o ControlMaster=no -S {shlex.quote(str(self.socket))}"}

    def _start(self) -> None:
        from cli.ssh import RemoteError, die_with_parent, parse_host, ssh_argv

        try:
            argv = ssh_argv(parse_host(self.host), "")[:-1]
        except RemoteError:
            self._failed = True
            return
        self._dir = tempfile.mkdtemp(prefix="imitate-ssh-")
        sock = Path(self._dir) / "master"
        cut = argv.index("--")
        argv[cut:cut] = ["-M", "-N", "-S", str(sock), "-o", "ControlPersist=no"]
        started = threading.Event()

        def own() -> None:  # the master's parent thread: it lives until the master ends
            try:
                self._proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                              stderr=subprocess.DEVNULL, start_new_session=True,
                                              preexec_fn=die_with_parent)
            except OSError:
                self._failed = True
                return
            finally:
                started.set()
            self._proc.wait()

        threading.Thread(target=own, name="ssh-master", daemon=True).start()
        started.wait()
        deadline = time.monotonic() + MASTER_START_S
        while self._proc is not None and self._proc.poll() is None and not sock.exists():
            if time.monotonic() > deadline:
                break
            time.sleep(0.02)
        if self._proc is None or self._proc.poll() is not None or not sock.exists():
            self._failed = True
            self.close()

    def close(self) -> None:
        """End the shared connection and remove its socket folder."""
        proc, self._proc = self._proc, None
        if proc is not None and proc.poll() is None:
            proc.terminate()
            with contextlib.suppress(subprocess.TimeoutExpired):
                proc.wait(timeout=5)
        if self._dir:
            import shutil

            shutil.rmtree(self._dir, ignore_errors=True)
            self._dir = None


DIRECT = frozenset({"jobs", "show", "logs", "pause", "resume", "cancel"})
"""Commands whose arguments hold no local file (``tests/test_remote_args.py`` checks it against the parser):
the source runs them over its shared connection as ``ssh HOST imitate ...`` directly, without a local
``imitate --host`` process in between (one Python start less per poll)."""


class _SharedCli(Cli):
    """A :class:`Cli` whose calls use the source's shared ssh connection; :data:`DIRECT` commands go
    straight to ssh."""

    master: SshMaster | None = None

    def run(self, args: Sequence[str], db: bool = True) -> Any:
        if self.master is not None:
            self.env = self.master.env()
            if args and args[0] in DIRECT and self.env:
                return self._direct(args, db)
        return super().run(args, db=db)

    def _direct(self, args: Sequence[str], db: bool) -> Any:
        """``ssh HOST imitate ARGS [--db DB] --json`` through the shared connection, errors explained as the
        CLI explains them."""
        from cli.remote import remote_command, split_args
        from cli.ssh import Completed, RemoteError, die_with_parent, explain, parse_host, ssh_argv

        assert self.master is not None and self.master.socket is not None and self.host is not None
        try:
            g, _ = split_args(self.remote)
            host = parse_host(self.host)
            full = [*args, *(["--db", self.db] if db and self.db else []), "--json"]
            argv = ssh_argv(host, remote_command(full, g.remote_imitate, g.remote_env))
        except RemoteError as e:
            raise DataError(str(e)) from None
        argv[1:1] = ["-o", "ControlMaster=no", "-S", str(self.master.socket)]
        try:
            p = subprocess.run(argv, capture_output=True, timeout=self.timeout_s, check=False,
                               stdin=subprocess.DEVNULL, start_new_session=True, preexec_fn=die_with_parent)
        except FileNotFoundError:
            raise DataError(f"cannot run the ssh client {argv[0]!r}: install openssh-client") from None
        except subprocess.TimeoutExpired:
            raise DataError(f"`imitate {' '.join(args)}` took longer than {self.timeout_s:.0f} s") from None
        stderr = p.stderr.decode(errors="replace")
        if p.returncode != 0:
            msg = explain(host, Completed(p.returncode, b"", stderr), g.remote_imitate)
            raise DataError(msg or cli_error(stderr, p.returncode, args))
        try:
            return json.loads(p.stdout)
        except json.JSONDecodeError as e:
            raise DataError(f"`imitate {' '.join(args)}` printed no valid JSON ({e.msg} at line "
                            f"{e.lineno})") from None


class CliSource(CliActions):
    """Everything through ``imitate [--host H] ... --json``: a remote daemon's jobs over ssh."""

    def __init__(self, host: str | None = None, db: str | Path | None = None, cli: Cli | None = None,
                 remote: Sequence[str] = ()) -> None:
        """``remote``: the CLI's options for the host (``--remote-imitate PATH``, ``--remote-env K=V``)."""
        self.host = host
        self.master = SshMaster(host) if host and cli is None else None
        if cli is None:
            shared = _SharedCli(host=host, db=db, remote=remote)
            shared.master = self.master
            cli = shared
        self.cli = cli
        self._lock = threading.Lock()
        self._events: dict[int, tuple[float, list[Any]]] = {}

    def close(self) -> None:
        """End the shared ssh connection (if any)."""
        if self.master is not None:
            self.master.close()

    @property
    def where(self) -> str:
        return self.host or "imitate CLI"

    @property
    def poll_s(self) -> float:
        return 2.0 if self.host else 1.0

    def jobs(self) -> list[JobSummary]:
        out = self.cli.run(["jobs"])
        items = out.get("jobs", out) if isinstance(out, dict) else out
        return [JobSummary.from_json(d) for d in items]

    def job(self, job_id: int) -> JobDetail:
        """The job, and its log kept for an :meth:`events` of the same job right after (the job screen's
        poll: one ssh call, not two)."""
        out = self.cli.run(["show", str(job_id), "--history", "--events"])
        events = out.pop("events", None) if isinstance(out, dict) else None
        if isinstance(events, list):
            with self._lock:
                self._events[job_id] = (time.monotonic(), events)
        return JobDetail.from_json(out)

    def events(self, job_id: int, after_id: int = 0) -> list[Event]:
        with self._lock:
            kept = self._events.pop(job_id, None)
        if kept is not None and time.monotonic() - kept[0] < EVENTS_KEPT_S:
            items = kept[1]
        else:
            out = self.cli.run(["logs", str(job_id)])
            items = out.get("events", out) if isinstance(out, dict) else out
        return [e for e in (Event.from_json(d) for d in items) if e.id > after_id]

    def control(self, job_id: int, action: str) -> str:
        if action not in ACTIONS:
            raise DataError(f"unknown action {action!r}; valid actions: {', '.join(ACTIONS)}")
        out = self.cli.run([action, str(job_id)])  # [{"id", "status"}, ...]
        rows = out if isinstance(out, list) else [out]
        for row in rows:
            if isinstance(row, dict) and int(row.get("id", -1)) == job_id:
                return str(row.get("status"))
        raise DataError(f"imitate {action} printed no status for job {job_id}: {out!r}")
