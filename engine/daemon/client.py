"""Control of a daemon from another process: start a detached one, stop one (see :mod:`engine.daemon`)."""

from __future__ import annotations

import contextlib
import os
import select
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import IO, Any

from engine.daemon.files import DaemonError, DaemonFiles, running_pid


# ---------------------------------------------------------------------------------------------- control
def start_background(db: str | Path, workers: int | None = None, timeout_s: float = 60.0,
                     extra: list[str] | None = None) -> int:
    """Start a detached daemon (new session, stdio on the log file); returns its pid once it runs. If it
    does not report within ``timeout_s`` it is stopped (:func:`_end`) and :class:`DaemonError` raised.

    ``extra``: more ``imitate daemon start --foreground`` options."""
    files = DaemonFiles.for_db(db)
    pid = running_pid(files)
    if pid is not None:
        raise DaemonError(f"a daemon is already running for {files.db} (pid {pid or '?'}); "
                          f"stop it with `imitate daemon stop`")
    files.log.parent.mkdir(parents=True, exist_ok=True)
    r, w = os.pipe()
    cmd = [sys.executable, "-m", "cli", "daemon", "start", "--foreground", "--db", str(files.db),
           "--ready-fd", str(w)]
    if workers is not None:
        cmd += ["--workers", str(workers)]
    cmd += extra or []
    env = {k: v for k, v in os.environ.items() if k != "IMITATE_HOST"}  # the daemon runs here, not over ssh
    with open(files.log, "ab") as logf:
        proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=logf, stderr=logf, pass_fds=(w,),
                                start_new_session=True, cwd="/", env=env)
    os.close(w)
    with os.fdopen(r, "r") as ready:
        try:
            message = _read_ready(ready, proc, timeout_s)
        except DaemonError:
            _end(proc)
            raise
    if message.startswith("ok "):
        return int(message.split()[1])
    tail = _log_tail(files.log)
    raise DaemonError((message.removeprefix("error: ") or "the daemon exited while starting (see "
                                                          f"{files.log})")
                      + (f"\n{tail}" if tail and not message else ""))


def _read_ready(ready: IO[str], proc: subprocess.Popen[bytes], timeout_s: float) -> str:
    deadline = time.monotonic() + timeout_s
    buf = ""
    while time.monotonic() < deadline:
        rl, _, _ = select.select([ready], [], [], 0.2)
        if rl:
            chunk = os.read(ready.fileno(), 4096).decode()
            if not chunk:
                return buf.strip()
            buf += chunk
            if buf.endswith("\n"):
                return buf.strip()
        elif proc.poll() is not None and not buf:
            return ""
    raise DaemonError(f"the daemon did not report ready within {timeout_s:.0f} s (pid {proc.pid})")


def _end(proc: subprocess.Popen[bytes], grace_s: float = 10.0) -> None:
    """Stop a detached daemon that did not report: SIGTERM, then SIGKILL after ``grace_s``."""
    with contextlib.suppress(ProcessLookupError):
        proc.terminate()
    try:
        proc.wait(timeout=grace_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(timeout=grace_s)


def _log_tail(path: Path, lines: int = 8) -> str:
    try:
        return "\n".join(path.read_text(errors="replace").splitlines()[-lines:])
    except OSError:
        return ""


def stop(db: str | Path, timeout_s: float = 300.0, now: bool = False) -> dict[str, Any]:
    """Ask the database's daemon to stop (SIGTERM; ``now``: twice, so it stops at once) and wait for it.

    Returns ``{"stopped": bool, "pid"}``; raises :class:`DaemonError` if no daemon runs for the database."""
    files = DaemonFiles.for_db(db)
    pid = running_pid(files)
    if pid is None:
        raise DaemonError(f"no daemon is running for {files.db}")
    if not pid:
        raise DaemonError(f"a daemon holds {files.pid} but the file has no pid; stop it by hand")
    os.kill(pid, signal.SIGTERM)
    if now:
        time.sleep(0.3)
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGTERM)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if running_pid(files) is None:
            return {"stopped": True, "pid": pid}
        time.sleep(0.1)
    return {"stopped": False, "pid": pid}
