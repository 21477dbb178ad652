"""``imitate scheduler`` and ``imitate worker``: a Dask cluster for the daemon's stability episodes.

``imitate daemon start --cluster tcp://HOST:8786`` (or ``IMITATE_CLUSTER``) sends the episodes to it; see
engine.cluster and the README, "Scaling out on a Dask cluster".
"""

from __future__ import annotations

import argparse
import os
import re
import sys

from cli import CliError
from cli.common import print_json
from engine import cluster


def register(sub: argparse._SubParsersAction) -> None:
    s = sub.add_parser("scheduler",
                       help="run a Dask scheduler for the daemon's stability episodes (foreground)")
    s.add_argument("--host", default="127.0.0.1",
                   help="address to listen on (default 127.0.0.1: this machine only; a lab network's own "
                        "address to reach other machines, see the README)")
    s.add_argument("--port", type=int, default=8786, help="port (default 8786; 0: any free port)")
    s.add_argument("--tls", action="store_true",
                   help="listen on tls:// (certificates from Dask's configuration, distributed.comm.tls)")
    s.add_argument("--dashboard", default=None, metavar="HOST:PORT",
                   help="also serve Dask's dashboard there (needs bokeh; default: no dashboard)")
    s.add_argument("--json", action="store_true", help="print {\"address\"} once listening")
    s.set_defaults(func=scheduler)

    w = sub.add_parser("worker", help="run Dask workers that simulate stability episodes (foreground)")
    w.add_argument("--cluster", default=None, metavar="ADDRESS",
                   help=f"the scheduler, tcp://HOST:PORT or tls://HOST:PORT (default: ${cluster.ENV_VAR})")
    w.add_argument("--nworkers", type=int, default=None,
                   help=f"worker processes, 1..{max_workers()} (default: one per core, "
                        f"{os.cpu_count() or 1})")
    w.add_argument("--nthreads", type=int, default=1,
                   help=f"threads per worker process, 1..{MAX_THREADS} (default 1)")
    w.add_argument("--host", default=None,
                   help="address the workers listen on (default: the one that reaches the scheduler)")
    w.add_argument("--timeout", type=float, default=30.0, metavar="S",
                   help=f"give up if the scheduler does not answer within S seconds (default 30; at most "
                        f"{MAX_TIMEOUT_S:g})")
    w.add_argument("--rejoin", type=float, default=300.0, metavar="S",
                   help="after losing the scheduler, keep trying to rejoin it for S seconds, then exit 2 so "
                        f"that a supervisor restarts the workers (default 300; 0..{MAX_REJOIN_S:g})")
    w.add_argument("--memory-limit", default="auto",
                   help="per worker process, as Dask takes it (default auto)")
    w.add_argument("--json", action="store_true", help="print {\"workers\": [address, ...]} once connected")
    w.set_defaults(func=worker)


MAX_THREADS = 64
"""Most threads per worker process (a thread simulates on one core)."""
MAX_TIMEOUT_S = 3600.0
"""Longest ``--timeout`` (s) for the first answer of the scheduler."""
MAX_REJOIN_S = 7 * 86400.0
"""Longest ``--rejoin`` (s): a week."""
_HOST_PORT = re.compile(r"^(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):(\d{1,5})$")


def max_workers() -> int:
    """Most worker processes one ``imitate worker`` starts: four per core (each is a Python process of about
    200 MB; more only queue for the cores)."""
    return 4 * (os.cpu_count() or 1)


def _check_dashboard(value: str | None) -> None:
    m = _HOST_PORT.match(value) if value is not None else None
    if value is not None and (m is None or not 0 <= int(m.group(2)) < 65536):
        raise CliError(f"--dashboard {value!r} is not of the form HOST:PORT with PORT in 0..65535 "
                       "(e.g. 127.0.0.1:8787)")


def scheduler(args: argparse.Namespace) -> int:
    if not 0 <= args.port < 65536:
        raise CliError(f"--port must be in 0..65535, got {args.port}")
    _check_dashboard(args.dashboard)
    from engine.cluster.serve import run_scheduler

    def ready(address: str) -> None:
        if args.json:
            print_json({"address": address})
        else:
            print(f"Dask scheduler listening on {address}; start the workers with "
                  f"`imitate worker --cluster {address}` and the daemon with "
                  f"`imitate daemon start --cluster {address}`", flush=True)

    try:
        return run_scheduler(args.host, args.port, args.dashboard, "tls" if args.tls else "tcp",
                             on_ready=ready)
    except cluster.ClusterError as e:
        raise CliError(str(e)) from None


def worker(args: argparse.Namespace) -> int:
    try:
        address = (
            cluster.parse_address(args.cluster) if args.cluster is not None else cluster.address_from_env()
        )
    except cluster.ClusterError as e:
        raise CliError(str(e)) from None
    if address is None:
        raise CliError(f"no scheduler given: pass --cluster tcp://HOST:PORT or set ${cluster.ENV_VAR}")
    n = args.nworkers if args.nworkers is not None else (os.cpu_count() or 1)
    if not 1 <= n <= max_workers():
        raise CliError(f"--nworkers must be in 1..{max_workers()} (four per core), got {n}")
    if not 1 <= args.nthreads <= MAX_THREADS:
        raise CliError(f"--nthreads must be in 1..{MAX_THREADS}, got {args.nthreads}")
    if not 0 < args.timeout <= MAX_TIMEOUT_S:
        raise CliError(f"--timeout must be in (0, {MAX_TIMEOUT_S:g}] s, got {args.timeout}")
    if not 0 <= args.rejoin <= MAX_REJOIN_S:
        raise CliError(f"--rejoin must be in [0, {MAX_REJOIN_S:g}] s, got {args.rejoin}")
    from engine.cluster.serve import run_workers

    def ready(workers: list[str]) -> None:
        if args.json:
            print_json({"workers": workers})
        else:
            print(f"{len(workers)} Dask worker(s) of {args.nthreads} thread(s) serving {address}", flush=True)

    try:
        return run_workers(address, n, args.nthreads, args.host, args.timeout, args.memory_limit,
                           on_ready=ready, rejoin_s=args.rejoin,
                           on_rejoin=lambda line: print(line, file=sys.stderr, flush=True))
    except cluster.ClusterError as e:
        raise CliError(str(e)) from None
