"""``imitate daemon start|stop|status``: the background job runner of one database."""

from __future__ import annotations

import argparse
import datetime as dt
import sys
from pathlib import Path

from cli import CliError
from cli.common import add_db_arg, print_json
from db import default_db_path
from engine import cluster, daemon


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("daemon", help="start, stop or inspect the daemon that runs queued jobs")
    dsub = p.add_subparsers(dest="daemon_command", metavar="ACTION", required=True)

    s = dsub.add_parser("start", help="start the daemon (detached unless --foreground)")
    s.add_argument("--workers", type=int, default=None,
                   help="worker processes, each running one job at a time (default: one per core, "
                        f"{daemon.cores()})")
    s.add_argument("--foreground", action="store_true",
                   help="run in this process, logging to stderr (for systemd; Ctrl-C stops it)")
    s.add_argument("--stale-after", type=float, default=daemon.STALE_AFTER_S, metavar="S",
                   help="resume running jobs whose heartbeat is older than S seconds (default "
                        f"{daemon.STALE_AFTER_S:.0f})")
    s.add_argument("--heartbeat", type=float, default=daemon.HEARTBEAT_S, metavar="S",
                   help="seconds between a worker's heartbeats for its job (default "
                        f"{daemon.HEARTBEAT_S:.0f})")
    s.add_argument("--cluster", default=None, metavar="ADDRESS",
                   help="run the stability episodes on the Dask scheduler at tcp://HOST:PORT (or tls://); "
                        f"'local' for none (default: ${cluster.ENV_VAR}, else local)")
    s.add_argument("--cluster-timeout", type=float, default=cluster.CONNECT_TIMEOUT_S, metavar="S",
                   help="give up starting if the scheduler does not answer within S seconds "
                        f"(default {cluster.CONNECT_TIMEOUT_S:.0f}, at most "
                        f"{daemon.MAX_CLUSTER_TIMEOUT_S:.0f}; a signal ends the wait)")
    s.add_argument("--ready-fd", type=int, default=None, help=argparse.SUPPRESS)
    s.add_argument("--json", action="store_true", help="print {\"pid\", \"db\", \"log_file\"} once started")
    add_db_arg(s)
    s.set_defaults(func=start)

    t = dsub.add_parser("stop",
                        help="stop the daemon: workers stop within one simulation segment and keep their "
                                     "last committed generation")
    t.add_argument("--timeout", type=float, default=300.0, metavar="S", help="seconds to wait (default 300)")
    t.add_argument("--now", action="store_true",
                   help="stop at once (the generations in progress are recomputed at the next start)")
    t.add_argument("--json", action="store_true", help="print {\"stopped\", \"pid\"}")
    add_db_arg(t)
    t.set_defaults(func=stop)

    st = dsub.add_parser("status", help="whether a daemon runs for the database, its pid, workers and jobs")
    st.add_argument("--json", action="store_true", help="machine-readable output")
    add_db_arg(st)
    st.set_defaults(func=status)


def _db(args: argparse.Namespace) -> Path:
    return Path(args.db) if args.db else default_db_path()


def start(args: argparse.Namespace) -> int:
    db = _db(args)
    if args.workers is not None and args.workers < 1:
        raise CliError(f"--workers must be >= 1, got {args.workers}")
    try:
        address = (
            cluster.parse_address(args.cluster) if args.cluster is not None else cluster.address_from_env()
        )
    except cluster.ClusterError as e:
        raise CliError(str(e)) from None
    if not 0 < args.cluster_timeout <= daemon.MAX_CLUSTER_TIMEOUT_S:
        raise CliError(f"--cluster-timeout must be in (0, {daemon.MAX_CLUSTER_TIMEOUT_S:g}] s, got "
                       f"{args.cluster_timeout}")
    if args.foreground:
        daemon.configure_logging()
        try:
            sup = daemon.Supervisor(db, workers=args.workers or daemon.cores(),
                                    stale_after_s=args.stale_after,
                                    heartbeat_s=args.heartbeat, ready_fd=args.ready_fd, cluster=address,
                                    cluster_timeout_s=args.cluster_timeout)
            return sup.run()
        except daemon.DaemonError as e:
            raise CliError(str(e)) from None
    try:
        extra = ["--stale-after", str(args.stale_after), "--heartbeat", str(args.heartbeat),
                 "--cluster", address or "local", "--cluster-timeout", str(args.cluster_timeout)]
        pid = daemon.start_background(db, args.workers,
                                      timeout_s=args.cluster_timeout + daemon.READY_MARGIN_S, extra=extra)
    except daemon.DaemonError as e:
        raise CliError(str(e)) from None
    files = daemon.DaemonFiles.for_db(db)
    if args.json:
        print_json({"pid": pid, "db": str(files.db), "log_file": str(files.log)})
    else:
        print(f"daemon started (pid {pid}) for {files.db}; log: {files.log}")
    return 0


def stop(args: argparse.Namespace) -> int:
    try:
        out = daemon.stop(_db(args), timeout_s=args.timeout, now=args.now)
    except daemon.DaemonError as e:
        print(f"imitate: {e}", file=sys.stderr)
        return 1
    if args.json:
        print_json(out)
    elif out["stopped"]:
        print(f"daemon (pid {out['pid']}) stopped")
    else:
        print(f"daemon (pid {out['pid']}) is still finishing its generations after {args.timeout:.0f} s; "
              "`imitate daemon stop --now` stops it at once", file=sys.stderr)
    return 0 if out["stopped"] else 1


def status(args: argparse.Namespace) -> int:
    st = daemon.status(_db(args))
    if args.json:
        print_json(st)
        return 0
    if not st["running"]:
        print(f"no daemon is running for {st['db']} (start one with `imitate daemon start`)")
        return 0
    since = dt.datetime.fromtimestamp(st["started_at"]).strftime("%Y-%m-%d "
                                                                 "%H:%M:%S") if st["started_at"] else "?"
    jobs = ", ".join(map(str, st["jobs_running"])) or "none"
    print(f"daemon running: pid {st['pid']}, {st['workers']} worker(s) (pids "
          f"{', '.join(map(str, st['worker_pids']))}), {st['sim_threads']} simulator thread(s) each, since "
          f"{since}\ndatabase: {st['db']}\nlog: {st['log_file']}\njobs running: {jobs}\ncluster: "
          f"{cluster.summary(st.get('cluster'))}")
    return 0
