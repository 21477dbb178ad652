"""The ssh transport of ``imitate --host``: the destination, the ssh client's invocation and its timeouts,
running one remote command line, and what a failure means (cli/remote.py decides what runs).

- ``IMITATE_SSH_COMMAND``: the ssh client and its options (default ``ssh``), like git's ``GIT_SSH_COMMAND``.

Timeouts, passed to ssh as ``-o`` options after those of ``IMITATE_SSH_COMMAND`` (ssh takes the first value
it is given, so an ``-o`` there wins; both win over the ssh config files):

- ``IMITATE_SSH_CONNECT_TIMEOUT`` (s, default :data:`CONNECT_TIMEOUT_S`): ssh's ``ConnectTimeout``, the
  longest wait for the TCP connection and the server's first words; a host that accepts and never speaks
  fails after it with "did not answer";
- ``IMITATE_SSH_ALIVE_INTERVAL`` (s, default :data:`ALIVE_INTERVAL_S`) and ``IMITATE_SSH_ALIVE_COUNT``
  (default :data:`ALIVE_COUNT`): ``ServerAliveInterval``/``ServerAliveCountMax``, so a session whose host
  goes silent ends after interval x count seconds instead of hanging.

Failures get a message that says what to do (:func:`explain`), with the port and user as given: ssh's own
errors (exit 255: host unreachable, authentication refused, unknown host key), imitate missing on the host
(127) or not executable there (126).

The ssh client runs in its own session (Ctrl-C reaches imitate alone, which then ends ssh: exit 130, no ssh
error), is killed by the kernel if imitate dies (``PR_SET_PDEATHSIG``, Linux), and its whole process group
(ProxyCommand children included) is killed when it ends, when imitate gets SIGTERM or SIGHUP, and on Ctrl-C.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import shlex
import signal
import subprocess
import sys
import threading
from collections.abc import Iterator
from dataclasses import dataclass
from typing import IO
from urllib.parse import urlsplit

ENV_HOST = "IMITATE_HOST"
ENV_REMOTE_COMMAND = "IMITATE_REMOTE_COMMAND"
ENV_SSH_COMMAND = "IMITATE_SSH_COMMAND"
ENV_CONNECT_TIMEOUT = "IMITATE_SSH_CONNECT_TIMEOUT"
ENV_ALIVE_INTERVAL = "IMITATE_SSH_ALIVE_INTERVAL"
ENV_ALIVE_COUNT = "IMITATE_SSH_ALIVE_COUNT"
CONNECT_TIMEOUT_S = 10
"""Default ssh ``ConnectTimeout`` (s)."""
ALIVE_INTERVAL_S = 15
"""Default ssh ``ServerAliveInterval`` (s)."""
ALIVE_COUNT = 4
"""Default ssh ``ServerAliveCountMax``: a silent session ends after about a minute."""
INTERRUPTED = 130
LOCAL = ("", "local")
SSH_FAILED = 255
NOT_FOUND = 127
NOT_EXECUTABLE = 126


class RemoteError(ValueError):
    """A ``--host`` value that is not an ssh URL, or remote options that do not fit together."""


@dataclass(frozen=True)
class Host:
    """An ssh destination."""

    hostname: str
    user: str | None = None
    port: int | None = None

    @property
    def target(self) -> str:
        """``user@host`` as ssh takes it."""
        return f"{self.user}@{self.hostname}" if self.user else self.hostname

    def client_hint(self) -> str:
        """The command line that connects once by hand with the port and user as given (and the client of
        ``IMITATE_SSH_COMMAND``): ``ssh -p 22522 root@127.0.0.1``."""
        base = shlex.split(os.environ.get(ENV_SSH_COMMAND) or "ssh")
        return shlex.join([*base, *self.port_args(), self.target])

    def copy_id_hint(self) -> str:
        """The command line that installs a key for the port and user as given:
        ``ssh-copy-id -p 22522 root@127.0.0.1``."""
        return shlex.join(["ssh-copy-id", *self.port_args(), self.target])

    def port_args(self) -> list[str]:
        return ["-p", str(self.port)] if self.port else []

    def __str__(self) -> str:
        host = f"[{self.hostname}]" if ":" in self.hostname else self.hostname
        return (
            f"ssh://{self.user + '@' if self.user else ''}{host}{':' + str(self.port) if self.port else ''}"
        )


def parse_host(url: str) -> Host:
    """``ssh://[user@]host[:port]`` (or ``[user@]host``) -> :class:`Host`."""
    text = url.strip()
    if "://" not in text:
        text = "ssh://" + text
    try:
        parts = urlsplit(text)
        port = parts.port
    except ValueError as e:
        raise RemoteError(f"--host {url!r}: {e}; expected ssh://user@host[:port]") from None
    if parts.scheme != "ssh":
        raise RemoteError(f"--host {url!r}: only ssh:// hosts are supported; expected ssh://user@host[:port]")
    if not parts.hostname or parts.path not in ("", "/") or parts.query or parts.fragment or parts.password:
        raise RemoteError(f"--host {url!r}: expected ssh://user@host[:port] (no password, path or query)")
    return Host(hostname=parts.hostname, user=parts.username or None, port=port)


def _env_int(name: str, default: int, low: int) -> int:
    """A whole number of seconds (or a count) from the environment; :class:`RemoteError` if malformed."""
    text = os.environ.get(name, "").strip()
    if not text:
        return default
    if not text.isascii() or not text.isdigit() or int(text) < low or int(text) > 86_400:
        raise RemoteError(f"${name} must be a whole number in [{low}, 86400], got {text!r}")
    return int(text)


def timeouts() -> dict[str, int]:
    """ssh's ``ConnectTimeout``, ``ServerAliveInterval`` and ``ServerAliveCountMax`` (environment, else the
    defaults)."""
    return {"ConnectTimeout": _env_int(ENV_CONNECT_TIMEOUT, CONNECT_TIMEOUT_S, 1),
            "ServerAliveInterval": _env_int(ENV_ALIVE_INTERVAL, ALIVE_INTERVAL_S, 1),
            "ServerAliveCountMax": _env_int(ENV_ALIVE_COUNT, ALIVE_COUNT, 1)}


def ssh_argv(host: Host, command: str) -> list[str]:
    """The ssh client invocation that runs ``command`` (a shell command line) on ``host``."""
    base = shlex.split(os.environ.get(ENV_SSH_COMMAND) or "ssh")
    opts = [x for k, v in timeouts().items() for x in ("-o", f"{k}={v}")]
    return [*base, "-o", "BatchMode=yes", *opts, *host.port_args(), "--",
            host.target,
            command]



@dataclass(frozen=True)
class Completed:
    """How an ssh call ended (``interrupted``: by Ctrl-C, which ended ssh)."""

    returncode: int
    stdout: bytes
    stderr: str
    interrupted: bool = False


def _pump(src: IO[bytes], keep: list[bytes], echo: bool) -> None:
    fd = src.fileno()
    for chunk in iter(lambda: os.read(fd, 65536), b""):
        keep.append(chunk)
        if echo:
            sys.stderr.write(chunk.decode(errors="replace"))
            sys.stderr.flush()


def die_with_parent() -> None:
    """In the ssh child before exec: be SIGKILLed when imitate dies (Linux; elsewhere nothing)."""
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG


def _kill_group(proc: subprocess.Popen[bytes]) -> None:
    """SIGKILL the ssh client's process group (it leads its own session) and reap the client."""
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(proc.pid, signal.SIGKILL)
    with contextlib.suppress(ChildProcessError):
        proc.wait()


class _Hangup(Exception):  # noqa: N818 - a signal, not an error
    """SIGTERM or SIGHUP arrived while ssh ran."""


@contextlib.contextmanager
def _end_on_terminate() -> Iterator[None]:
    """Turn SIGTERM and SIGHUP into :class:`_Hangup` (main thread only), so the ssh group is killed."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def on_signal(signum: int, _frame: object) -> None:
        raise _Hangup(signal.Signals(signum).name)

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGTERM, signal.SIGHUP)}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def ssh(host: Host, command: str, stdin: bytes | None = None, capture: bool = False, echo_stderr: bool = True,
        inherit_stdin: bool = False) -> Completed:
    """Run ``command`` on ``host``; stderr is echoed live (and kept), stdout inherited unless ``capture``.

    Ctrl-C ends ssh and returns exit code :data:`INTERRUPTED`; SIGTERM/SIGHUP end ssh and exit imitate."""
    argv = ssh_argv(host, command)
    with _end_on_terminate():
        try:
            proc = subprocess.Popen(
                argv,
                stdin=None if inherit_stdin else subprocess.PIPE if stdin is not None else subprocess.DEVNULL,
                stdout=subprocess.PIPE if capture else None,
                stderr=subprocess.PIPE,
                start_new_session=True,
                preexec_fn=die_with_parent,  # imitate starts no thread before this
            )
        except FileNotFoundError as e:
            raise RemoteError(f"cannot run the ssh client ({e.filename}): install openssh-client or set "
                              f"{ENV_SSH_COMMAND}") from None
        err: list[bytes] = []
        assert proc.stderr is not None
        t = threading.Thread(target=_pump, args=(proc.stderr, err, echo_stderr), daemon=True)
        t.start()
        try:
            if stdin is not None:
                assert proc.stdin is not None
                with contextlib.suppress(BrokenPipeError):
                    proc.stdin.write(stdin)
                    proc.stdin.close()
            out = proc.stdout.read() if capture and proc.stdout is not None else b""
            rc = proc.wait()
        except KeyboardInterrupt:
            _kill_group(proc)
            t.join(timeout=5)
            return Completed(INTERRUPTED, b"", b"".join(err).decode(errors="replace"), interrupted=True)
        except _Hangup:
            _kill_group(proc)
            raise SystemExit(128 + signal.SIGTERM) from None
        _kill_group(proc)  # what the client leaves behind (a ProxyCommand) goes with it
    t.join(timeout=5)
    return Completed(rc, out, b"".join(err).decode(errors="replace"))


def explain(host: Host, done: Completed, remote_imitate: str | None = None) -> str | None:
    """A message for a failure of ssh or of starting imitate on the host (None for imitate's own exits)."""
    rc = done.returncode
    if done.interrupted:
        return None
    last = next((ln.strip() for ln in reversed(done.stderr.splitlines()) if ln.strip()), "")
    if rc == SSH_FAILED:
        low = done.stderr.lower()
        if "banner exchange" in low or "not responding" in low or ("timed "
                                                                   "out" in low and "connection" in low):
            t = timeouts()
            limit = (f"{t['ConnectTimeout']} s ({ENV_CONNECT_TIMEOUT})" if "not responding" not in low else
                     f"{t['ServerAliveInterval'] * t['ServerAliveCountMax']} s ({ENV_ALIVE_INTERVAL} x "
                     f"{ENV_ALIVE_COUNT})")
            return (f"{host} did not answer within {limit}: {last}. Is the host up, and is it an ssh server "
                    f"on port {host.port or 22}? Set {ENV_CONNECT_TIMEOUT} to wait longer")
        if any(s in low for s in ("permission denied", "authentication", "too many authentication failures")):
            return (f"ssh to {host} was refused: authentication failed ({last}). ssh runs with BatchMode=yes "
                    f"and cannot ask for a password: install a key with `{host.copy_id_hint()}` or load "
                    "it into ssh-agent")
        if "host key verification failed" in low or "remote host identification has changed" in low:
            return (f"ssh to {host}: the host key is unknown or has changed ({last}); connect once with "
                    f"`{host.client_hint()}` to check and accept it")
        if any(s in low for s in ("could not resolve", "name or service not known", "connection refused",
                                  "no route to host", "timed out", "network is unreachable",
                                  "connection closed", "connection reset")):
            return (f"cannot reach {host}: {last} (is the host up and its sshd listening on port "
                    f"{host.port or 22}?)")
        return f"ssh to {host} failed (exit 255): {last or 'no message from ssh'}"
    where = remote_imitate or os.environ.get(ENV_REMOTE_COMMAND, "").strip() or "imitate"
    if rc == NOT_FOUND:
        return (f"imitate was not found on {host} (`{where}`: exit 127). Install it there, or pass "
                f"--remote-imitate /path/to/.venv/bin/imitate (or set {ENV_REMOTE_COMMAND}); non-interactive "
                "ssh sessions often have a shorter PATH than a login shell")
    if rc == NOT_EXECUTABLE:
        return f"cannot execute `{where}` on {host} (exit 126): check that it is an executable file"
    return None


