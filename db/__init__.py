"""imitate's SQLite store. Imports nothing else of imitate's; the daemon writes, the CLI and TUI read.

``db/versions.py`` holds the library versions recorded with every job and matrix file (standard library
only), where both ``motions`` and ``engine`` may import them."""

from db.errors import StoreError, database_error, is_storage_error
from db.records import (
    ACTIVE,
    CLAIMABLE,
    ENDED,
    GENERATION_COLUMNS,
    GENERATION_FIELDS,
    STATUSES,
    GenerationRecord,
)
from db.store import (
    Checkpoint,
    Store,
    connect,
    decode_array,
    default_db_path,
    encode_array,
    transaction,
)

__all__ = [
    "ACTIVE",
    "CLAIMABLE",
    "ENDED",
    "GENERATION_COLUMNS",
    "GENERATION_FIELDS",
    "STATUSES",
    "Checkpoint",
    "GenerationRecord",
    "Store",
    "StoreError",
    "connect",
    "database_error",
    "decode_array",
    "default_db_path",
    "encode_array",
    "is_storage_error",
    "transaction",
]
