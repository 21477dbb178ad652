"""The local source: reads a database on this machine read-only, in whatever thread asks.

Every read opens its own read-only connection in the calling thread and closes it there, so no connection
is ever shared between the screens' thread workers (SQLite connections are not safe to use from two threads
at once, and one closed by an error in one thread must not be in use in another).
"""

from __future__ import annotations

import sqlite3
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

from db import Store, StoreError, default_db_path, views
from tui.data.cli import Cli
from tui.data.errors import DataError
from tui.data.jobs import Event, JobDetail, JobSummary
from tui.data.source import ACTIONS, CliActions

READ_BUSY_TIMEOUT_MS = 500
"""How long a read waits for a lock held by another process before the TUI reports it (ms)."""

T = TypeVar("T")


class LocalSource(CliActions):
    """Reads a local database read-only; writes only control requests; queues through the CLI."""

    def __init__(self, db: str | Path | None = None, cli: Cli | None = None) -> None:
        self.path = Path(db) if db is not None else default_db_path()
        self.cli = cli or Cli(db=self.path)

    @property
    def where(self) -> str:
        return str(self.path)

    @property
    def poll_s(self) -> float:
        return 1.0

    def _read(self, fn: Callable[..., T], *args: Any, **kw: Any) -> T:
        """Run ``fn(store, *args, **kw)`` on a read-only store opened for this call in this thread (and
        closed here); errors become :class:`DataError`."""
        try:
            with Store(self.path, readonly=True) as store:
                # a poll that waits on a lock only delays the next one: give up quickly and say so
                store.conn.execute(f"PRAGMA busy_timeout = {READ_BUSY_TIMEOUT_MS}")
                return fn(store, *args, **kw)
        except FileNotFoundError:
            raise DataError(f"no imitate database at {self.path} yet: queue a job with n, "
                            f"or start a daemon with D (imitate daemon start --db {self.path})") from None
        except StoreError as e:
            raise DataError(str(e)) from None
        except sqlite3.OperationalError as e:
            if "locked" in str(e) or "busy" in str(e):
                raise DataError(f"the database {self.path} is locked by another process; retrying") from None
            if "no such table" in str(e):
                raise DataError(f"{self.path} is not an imitate database (or not migrated yet): "
                                f"{e}") from None
            raise DataError(f"cannot read {self.path}: {e}") from None
        except sqlite3.DatabaseError as e:
            raise DataError(f"cannot read {self.path}: {e}") from None

    def jobs(self) -> list[JobSummary]:
        return [JobSummary.from_json(d) for d in self._read(views.read_jobs)]

    def job(self, job_id: int) -> JobDetail:
        return JobDetail.from_json(self._read(views.read_job, job_id, history=True))

    def events(self, job_id: int, after_id: int = 0) -> list[Event]:
        return [Event.from_json(d) for d in self._read(views.read_events, job_id, after_id=after_id)]

    def control(self, job_id: int, action: str) -> str:
        """Pause, resume or cancel (a control row the job's worker acts on); returns the new status."""
        if action not in ACTIONS:
            raise DataError(f"unknown action {action!r}; valid actions: {', '.join(ACTIONS)}")
        if not self.path.exists():
            raise DataError(f"no imitate database at {self.path}")
        try:
            with Store(self.path) as store:
                return store.request(job_id, action)
        except StoreError as e:
            raise DataError(str(e)) from None
        except sqlite3.OperationalError as e:
            raise DataError(f"cannot {action} job {job_id}: {e}") from None

