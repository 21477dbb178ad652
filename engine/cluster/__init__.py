"""Stability episodes on a Dask cluster (``imitate daemon start --cluster``, ``imitate worker``).

The daemon stays the only writer of the database: its worker processes run the GA and commit every
generation, and send the expensive part, the stability episodes of a generation's individuals, to Dask
workers in chunks of at most :data:`CHUNK_EPISODES` episodes
(:class:`engine.cluster.episodes.ClusterSimulator`). A Dask worker process keeps one
:class:`engine.sim.Simulator` per robot and configuration (per worker thread), built on its first chunk and
reused (:func:`engine.cluster.episodes.simulate_chunk`).

Results are bit-identical to a local run: an episode's time to fall does not depend on the batch it is in
nor on the thread that runs it (see :mod:`engine.sim`), and the chunks come back in order. A chunk is a pure
function of its arguments, so when a worker dies mid-chunk Dask recomputes it elsewhere with the same result.

Faults the caller sees:

- the scheduler cannot be reached when connecting: :class:`ClusterError` (one line, the address and what to
  do);
- the scheduler is lost during a generation: :class:`engine.cluster.episodes.ClusterLostError`, which the
  job loop (:func:`engine.runner.run`, every job kind) turns into an interrupted job that resumes from its
  last committed generation.

``distributed`` and MuJoCo are imported inside the functions that need them, so that importing this module
stays light (the daemon's supervisor uses :class:`Monitor` and never loads MuJoCo).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import os
import re
import threading
import time
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from distributed import Client

log = logging.getLogger("imitate.cluster")

ENV_VAR = "IMITATE_CLUSTER"
"""Environment variable with the scheduler's address, the default of ``--cluster``."""
CHUNK_EPISODES = 8
"""Most episodes per Dask task. A KHR-2HV episode at the presets' dt of 5 ms costs about 20 ms of one idle
core, a chunk so about 0.15 s against a task overhead of a few ms (about 20 ms measured on a loaded machine);
a population of 100 makes 14 tasks on 2 workers, 13 on one. See bench/bench_cluster.py and the README."""
CONNECT_TIMEOUT_S = 10.0
"""How long (s) connecting to the scheduler may take before it counts as unreachable."""
LOCAL = ("", "local", "none")
"""``--cluster`` values that mean: simulate in this machine's own processes."""

_ADDRESS = re.compile(r"^(tcp|tls)://(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):(\d{1,5})$")


class ClusterError(RuntimeError):
    """A cluster that cannot be used (bad address, unreachable scheduler); the message says what to do."""


def parse_address(text: str) -> str | None:
    """The scheduler address of a ``--cluster`` value (``tcp://HOST:PORT`` or ``tls://HOST:PORT``), or
    ``None`` for ``local``/empty; raises :class:`ClusterError` naming the expected form."""
    value = text.strip()
    if value.lower() in LOCAL:
        return None
    m = _ADDRESS.match(value)
    if not m or not 0 < int(m.group(3)) < 65536:
        raise ClusterError(f"cluster address {text!r} is not of the form tcp://HOST:PORT or tls://HOST:PORT "
                           "(e.g. tcp://127.0.0.1:8786), or 'local'")
    return value


def address_from_env() -> str | None:
    """The address in ``$IMITATE_CLUSTER`` (``None`` when unset or ``local``)."""
    raw = os.environ.get(ENV_VAR, "")
    try:
        return parse_address(raw)
    except ClusterError as e:
        raise ClusterError(f"${ENV_VAR}: {e}") from None


def connect(address: str, timeout_s: float = CONNECT_TIMEOUT_S) -> Client:
    """A Dask client of the scheduler at ``address``; :class:`ClusterError` if it does not answer within
    ``timeout_s``. TLS settings (for ``tls://``) come from Dask's configuration (``distributed.comm.tls``,
    e.g. ``DASK_DISTRIBUTED__COMM__TLS__CA_FILE``)."""
    from distributed import Client
    from distributed.security import Security

    if address.startswith("tls://") and not getattr(Security(), "tls_ca_file", None):
        raise ClusterError(f"{address} needs Dask's TLS configuration on this machine (distributed.comm.tls: "
                           "ca-file and the client's cert and key, e.g. "
                           "DASK_DISTRIBUTED__COMM__TLS__CA_FILE); see the README, Scaling out on a Dask "
                           "cluster")
    try:
        # bounds the handshake too, unlike Client's
        asyncio.run(asyncio.wait_for(_identity(address), timeout_s))
        return Client(address, timeout=f"{timeout_s}s", set_as_default=False)
    except (OSError, TimeoutError) as e:
        reason = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise ClusterError(f"the Dask scheduler at {address} did not answer within {timeout_s:g} s "
                           f"({reason}); start it (`imitate scheduler --host HOST --port PORT`) or fix "
                           f"--cluster/${ENV_VAR}") from None


async def _identity(address: str) -> dict[str, Any]:
    """The scheduler's answer to Dask's ``identity`` request (a probe that it speaks Dask)."""
    from distributed.core import rpc
    from distributed.security import Security

    async with rpc(address, connection_args=Security().get_connection_args("client")) as r:
        answer: dict[str, Any] = await r.identity()
        return answer


def describe(client: Client, address: str) -> dict[str, Any]:
    """``{"address", "connected", "workers", "threads", "worker_list": [{"address", "host", "nthreads",
    "name"}]}`` of the cluster behind ``client``."""
    down = {"address": address, "connected": False, "workers": 0, "threads": 0, "worker_list": []}
    if client.status != "running":
        return down
    try:
        info = client.scheduler_info(n_workers=-1)  # the client's copy, refreshed every 2 s
    except TypeError:  # older distributed without n_workers
        info = client.scheduler_info()
    except Exception:
        return down
    workers = [{"address": a, "host": w.get("host"), "nthreads": int(w.get("nthreads", 0)),
                "name": str(w.get("name"))}
               for a, w in sorted(info.get("workers", {}).items())]
    return {"address": address, "connected": True, "workers": len(workers),
            "threads": sum(w["nthreads"] for w in workers), "worker_list": workers}


# ---------------------------------------------------------------------------------------------- daemon side
class Monitor:
    """The daemon's view of its cluster: connects at once (:class:`ClusterError` if it cannot), then
    refreshes :attr:`info` every ``period_s`` in a background thread."""

    def __init__(self, address: str, timeout_s: float = CONNECT_TIMEOUT_S, period_s: float = 5.0) -> None:
        self.address, self.period_s, self.timeout_s = address, period_s, timeout_s
        self.client = connect(address, timeout_s)
        self.info: dict[str, Any] = describe(self.client, address)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="cluster-monitor", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.wait(self.period_s):
            info = describe(self.client, self.address)
            if not info["connected"] and self.client.status != "running":  # the scheduler was lost: retry
                with contextlib.suppress(Exception):
                    self.client.close(timeout=2)
                with contextlib.suppress(ClusterError):
                    self.client = connect(self.address, self.timeout_s)
                    info = describe(self.client, self.address)
            if info != self.info:
                log.info("cluster %s: %s", self.address, summary(info))
            self.info = info

    def close(self) -> None:
        self._stop.set()
        with contextlib.suppress(Exception):
            self.client.close(timeout=5)


def summary(info: dict[str, Any] | None) -> str:
    """One line about a cluster as :func:`describe` gives it."""
    if not info:
        return "none (stability simulated in the local workers)"
    if not info.get("connected"):
        return f"{info['address']} (not connected: no job starts or resumes until it answers)"
    return f"{info['address']}, {info['workers']} worker(s), {info['threads']} thread(s)"


class Connection:
    """A daemon worker's lazily (re)connected client: :meth:`get` returns a running client or ``None``
    (logging why), retrying at most every ``retry_s``."""

    def __init__(self, address: str, timeout_s: float = CONNECT_TIMEOUT_S, retry_s: float = 5.0) -> None:
        self.address, self.timeout_s, self.retry_s = address, timeout_s, retry_s
        self._client: Client | None = None
        self._next_try = 0.0

    def get(self) -> Client | None:
        c = self._client
        if c is not None and c.status == "running":
            return c
        if c is not None:
            self.drop()
        if time.monotonic() < self._next_try:
            return None
        try:
            self._client = connect(self.address, self.timeout_s)
            log.info("connected to the Dask scheduler at %s", self.address)
        except ClusterError as e:
            log.warning("%s", e)
            self._next_try = time.monotonic() + self.retry_s
            return None
        return self._client

    def drop(self) -> None:
        """Forget the client (after :class:`ClusterLostError`), so that the next :meth:`get` reconnects."""
        c, self._client = self._client, None
        if c is not None:
            with contextlib.suppress(Exception):
                c.close(timeout=2)

