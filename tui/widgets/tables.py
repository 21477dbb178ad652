"""Filling a DataTable with explicit column widths.

A DataTable measures auto-width columns only when it is next idle, and a row drawn before that stays
cached at the old widths; giving every column the width of its widest cell up front avoids that.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from rich.cells import cell_len
from rich.text import Text
from textual.widgets import DataTable

Cell = str | Text


def _width(cell: Cell) -> int:
    return cell.cell_len if isinstance(cell, Text) else cell_len(cell)


def column_widths(labels: Sequence[Cell], rows: Sequence[Sequence[Cell]]) -> list[int]:
    """The width of each column: its widest cell or label."""
    widths = [_width(lb) for lb in labels]
    for row in rows:
        for k, cell in enumerate(row):
            widths[k] = max(widths[k], _width(cell))
    return widths


def fill_table(table: DataTable[Any], columns: Sequence[tuple[Cell, str]],
               rows: Sequence[tuple[str, Sequence[Cell]]]) -> None:
    """Replace the table's columns ``(label, key)`` and rows ``(key, cells)``, keeping the cursor row."""
    cursor = table.cursor_row
    widths = column_widths([c[0] for c in columns], [r[1] for r in rows])
    table.clear(columns=True)
    for (label, key), w in zip(columns, widths, strict=True):
        table.add_column(label, key=key, width=w)
    for key, cells in rows:
        table.add_row(*cells, key=key)
    if rows:
        table.move_cursor(row=min(max(cursor, 0), len(rows) - 1))
