"""The CLI source: everything through ``imitate [--host H] ... --json`` (a remote daemon's jobs over ssh)."""

from __future__ import annotations

from pathlib import Path

from tui.data.cli import Cli
from tui.data.errors import DataError
from tui.data.jobs import Event, JobDetail, JobSummary
from tui.data.source import ACTIONS, CliActions


class CliSource(CliActions):
    """Everything through ``imitate [--host H] ... --json``: a remote daemon's jobs over ssh."""

    def __init__(self, host: str | None = None, db: str | Path | None = None, cli: Cli | None = None) -> None:
        self.host = host
        self.cli = cli or Cli(host=host, db=db)

    @property
    def where(self) -> str:
        return self.host or "imitate CLI"

    @property
    def poll_s(self) -> float:
        return 2.0 if self.host else 1.0

    def jobs(self) -> list[JobSummary]:
        out = self.cli.run(["jobs"])
        items = out.get("jobs", out) if isinstance(out, dict) else out
        return [JobSummary.from_json(d) for d in items]

    def job(self, job_id: int) -> JobDetail:
        return JobDetail.from_json(self.cli.run(["show", str(job_id), "--history"]))

    def events(self, job_id: int, after_id: int = 0) -> list[Event]:
        out = self.cli.run(["logs", str(job_id)])
        items = out.get("events", out) if isinstance(out, dict) else out
        return [e for e in (Event.from_json(d) for d in items) if e.id > after_id]

    def control(self, job_id: int, action: str) -> str:
        if action not in ACTIONS:
            raise DataError(f"unknown action {action!r}; valid actions: {', '.join(ACTIONS)}")
        out = self.cli.run([action, str(job_id)])  # [{"id", "status"}, ...]
        rows = out if isinstance(out, list) else [out]
        for row in rows:
            if isinstance(row, dict) and int(row.get("id", -1)) == job_id:
                return str(row.get("status"))
        raise DataError(f"imitate {action} printed no status for job {job_id}: {out!r}")
