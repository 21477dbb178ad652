"""``imitate scheduler`` and ``imitate worker``: a Dask cluster for the daemon's stability episodes.

``imitate daemon start --cluster tcp://HOST:8786`` (or ``IMITATE_CLUSTER``) sends the episodes to it; see
engine.cluster and the README, "Scaling out on a Dask cluster".
"""

from __future__ import annotations

import argparse
import os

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
                   help=f"worker processes (default: one per core, {os.cpu_count() or 1})")
    w.add_argument("--nthreads", type=int, default=1, help="threads per worker process (default 1)")
    w.add_argument("--host", default=None,
                   help="address the workers listen on (default: the one that reaches the scheduler)")
    w.add_argument("--timeout", type=float, default=30.0, metavar="S",
                   help="give up if the scheduler does not answer within S seconds (default 30)")
    w.add_argument("--memory-limit", default="auto",
                   help="per worker process, as Dask takes it (default auto)")
    w.add_argument("--json", action="store_true", help="print {\"workers\": [address, ...]} once connected")
    w.set_defaults(func=worker)


def scheduler(args: argparse.Namespace) -> int:
    if not 0 <= args.port < 65536:
        raise CliError(f"--port must be in 0..65535, got {args.port}")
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
    if n < 1 or args.nthreads < 1:
        raise CliError(f"--nworkers and --nthreads must be >= 1, got {n} and {args.nthreads}")
    if not args.timeout > 0:
        raise CliError(f"--timeout must be > 0, got {args.timeout}")
    from engine.cluster.serve import run_workers

    def ready(workers: list[str]) -> None:
        if args.json:
            print_json({"workers": workers})
        else:
            print(f"{len(workers)} Dask worker(s) of {args.nthreads} thread(s) serving {address}", flush=True)

    try:
        return run_workers(address, n, args.nthreads, args.host, args.timeout, args.memory_limit,
                           on_ready=ready)
    except cluster.ClusterError as e:
        raise CliError(str(e)) from None
