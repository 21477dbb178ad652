"""Run any ``imitate`` command on another machine: what runs there, and which files travel (the ssh transport
is cli/ssh.py).

``imitate --host ssh://user@host[:port] COMMAND ...`` (or ``IMITATE_HOST=ssh://...``) runs
``imitate COMMAND ...`` on that host (``ssh -o BatchMode=yes``, the arguments shell-quoted) and prints its
standard output and error as they come, so JSON stays JSON; the exit code is the remote command's.

- ``--remote-imitate PATH`` or ``IMITATE_REMOTE_COMMAND``: how to run imitate there (default ``imitate`` on
  the remote PATH of non-interactive sessions). ``--remote-imitate`` is a path; the environment variable is a
  shell command prefix inserted as is (``IMITATE_DB=/data/imitate.db /opt/imitate/.venv/bin/imitate``).
- ``--remote-env KEY=VALUE`` (repeatable): exported on the host before imitate runs, e.g.
  ``--remote-env IMITATE_DATA_DIR=/data/imitate`` (the database, motions and robots there) or
  ``--remote-env IMITATE_DB=/data/imitate.db``. The remote command gets none of the local environment; a
  command that uses the database and would fall back to the host's home folder (no ``--db``,
  ``IMITATE_DB`` or ``IMITATE_DATA_DIR`` there) warns on stderr (:func:`warn_home_fallback`).
- ``--host local`` (or an empty value) runs locally even when ``IMITATE_HOST`` is set.

Which arguments are local files is declared on the argparse definitions themselves (:func:`ships`, called by
each command module beside the option it marks) and found in a command line by the command's own parser
(:func:`shipped`), so every option the parser knows (values, ``--opt=value``, abbreviations) is skipped
correctly:

- :data:`STDIN`: a local job file is sent over ssh as the command's standard input (the argument becomes
  ``-``); motion files it names must exist on the host (absolute paths, or relative to the remote home);
- :data:`OUT_FILE`: the file is written into a temporary folder on the host, copied back (``cat``) and the
  folder removed; the printed path is the local one, in a report and in an error;
- :data:`OUT_DIR`: the command writes into a temporary folder on the host with ``--json``; each file its
  report names (under the declared keys) is copied back into the local folder (the option's default when
  not given), the folder removed; without ``--json`` the command module's ``summary(report)`` is printed.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shlex
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import NoReturn

from cli.ssh import ENV_REMOTE_COMMAND, Completed, Host, RemoteError, explain, parse_host, ssh

ENV_HOST = "IMITATE_HOST"
ENV_VIA_SSH = "IMITATE_VIA_SSH"
"""Set (to ``1``) on the host for a command run by ``imitate --host``: the remote side warns about a
database that falls back to the home folder."""
LOCAL = ("", "local")
STDIN = "stdin"
OUT_FILE = "out-file"
OUT_DIR = "out-dir"
_SENTINEL = "\x00imitate-shipped\x00"
_ENV_KEY = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
GLOBAL_OPTIONS = ("--host", "--remote-imitate", "--remote-env")


@dataclass(frozen=True)
class Ship:
    """How a file argument travels: ``kind`` (:data:`STDIN`, :data:`OUT_FILE`, :data:`OUT_DIR`),
    ``suffixes`` (STDIN: only local files with one of these endings travel), ``report_keys`` (OUT_DIR: the
    keys of the ``--json`` report that name the files written)."""

    kind: str
    suffixes: tuple[str, ...] = ()
    report_keys: tuple[str, ...] = ()


@dataclass(frozen=True)
class Shipped:
    """A file argument found in a command line: ``args[index]`` is ``prefix + value`` (``prefix`` is
    ``--output=`` or ``-o`` when the value is attached to its option, else empty). ``index`` None: an
    :data:`OUT_DIR` option not given, ``value`` its default; ``option`` then adds it."""

    index: int | None
    prefix: str
    value: str
    ship: Ship
    option: str = ""

    def replaced(self, args: Sequence[str], value: str) -> list[str]:
        """``args`` with this argument's value replaced (or the option added with it)."""
        out = list(args)
        if self.index is None:
            return [*out, self.option, value]
        out[self.index] = self.prefix + value
        return out


def ships(action: argparse.Action, kind: str, suffixes: Sequence[str] = (),
          report_keys: Sequence[str] = ()) -> argparse.Action:
    """Mark an argument (the value ``add_argument`` returned) as a local file for ``--host``; returns it."""
    if kind not in (STDIN, OUT_FILE, OUT_DIR):
        raise ValueError(f"ships: kind {kind!r}; expected {STDIN}, {OUT_FILE} or {OUT_DIR}")
    action.remote_ship = Ship(kind, tuple(suffixes), tuple(report_keys))  # type: ignore[attr-defined]
    return action


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The global options (they are taken out of the arguments before parsing; this is for ``--help``)."""
    parser.add_argument("--host", metavar="ssh://user@host[:port]",
                        help=f"run the command on that host over ssh (default: ${ENV_HOST}; 'local' runs "
                             "here)")
    parser.add_argument("--remote-imitate", metavar="PATH",
                        help=f"imitate's path on the host (default: ${ENV_REMOTE_COMMAND} or 'imitate')")
    parser.add_argument("--remote-env", metavar="KEY=VALUE", action="append",
                        help="with --host: set this variable on the host (repeatable), e.g. "
                             "IMITATE_DATA_DIR=/data/imitate or IMITATE_DB=/data/imitate.db")


@dataclass
class Globals:
    """The global options taken out of a command line."""

    host: str | None = None
    remote_imitate: str | None = None
    remote_env: tuple[tuple[str, str], ...] = ()


def _env_pair(text: str) -> tuple[str, str]:
    key, eq, value = text.partition("=")
    if not eq or not _ENV_KEY.match(key):
        raise RemoteError(f"--remote-env {text!r}: expected KEY=VALUE with KEY a variable name")
    return key, value


def split_args(argv: Sequence[str]) -> tuple[Globals, list[str]]:
    """Take ``--host``, ``--remote-imitate`` and ``--remote-env`` (anywhere before a ``--``) out of the
    arguments."""
    found = Globals()
    env: list[tuple[str, str]] = []
    rest: list[str] = []
    args = list(argv)
    i = 0
    while i < len(args):
        a = args[i]
        if a == "--":
            rest += args[i:]
            break
        opt = next((o for o in GLOBAL_OPTIONS if a == o or a.startswith(o + "=")), None)
        if opt is None:
            rest.append(a)
            i += 1
            continue
        if a == opt:
            if i + 1 >= len(args):
                raise RemoteError(f"{opt} needs a value")
            value, i = args[i + 1], i + 2
        else:
            value, i = a[len(opt) + 1:], i + 1
        if opt == "--host":
            found.host = value
        elif opt == "--remote-imitate":
            found.remote_imitate = value
        else:
            env.append(_env_pair(value))
    found.remote_env = tuple(env)
    return found, rest


def forward(argv: Sequence[str]) -> tuple[int | None, list[str]]:
    """Run the command remotely if ``--host``/``IMITATE_HOST`` says so: ``(exit code, [])``; else
    ``(None, the arguments without the remote options)``."""
    try:
        g, rest = split_args(argv)
        host_url = os.environ.get(ENV_HOST, "") if g.host is None else g.host
        if host_url.strip() in LOCAL:
            for given, opt in ((g.remote_imitate, "--remote-imitate"), (g.remote_env, "--remote-env")):
                if given:
                    raise RemoteError(f"{opt} needs --host (or IMITATE_HOST)")
            return None, rest
        host = parse_host(host_url)
    except RemoteError as e:
        print(f"imitate: error: {e}", file=sys.stderr)
        return 2, []
    return run(host, rest, g.remote_imitate, g.remote_env), []


def remote_command(args: Sequence[str], remote_imitate: str | None = None,
                   env: Sequence[tuple[str, str]] = ()) -> str:
    """The shell command line run on the host: the exported variables (:data:`ENV_VIA_SSH` and ``env``),
    imitate's path or prefix, then the quoted arguments."""
    if remote_imitate:
        prefix = shlex.quote(remote_imitate)
    else:
        prefix = os.environ.get(ENV_REMOTE_COMMAND, "").strip() or "imitate"
    exports = " ".join(f"{k}={shlex.quote(v)}" for k, v in ((ENV_VIA_SSH, "1"), *env))
    return f"export {exports}; {prefix} {shlex.join(args)}".rstrip()


def warn_home_fallback(args: argparse.Namespace) -> None:
    """On the host of an ``imitate --host`` command: warn on stderr when the command uses the database and
    it falls back to the home folder (no ``--db``, ``IMITATE_DB`` or ``IMITATE_DATA_DIR`` there)."""
    if os.environ.get(ENV_VIA_SSH) != "1" or not hasattr(args, "db") or args.db:
        return
    if os.environ.get("IMITATE_DB") or os.environ.get("IMITATE_DATA_DIR"):
        return
    from db import default_db_path

    print(f"imitate: warning: no --db, IMITATE_DB or IMITATE_DATA_DIR on this host: using "
          f"{default_db_path()} in its home folder; choose with --remote-env IMITATE_DATA_DIR=DIR "
          "(or IMITATE_DB=FILE)",
          file=sys.stderr)


# ------------------------------------------------------------------------------------ files, from the parser
class _Refused(Exception):  # noqa: N818 - control flow of the trial parse
    """The command line does not parse (the host will say why)."""


def _lenient(parser: argparse.ArgumentParser) -> None:
    """Make ``parser`` and its sub-parsers raise instead of exiting, and accept any value of any option
    (the host may know robots or methods this machine does not): only the shape of the line matters."""
    def refuse(message: str) -> NoReturn:
        raise _Refused(message)

    parser.error = refuse  # type: ignore[method-assign]
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                _lenient(sub)
        else:
            action.type = None
            action.choices = None


def _parse(parser: argparse.ArgumentParser, args: Sequence[str]) -> argparse.Namespace | None:
    try:
        return parser.parse_known_args(list(args))[0]
    except (_Refused, SystemExit):
        return None


def _command_parser(command: str) -> tuple[argparse.ArgumentParser, list[tuple[argparse.Action, Ship]]]:
    """The lenient parser of ``command``'s module and the arguments of ``command`` marked by :func:`ships`."""
    from cli import COMMANDS, build_parser

    if command not in COMMANDS:
        return argparse.ArgumentParser(), []
    parser = build_parser(command)
    _lenient(parser)
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices[command]
    return parser, [(a, a.remote_ship) for a in sub._actions if hasattr(a, "remote_ship")]


def shipped(args: Sequence[str]) -> list[Shipped]:
    """The file arguments given in ``args`` (a command and its arguments), found by the command's parser:
    each candidate token in turn is replaced by a sentinel, and the one the parser then puts in the
    argument's place is it."""
    if not args or {"-h", "--help"} & set(args[1:]):
        return []
    parser, marked = _command_parser(args[0])
    ns = _parse(parser, args) if marked else None
    out: list[Shipped] = []
    for action, ship in marked if ns is not None else []:
        value = getattr(ns, action.dest, None)
        if value is action.default and ship.kind == OUT_DIR and action.option_strings and value:
            out.append(Shipped(None, "", str(value), ship, action.option_strings[-1]))
            continue
        if not isinstance(value, str) or not value:
            continue
        for i in range(1, len(args)):
            tok = args[i]
            if not tok.endswith(value):
                continue
            prefix = tok[:len(tok) - len(value)]
            trial = _parse(parser, [*args[:i], prefix + _SENTINEL, *args[i + 1:]])
            if trial is not None and getattr(trial, action.dest, None) == _SENTINEL:
                out.append(Shipped(i, prefix, value, ship))
                break
    return out


# ------------------------------------------------------------------------------------------------ commands
def _report(host: Host, done: Completed, remote_imitate: str | None) -> int:
    if done.interrupted:
        print("imitate: interrupted", file=sys.stderr)
        return done.returncode
    msg = explain(host, done, remote_imitate)
    if msg:
        print(f"imitate: error: {msg}", file=sys.stderr)
    return done.returncode


@dataclass(frozen=True)
class _Call:
    """One remote command: where, how imitate is started there, with which variables."""

    host: Host
    remote_imitate: str | None
    env: tuple[tuple[str, str], ...]

    def command(self, args: Sequence[str]) -> str:
        return remote_command(args, self.remote_imitate, self.env)

    def report(self, done: Completed) -> int:
        return _report(self.host, done, self.remote_imitate)


def run(host: Host, args: Sequence[str], remote_imitate: str | None = None,
        env: Sequence[tuple[str, str]] = ()) -> int:
    """Run ``imitate ARGS`` on ``host`` (files moved as :func:`shipped` finds them); returns its exit code."""
    call = _Call(host, remote_imitate, tuple(env))
    args = list(args)
    try:
        files = shipped(args)
        for f in files:
            if f.ship.kind == OUT_DIR:
                return _out_dir(call, args, f)
            if f.ship.kind == OUT_FILE:
                return _out_file(call, args, f)
        stdin, inherit = None, False
        for f in files:
            if f.value == "-":
                inherit = True
            elif Path(f.value).is_file() and (not f.ship.suffixes
                                              or f.value.lower().endswith(f.ship.suffixes)):
                stdin = Path(f.value).read_bytes()
                args = f.replaced(args, "-")
        done = ssh(host, call.command(args), stdin=stdin, inherit_stdin=inherit and stdin is None)
        return call.report(done)
    except RemoteError as e:
        print(f"imitate: error: {e}", file=sys.stderr)
        return 2


def _mktemp(call: _Call, what: str) -> tuple[str | None, int]:
    made = ssh(call.host, f'mktemp -d "${{TMPDIR:-/tmp}}/imitate-{what}.XXXXXX"', capture=True)
    if made.returncode != 0:
        return None, call.report(made)
    return made.stdout.decode().strip(), 0


def _fetch(call: _Call, remote_path: str, local: Path) -> int:
    """Copy ``remote_path`` on the host to ``local`` (written whole or not at all); 0 or an exit code."""
    data = ssh(call.host, f"cat {shlex.quote(remote_path)}", capture=True)
    if data.returncode != 0:
        print(f"imitate: error: the command ran on {call.host} but copying {remote_path} back failed",
              file=sys.stderr)
        return call.report(data) or 1
    local.parent.mkdir(parents=True, exist_ok=True)
    tmp = local.with_name(local.name + ".part")
    tmp.write_bytes(data.stdout)
    os.replace(tmp, local)
    return 0


def _out_file(call: _Call, args: list[str], f: Shipped) -> int:
    """Write the file on the host into a temporary folder, copy it back, remove the folder."""
    local = Path(f.value)
    tmpdir, code = _mktemp(call, args[0])
    if tmpdir is None:
        return code
    remote_out = f"{tmpdir}/{local.name}"
    try:
        # stderr is held back and shown with the user's OUT in place of the host's temporary path
        done = ssh(call.host, call.command(f.replaced(args, remote_out)), capture=True, echo_stderr=False)
        sys.stderr.write(done.stderr.replace(remote_out, str(local)))
        if done.returncode != 0:
            sys.stdout.write(done.stdout.decode(errors="replace").replace(remote_out, str(local)))
            return call.report(done)
        code = _fetch(call, remote_out, local)
    finally:
        ssh(call.host, f"rm -rf {shlex.quote(tmpdir)}", echo_stderr=False)
    if code:
        return code
    text = done.stdout.decode(errors="replace")
    try:
        report = json.loads(text) if "--json" in args else None
    except json.JSONDecodeError:
        report = None
    if isinstance(report, dict) and "path" in report:
        report["path"] = str(local)
        print(json.dumps(report, indent=2))
    else:
        sys.stdout.write(text.replace(remote_out, str(local)))
    sys.stdout.flush()
    return 0


def _summary(command: str, report: dict[str, object]) -> str:
    """The command's own text for its report (its module's ``summary(report)``)."""
    import importlib

    from cli import COMMANDS

    return str(importlib.import_module(f"cli.{COMMANDS[command]}").summary(report))


def _out_dir(call: _Call, args: list[str], f: Shipped) -> int:
    """Run into a temporary folder on the host (with ``--json``), copy each file the report names back into
    the local folder, remove the folder; print the report with the local paths."""
    local_dir = Path(f.value)
    want_json = "--json" in args
    tmpdir, code = _mktemp(call, args[0])
    if tmpdir is None:
        return code
    run_args = [*f.replaced(args, tmpdir), *([] if want_json else ["--json"])]
    try:
        done = ssh(call.host, call.command(run_args), capture=True)
        if done.returncode != 0:
            sys.stdout.write(done.stdout.decode(errors="replace"))
            return call.report(done)
        try:
            report = json.loads(done.stdout.decode())
        except json.JSONDecodeError:
            print(f"imitate: error: the {args[0]} on {call.host} did not print its JSON report",
                  file=sys.stderr)
            return 1
        for key in f.ship.report_keys:
            remote_path = report.get(key)
            if not remote_path:
                continue
            if not str(remote_path).startswith(tmpdir + "/"):
                print(f"imitate: error: the {args[0]} on {call.host} wrote {remote_path}, outside {tmpdir}",
                      file=sys.stderr)
                return 1
            local = local_dir / Path(remote_path).name
            if code := _fetch(call, str(remote_path), local):
                return code
            report[key] = str(local)
    finally:
        ssh(call.host, f"rm -rf {shlex.quote(tmpdir)}", echo_stderr=False)
    print(json.dumps(report, indent=2) if want_json else _summary(args[0], report))
    sys.stdout.flush()
    return 0
