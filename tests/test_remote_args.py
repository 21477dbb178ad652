"""Which arguments of a command line are local files for ``--host``, found by the command's own parser
(cli/remote.py), and the global remote options; the end-to-end checks over a real sshd are in test_ssh.py.
"""

from __future__ import annotations

import argparse

import pytest

from cli import COMMANDS, build_parser, remote
from cli.ssh import Completed as Done
from cli.ssh import Host, RemoteError, explain


def _commands() -> dict[str, argparse.ArgumentParser]:
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def _marked(p: argparse.ArgumentParser) -> list[argparse.Action]:
    return [a for a in p._actions if hasattr(a, "remote_ship")]


SHIPPING = {c: p for c, p in _commands().items() if _marked(p)}


def test_the_commands_that_ship_files_are_declared_on_their_parsers() -> None:
    assert set(SHIPPING) == {"submit", "cv", "export", "render"}
    assert all(c in COMMANDS for c in SHIPPING)


def _sample(action: argparse.Action) -> list[str]:
    """A valid value (or values) for an option that takes one."""
    if action.choices:
        return [str(next(iter(action.choices)))]
    n = action.nargs
    count = 2 if n in ("+", "*") else n if isinstance(n, int) else 1
    value = "3" if action.type in (int, float) else "x"
    return [value] * count


def _value_options(p: argparse.ArgumentParser) -> list[argparse.Action]:
    return [a for a in p._actions if a.option_strings and a.nargs != 0 and not hasattr(a, "remote_ship")
            and not isinstance(a, argparse._HelpAction)]


def _base(command: str, p: argparse.ArgumentParser) -> tuple[list[str], str]:
    """A minimal valid command line and the file value in it."""
    (marked,) = _marked(p)
    if marked.option_strings:  # export -o OUT, render -o OUT
        return [command, "1", marked.option_strings[0], "out/f.csv"], "out/f.csv"
    return [command, "job.toml"], "job.toml"


CASES = [(c, a.option_strings[-1]) for c, p in SHIPPING.items() for a in _value_options(p)]


@pytest.mark.parametrize(("command", "option"), CASES, ids=[f"{c} {o}" for c, o in CASES])
def test_every_option_that_takes_a_value_before_the_file_is_skipped(command: str, option: str) -> None:
    """``imitate --host H submit --teacher khr2hv job.toml`` sent no job file: every value-taking option,
    in both spellings, placed before the file argument, leaves the file found at its place."""
    p = SHIPPING[command]
    action = next(a for a in p._actions if option in a.option_strings)
    base, value = _base(command, p)
    for opt_args in ([option, *_sample(action)], [f"{option}={_sample(action)[0]}"]):
        if "=" in opt_args[0] and action.nargs not in (None, "?", 1):
            continue  # --times=1 2 is not a spelling argparse takes
        args = [base[0], *opt_args, *base[1:]]
        if not _marked(p)[0].option_strings and action.nargs in ("+", "*"):
            args = [base[0], *base[1:], *opt_args]  # a list option would swallow a positional after it
        found = remote.shipped(args)
        assert [(f.index, f.value) for f in found] == [(args.index(value), value)], args


def test_the_file_is_told_apart_from_an_equal_option_value() -> None:
    args = ["export", "1", "--motion", "out.csv", "--output=out.csv"]
    assert [(f.index, f.prefix) for f in remote.shipped(args)] == [(4, "--output=")]
    args = ["export", "1", "--out", "a.csv"]  # an abbreviation argparse accepts
    assert [(f.index, f.value) for f in remote.shipped(args)] == [(3, "a.csv")]
    args = ["export", "1", "-oa.csv"]
    (f,) = remote.shipped(args)
    assert (f.index, f.prefix, f.value) == (2, "-o", "a.csv")
    assert f.replaced(args, "/t/a.csv")[2] == "-o/t/a.csv"


def test_a_render_without_an_output_folder_gets_its_default() -> None:
    (f,) = remote.shipped(["render", "1", "--motion", "kick"])
    assert f.index is None and f.value == "imitate-render"
    assert f.replaced(["render", "1"], "/tmp/x")[-2:] == ["--output", "/tmp/x"]


def test_values_the_host_may_know_and_this_machine_not_still_parse() -> None:
    (f,) = remote.shipped(["submit", "--teacher", "robot_only_there", "--method", "new", "job.toml"])
    assert f.index == 5
    assert remote.shipped(["submit", "--help"]) == [] and remote.shipped(["jobs"]) == []
    assert remote.shipped(["submit"]) == []  # does not parse: the host says why


def test_remote_env_is_exported_before_imitate_and_quoted() -> None:
    g, rest = remote.split_args(["--remote-env", "IMITATE_DB=/d b/x.db", "jobs", "--remote-env=A=1",
                                 "--host", "ssh://h", "--json"])
    assert rest == ["jobs", "--json"] and g.host == "ssh://h"
    assert g.remote_env == (("IMITATE_DB", "/d b/x.db"), ("A", "1"))
    cmd = remote.remote_command(rest, "/opt/imitate", g.remote_env)
    assert cmd == "export IMITATE_VIA_SSH=1 IMITATE_DB='/d b/x.db' A=1; /opt/imitate jobs --json"
    for bad in ("NOEQUALS", "1X=2", "A B=1"):
        with pytest.raises(RemoteError, match="expected KEY=VALUE"):
            remote.split_args(["--remote-env", bad, "jobs"])


def test_remote_env_without_a_host_is_refused(capsys: pytest.CaptureFixture[str],
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("IMITATE_HOST", raising=False)
    assert remote.forward(["--remote-env", "A=1", "jobs"]) == (2, [])
    assert "--remote-env needs --host" in capsys.readouterr().err


def test_every_hint_carries_the_port_and_user_as_given(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("IMITATE_SSH_COMMAND", raising=False)
    host = Host("127.0.0.1", "root", 22522)
    denied = explain(host, Done(255, b"", "root@127.0.0.1: Permission denied (publickey).\n"))
    assert denied is not None and "`ssh-copy-id -p 22522 root@127.0.0.1`" in denied
    unknown = explain(host, Done(255, b"", "Host key verification failed.\n"))
    assert unknown is not None and "connect once with `ssh -p 22522 root@127.0.0.1`" in unknown
    monkeypatch.setenv("IMITATE_SSH_COMMAND", "ssh -F /my/config")
    unknown = explain(host, Done(255, b"", "Host key verification failed.\n"))
    assert unknown is not None and "`ssh -F /my/config -p 22522 root@127.0.0.1`" in unknown
    plain = explain(Host("lab"), Done(255, b"", "Host key verification failed.\n"))
    assert plain is not None and "`ssh -F /my/config lab`" in plain


def test_the_commands_the_tui_sends_straight_to_ssh_ship_no_file() -> None:
    from tui.data.remote import DIRECT

    commands = _commands()
    assert set(commands) >= DIRECT
    assert not [c for c in DIRECT if _marked(commands[c])]
