"""Run any ``imitate`` command on another machine through the system ``ssh`` client.

``imitate --host ssh://user@host[:port] COMMAND ...`` (or ``IMITATE_HOST=ssh://...``) runs
``imitate COMMAND ...`` on that host (``ssh -o BatchMode=yes``, the arguments shell-quoted) and prints its
standard output and error as they come, so JSON stays JSON; the exit code is the remote command's.

- ``--remote-imitate PATH`` or ``IMITATE_REMOTE_COMMAND``: how to run imitate there (default ``imitate`` on
  the remote PATH of non-interactive sessions). ``--remote-imitate`` is a path; the environment variable is a
  shell command prefix inserted as is (``IMITATE_DB=/data/imitate.db /opt/imitate/.venv/bin/imitate``).
- ``IMITATE_SSH_COMMAND``: the ssh client and its options (default ``ssh``), like git's ``GIT_SSH_COMMAND``.
- ``--host local`` (or an empty value) runs locally even when ``IMITATE_HOST`` is set.
- ``export ... -o OUT`` writes OUT on the local side: the file is exported into a temporary folder on the
  host, copied back over ssh (``cat``), and the folder removed; the printed path is the local one, in a
  report and in an error (an export refused names OUT, not the host's temporary folder).
- ``render ... [-o OUT]`` writes its files in OUT on the local side (default ``./imitate-render``): they are
  rendered into a temporary folder on the host, each copied back over ssh, and the folder removed.
- ``submit JOB.toml`` with a job file that exists locally sends the file over ssh (as ``submit -`` on the
  host's standard input); motion files it names must exist on the host (absolute paths, or relative to the
  remote home folder).

Failures get a message that says what to do: ssh's own errors (exit 255: host unreachable, authentication
refused, unknown host key), imitate missing on the host (127) or not executable there (126).

Timeouts, passed to ssh as ``-o`` options after those of ``IMITATE_SSH_COMMAND`` (ssh takes the first value
it is given, so an ``-o`` there wins; both win over the ssh config files):

- ``IMITATE_SSH_CONNECT_TIMEOUT`` (s, default :data:`CONNECT_TIMEOUT_S`): ssh's ``ConnectTimeout``, the
  longest wait for the TCP connection and the server's first words; a host that accepts and never speaks
  fails after it with "did not answer";
- ``IMITATE_SSH_ALIVE_INTERVAL`` (s, default :data:`ALIVE_INTERVAL_S`) and ``IMITATE_SSH_ALIVE_COUNT``
  (default :data:`ALIVE_COUNT`): ``ServerAliveInterval``/``ServerAliveCountMax``, so a session whose host
  goes silent ends after interval x count seconds instead of hanging.

The ssh client runs in its own session (Ctrl-C reaches imitate alone, which then ends ssh: exit 130, no ssh
error), is killed by the kernel if imitate dies (``PR_SET_PDEATHSIG``, Linux), and its whole process group
(ProxyCommand children included) is killed when it ends, when imitate gets SIGTERM or SIGHUP, and on Ctrl-C.
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import json
import os
import shlex
import signal
import subprocess
import sys
import threading
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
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

_SUBMIT_VALUE_OPTIONS = {"--method", "--seed", "--generations", "--stability-generations", "--population",
                         "--keep-every", "--db"}
_EXPORT_OUT_OPTIONS = ("-o", "--output", "--out")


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


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The global options (they are taken out of the arguments before parsing; this is for ``--help``)."""
    parser.add_argument("--host", metavar="ssh://user@host[:port]",
                        help=f"run the command on that host over ssh (default: ${ENV_HOST}; 'local' runs "
                             "here)")
    parser.add_argument("--remote-imitate", metavar="PATH",
                        help=f"imitate's path on the host (default: ${ENV_REMOTE_COMMAND} or 'imitate')")


def split_args(argv: Sequence[str]) -> tuple[str | None, str | None, list[str]]:
    """Take ``--host`` and ``--remote-imitate`` (anywhere before a ``--``) out of the arguments."""
    host = remote = None
    rest: list[str] = []
    it = iter(range(len(argv)))
    args = list(argv)
    for i in it:
        a = args[i]
        if a == "--":
            rest += args[i:]
            break
        for opt in ("--host", "--remote-imitate"):
            if a == opt or a.startswith(opt + "="):
                if a == opt:
                    if i + 1 >= len(args):
                        raise RemoteError(f"{opt} needs a value")
                    value = args[i + 1]
                    next(it)
                else:
                    value = a[len(opt) + 1:]
                if opt == "--host":
                    host = value
                else:
                    remote = value
                break
        else:
            rest.append(a)
    return host, remote, rest


def forward(argv: Sequence[str]) -> tuple[int | None, list[str]]:
    """Run the command remotely if ``--host``/``IMITATE_HOST`` says so: ``(exit code, [])``; else
    ``(None, the arguments without the remote options)``."""
    try:
        host_url, remote_imitate, rest = split_args(argv)
        if host_url is None:
            host_url = os.environ.get(ENV_HOST, "")
        if host_url.strip() in LOCAL:
            if remote_imitate is not None:
                raise RemoteError("--remote-imitate needs --host (or IMITATE_HOST)")
            return None, rest
        host = parse_host(host_url)
    except RemoteError as e:
        print(f"imitate: error: {e}", file=sys.stderr)
        return 2, []
    return run(host, rest, remote_imitate), []


# ---------------------------------------------------------------------------------------------- ssh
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
    return [*base, "-o", "BatchMode=yes", *opts, *(["-p", str(host.port)] if host.port else []), "--",
            host.target,
            command]


def remote_command(args: Sequence[str], remote_imitate: str | None = None) -> str:
    """The shell command line run on the host: imitate's path or prefix, then the quoted arguments."""
    if remote_imitate:
        prefix = shlex.quote(remote_imitate)
    else:
        prefix = os.environ.get(ENV_REMOTE_COMMAND, "").strip() or "imitate"
    return f"{prefix} {shlex.join(args)}".rstrip()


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


def _die_with_parent() -> None:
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
                preexec_fn=_die_with_parent,  # imitate starts no thread before this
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
                    f"and cannot ask for a password: install a key with `ssh-copy-id {host.target}` or load "
                    "it into ssh-agent")
        if "host key verification failed" in low or "remote host identification has changed" in low:
            return (f"ssh to {host}: the host key is unknown or has changed ({last}); connect once with "
                    f"`ssh {host.target}` to check and accept it")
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


def _report(host: Host, done: Completed, remote_imitate: str | None) -> int:
    if done.interrupted:
        print("imitate: interrupted", file=sys.stderr)
        return done.returncode
    msg = explain(host, done, remote_imitate)
    if msg:
        print(f"imitate: error: {msg}", file=sys.stderr)
    return done.returncode


# ---------------------------------------------------------------------------------------------- commands
def _submit_file_index(args: Sequence[str]) -> int | None:
    """Index of ``submit``'s job-file argument if it is a local TOML file, else None."""
    i = 1
    while i < len(args):
        a = args[i]
        if a.startswith("-") and a != "-":
            i += 2 if a in _SUBMIT_VALUE_OPTIONS else 1
            continue
        return i if a.lower().endswith(".toml") and Path(a).is_file() else None
    return None


def _out_index(args: Sequence[str]) -> int | None:
    """Index of the value of export's ``-o/--output`` option (or of the ``--output=`` argument itself)."""
    for i, a in enumerate(args):
        if a in _EXPORT_OUT_OPTIONS and i + 1 < len(args):
            return i + 1
        if any(a.startswith(o + "=") for o in _EXPORT_OUT_OPTIONS[1:]):
            return i
    return None


def run(host: Host, args: Sequence[str], remote_imitate: str | None = None) -> int:
    """Run ``imitate ARGS`` on ``host``; returns its exit code."""
    args = list(args)
    try:
        if args and args[0] == "render" and not {"-h", "--help"} & set(args[1:]):
            return _render(host, args, remote_imitate)
        if args and args[0] == "export" and (i := _out_index(args)) is not None:
            value = args[i].split("=", 1)[1] if args[i].startswith("--") else args[i]
            return _export(host, args, i, Path(value), remote_imitate)
        stdin = None
        if args and args[0] == "submit" and (k := _submit_file_index(args)) is not None:
            stdin = Path(args[k]).read_bytes()
            args[k] = "-"
        inherit = bool(args) and args[0] == "submit" and "-" in args[1:] and stdin is None
        done = ssh(host, remote_command(args, remote_imitate), stdin=stdin, inherit_stdin=inherit)
        return _report(host, done, remote_imitate)
    except RemoteError as e:
        print(f"imitate: error: {e}", file=sys.stderr)
        return 2


def _export(host: Host, args: list[str], i: int, local: Path, remote_imitate: str | None) -> int:
    """Export on the host into a temporary folder, copy the file back, remove the folder."""
    made = ssh(host, 'mktemp -d "${TMPDIR:-/tmp}/imitate-export.XXXXXX"', capture=True)
    if made.returncode != 0:
        return _report(host, made, remote_imitate)
    tmpdir = made.stdout.decode().strip()
    remote_out = f"{tmpdir}/{local.name}"
    args = list(args)
    args[i] = f"{args[i].split('=', 1)[0]}={remote_out}" if args[i].startswith("--") else remote_out
    try:
        # stderr is held back and shown with the user's OUT in place of the host's temporary path
        done = ssh(host, remote_command(args, remote_imitate), capture=True, echo_stderr=False)
        sys.stderr.write(done.stderr.replace(remote_out, str(local)))
        if done.returncode != 0:
            sys.stdout.write(done.stdout.decode(errors="replace").replace(remote_out, str(local)))
            return _report(host, done, remote_imitate)
        data = ssh(host, f"cat {shlex.quote(remote_out)}", capture=True)
        if data.returncode != 0:
            print(f"imitate: error: the export ran on {host} but copying {remote_out} back failed",
                  file=sys.stderr)
            return _report(host, data, remote_imitate) or 1
    finally:
        ssh(host, f"rm -rf {shlex.quote(tmpdir)}", echo_stderr=False)
    local.parent.mkdir(parents=True, exist_ok=True)
    tmp = local.with_name(local.name + ".part")
    tmp.write_bytes(data.stdout)
    os.replace(tmp, local)
    text = done.stdout.decode(errors="replace")
    if "--json" in args:
        try:
            report = json.loads(text)
        except json.JSONDecodeError:
            sys.stdout.write(text.replace(remote_out, str(local)))
        else:
            if isinstance(report, dict) and "path" in report:
                report["path"] = str(local)
            print(json.dumps(report, indent=2))
    else:
        sys.stdout.write(text.replace(remote_out, str(local)))
    sys.stdout.flush()
    return 0


def _render(host: Host, args: list[str], remote_imitate: str | None) -> int:
    """Render on the host into a temporary folder (with ``--json``), copy each file it names back into the
    local output folder, remove the folder; print the report with the local paths."""
    from cli.render_cmd import summary

    args = list(args)
    i = _out_index(args)
    local_dir = Path("imitate-render")
    if i is not None:
        local_dir = Path(args[i].split("=", 1)[1] if args[i].startswith("--") else args[i])
        del args[i - (0 if args[i].startswith("--") else 1):i + 1]
    want_json = "--json" in args
    made = ssh(host, 'mktemp -d "${TMPDIR:-/tmp}/imitate-render.XXXXXX"', capture=True)
    if made.returncode != 0:
        return _report(host, made, remote_imitate)
    tmpdir = made.stdout.decode().strip()
    run_args = [*args, "--output", tmpdir, *([] if want_json else ["--json"])]
    try:
        done = ssh(host, remote_command(run_args, remote_imitate), capture=True)
        if done.returncode != 0:
            sys.stdout.write(done.stdout.decode(errors="replace"))
            return _report(host, done, remote_imitate)
        try:
            report = json.loads(done.stdout.decode())
        except json.JSONDecodeError:
            print(f"imitate: error: the render on {host} did not print its JSON report", file=sys.stderr)
            return 1
        for key in ("sheet", "animation", "video"):
            remote_path = report.get(key)
            if not remote_path:
                continue
            if not str(remote_path).startswith(tmpdir + "/"):
                print(f"imitate: error: the render on {host} wrote {remote_path}, outside {tmpdir}",
                      file=sys.stderr)
                return 1
            data = ssh(host, f"cat {shlex.quote(remote_path)}", capture=True)
            if data.returncode != 0:
                print(f"imitate: error: the render ran on {host} but copying {remote_path} back failed",
                      file=sys.stderr)
                return _report(host, data, remote_imitate) or 1
            local = local_dir / Path(remote_path).name
            local.parent.mkdir(parents=True, exist_ok=True)
            tmp = local.with_name(local.name + ".part")
            tmp.write_bytes(data.stdout)
            os.replace(tmp, local)
            report[key] = str(local)
    finally:
        ssh(host, f"rm -rf {shlex.quote(tmpdir)}", echo_stderr=False)
    print(json.dumps(report, indent=2) if want_json else summary(report))
    sys.stdout.flush()
    return 0
