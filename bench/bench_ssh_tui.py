"""The TUI's job screen over SSH on 127.0.0.1: ``python -m bench.bench_ssh_tui [--polls N] [--json]``.

A real sshd (tests/ssh_server.py: its own keys, config and port on 127.0.0.1) serves the snapshot tests'
database (4 jobs, 82 generations). What the job screen does to open and on every poll
(:class:`tui.data.CliSource`: ``job(id)`` and ``events(id)``, i.e. ``imitate --host H show ID --history
--json`` and ``imitate --host H logs ID --json``) runs N times, through the TUI's source (one shared ssh
connection, :class:`tui.data.remote.SshMaster`) and, interleaved, through a CLI whose every call connects
alone; for each the wall time and the CPU time:

- here: the ``imitate`` processes and their ssh clients (``RUSAGE_CHILDREN`` around each poll);
- on the host's side: sshd's processes and the remote ``imitate`` (the CPU time, own and reaped
  children's, of sshd's process tree from ``/proc``, before and after; Linux).

Baseline in the same run, interleaved: the same two reads through the CLI here (:class:`tui.data.Cli`
without a host: the same processes, no ssh). Goals (issue 21): the screen opens in <= 2 s, a poll costs
<= 0.3 s of CPU. The medians are printed; the machine may be shared, so compare the ratios.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from ssh_server import start_sshd
from tui_support import snapshot_db

from tui.data.cli import Cli
from tui.data.remote import CliSource

JOB = 2
"""The snapshot database's mixed run (it has history and events)."""


def _children_cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _tree_cpu_s(root: int) -> float:
    """CPU time (s) of process ``root`` and its living descendants, each with its reaped children's."""
    stats: dict[int, tuple[int, float]] = {}
    tick = os.sysconf("SC_CLK_TCK")
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            fields = (d / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        stats[int(d.name)] = (int(fields[1]), sum(int(x) for x in fields[11:15]) / tick)
    total, todo = 0.0, [root]
    while todo:
        pid = todo.pop()
        total += stats.get(pid, (0, 0.0))[1]
        todo += [c for c, (ppid, _) in stats.items() if ppid == pid]
    return total


def _poll(source: CliSource, sshd: int) -> tuple[float, float, float]:
    """One job screen read (``job`` then ``events``): (wall s, CPU s here, CPU s on the host's side)."""
    c0, r0, t0 = _children_cpu_s(), _tree_cpu_s(sshd), time.perf_counter()
    source.job(JOB)
    source.events(JOB)
    return time.perf_counter() - t0, _children_cpu_s() - c0, _tree_cpu_s(sshd) - r0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--polls", type=int, default=10)
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    bin_dir = Path(sys.executable).parent
    with tempfile.TemporaryDirectory() as tmp:
        db = snapshot_db(Path(tmp) / "bench.db")
        srv = start_sshd(Path(tmp) / "sshd", [str(bin_dir)])
        old = os.environ.get("IMITATE_SSH_COMMAND")
        os.environ["IMITATE_SSH_COMMAND"] = srv.ssh_command()
        try:
            shared = CliSource(host=srv.url, db=db)
            alone = CliSource(cli=Cli(host=srv.url, db=db))
            local = CliSource(cli=Cli(db=db))
            first = _poll(shared, srv.proc.pid)  # the screen opening: connection, first reads
            runs: dict[str, list[tuple[float, float, float]]] = {"shared": [], "alone": [], "local": []}
            for _ in range(args.polls):
                for name, source in (("shared", shared), ("alone", alone), ("local", local)):
                    runs[name].append(_poll(source, srv.proc.pid))
            shared.close()
        finally:
            srv.stop()
            if old is None:
                os.environ.pop("IMITATE_SSH_COMMAND", None)
            else:
                os.environ["IMITATE_SSH_COMMAND"] = old
    med = {name: [statistics.median(r[i] for r in rs) for i in range(3)] for name, rs in runs.items()}
    cpu = {name: m[1] + m[2] for name, m in med.items()}
    out = {"polls": args.polls, "open_wall_s": first[0], "open_cpu_s": first[1] + first[2],
           **{f"{n}_{k}": v for n, m in med.items() for k, v in zip(("wall_s", "cpu_here_s", "cpu_host_s"), m,
                                                                      strict=True)},
           "shared_cpu_s": cpu["shared"], "alone_cpu_s": cpu["alone"], "local_cpu_s": cpu["local"],
           "wall_ratio": med["shared"][0] / med["local"][0], "cpu_ratio": cpu["shared"] / cpu["local"]}
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"job screen opened over ssh: {first[0]:.2f} s wall, {first[1] + first[2]:.2f} s CPU "
          "(goal <= 2 s wall)")
    for name, what in (("shared", "poll over ssh, the TUI's shared connection"),
                       ("alone", "poll over ssh, a connection per call"),
                       ("local", "the same reads by the CLI here, no ssh (baseline)")):
        w, here, host = med[name]
        print(f"{what}: {w:.2f} s wall; CPU {here:.2f} s here + {host:.2f} s host side = {here + host:.2f} s")
    print(f"(medians of {args.polls}; goal <= 0.3 s CPU per poll) ratio shared / baseline: wall "
          f"{out['wall_ratio']:.2f}, CPU {out['cpu_ratio']:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
