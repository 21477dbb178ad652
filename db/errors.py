"""Errors of the SQLite store: :class:`StoreError`, and what a failing ``sqlite3``/OS error means.

:func:`is_storage_error` tells a failing disk (full, I/O error, locked, read-only), after which the same
operation may succeed later, from a bug or bad data; :func:`database_error` turns either into a one-line
:class:`StoreError` that names the database file and says what to do.
"""

from __future__ import annotations

import errno
import os
import sqlite3
from pathlib import Path

from db.text import printable

_STORAGE_CODES = frozenset({sqlite3.SQLITE_FULL, sqlite3.SQLITE_IOERR, sqlite3.SQLITE_CANTOPEN,
                            sqlite3.SQLITE_BUSY,
                            sqlite3.SQLITE_LOCKED, sqlite3.SQLITE_READONLY, sqlite3.SQLITE_PROTOCOL})
_STORAGE_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EIO, errno.EFBIG, errno.EROFS})
_DAMAGE_CODES = frozenset({sqlite3.SQLITE_CORRUPT, sqlite3.SQLITE_NOTADB})


class StoreError(RuntimeError):
    """A store operation that cannot be done (unknown job, a job in the wrong state, a damaged or unusable
    database file); the message names the job or the file and says what to do."""


def _code(e: BaseException) -> int | None:
    code = getattr(e, "sqlite_errorcode", None)
    return None if code is None else int(code) & 0xFF


def is_storage_error(e: BaseException) -> bool:
    """Whether ``e`` is the storage failing — disk full, an I/O error, the database locked or read-only —
    rather than a bug or bad data: the same operation may succeed later, so a job is interrupted, not failed.
    Looks through a :class:`StoreError` at the error that caused it."""
    if isinstance(e, StoreError) and e.__cause__ is not None:
        return is_storage_error(e.__cause__)
    if isinstance(e, sqlite3.Error):
        return _code(e) in _STORAGE_CODES
    return isinstance(e, OSError) and e.errno in _STORAGE_ERRNOS


FULL_BELOW_BYTES = 256 * 1024
"""A disk with less free space than this (bytes) counts as full when SQLite reports an I/O error."""


def _free_bytes(path: Path) -> int:
    """Free space (bytes) of the file system holding ``path`` (a large number if it cannot be told)."""
    for p in (path, *path.parents):
        try:
            st = os.statvfs(p)
        except OSError:
            continue
        return int(st.f_bavail * st.f_frsize)
    return 1 << 62


def database_error(path: str | Path, e: BaseException) -> StoreError:
    """A one-line :class:`StoreError` for ``e`` met while using the database at ``path``: what happened and
    what to do (``raise database_error(path, e) from e``)."""
    code = _code(e)
    what = printable(str(e) or type(e).__name__)  # SQLite quotes damaged schema text, newlines and all
    full = code == sqlite3.SQLITE_FULL or (isinstance(e, OSError) and e.errno in (errno.ENOSPC, errno.EDQUOT))
    if not full and is_storage_error(e) and _free_bytes(Path(path)) < FULL_BELOW_BYTES:
        # SQLite reports some writes to a full disk as I/O errors
        full, what = True, f"{what} (its disk is full)"
    if full:
        todo = "free space on its disk and retry (jobs that were running resume from their last generation)"
    elif code in _DAMAGE_CODES or isinstance(e, sqlite3.DataError | UnicodeDecodeError):
        todo = ("the file is damaged or not an imitate database: restore it from a backup, or move it aside "
                "(imitate then starts a new one), or pass another --db")
    elif code in (sqlite3.SQLITE_BUSY, sqlite3.SQLITE_LOCKED):
        todo = "another process holds it locked; retry"
    elif code in (sqlite3.SQLITE_READONLY, sqlite3.SQLITE_CANTOPEN):
        todo = "check that the file and its folder exist and are writable"
    elif is_storage_error(e):
        todo = "check the disk it is on and retry"
    else:
        todo = "if the file is damaged, restore it from a backup or move it aside"
    return StoreError(f"database {path}: {what}; {todo}")
