"""The one rule every command follows for the database file it is given (``jobs``, ``show``, ``logs``,
``submit``, ``cancel``, ``run``, ``cv``, ``daemon start``, ...):

- no file: readers say there is none; writers create a new database;
- an existing file must be an imitate database: a zero-length file (refused by :class:`db.store.Store`
  itself), another program's database, or one that is damaged anywhere (``PRAGMA quick_check``, which reads
  every page: garbage in the middle of the file counts, not only in the pages a command happens to read) is
  refused by readers and writers alike, with one line naming the file and what to do. Nothing writes to a
  file it refuses.

``quick_check`` costs about one read of the file (0.2 s for 80 MB here, warm cache), once per command; a
daemon checks at start and its workers do not check again.
"""

from __future__ import annotations

import sqlite3
from pathlib import Path

from db.errors import StoreError, database_error
from db.store import Store


def damaged_message(path: str | Path, problems: list[str]) -> str:
    """The one line for a database that ``PRAGMA quick_check`` finds ``problems`` in."""
    more = "; …" if len(problems) > 3 else ""
    return (f"database {path} is damaged (PRAGMA quick_check: {'; '.join(problems[:3])}{more}); imitate "
            f"neither reads nor writes it: restore it from a backup, or recover what is readable with "
            f"`sqlite3 {path} .recover`, or move it aside")


def open_checked(path: str | Path, readonly: bool = False) -> Store:
    """:class:`Store` at ``path`` after ``PRAGMA quick_check``; :class:`StoreError` (one line naming the file
    and what to do) when it is not a sound imitate database."""
    store = Store(path, readonly=readonly)
    try:
        problems = store.quick_check()
    except sqlite3.Error as e:
        store.close()
        raise database_error(path, e) from None
    if problems:
        store.close()
        raise StoreError(damaged_message(path, problems))
    return store
