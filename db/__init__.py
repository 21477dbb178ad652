"""imitate's SQLite store. Imports nothing else of imitate's; the daemon writes, the CLI and TUI read."""

from db.store import (
    ACTIVE,
    STATUSES,
    Checkpoint,
    Store,
    StoreError,
    connect,
    decode_array,
    default_db_path,
    encode_array,
    transaction,
)

__all__ = [
    "ACTIVE",
    "STATUSES",
    "Checkpoint",
    "Store",
    "StoreError",
    "connect",
    "decode_array",
    "default_db_path",
    "encode_array",
    "transaction",
]
