"""The conversion matrix as a labelled heatmap: one row per student joint, one column per teacher joint.

Each cell shows the weight (radian of student joint per radian of teacher joint, relative to home) on a
diverging background: blue for negative, red for positive, white near zero, scaled by the largest |weight|.
"""

from __future__ import annotations

from rich.style import Style
from rich.text import Text
from textual.widgets import DataTable

from db.text import literal
from tui.data import Matrix
from tui.widgets.tables import fill_table

NEGATIVE = (59, 76, 192)
ZERO = (242, 242, 242)
POSITIVE = (180, 4, 38)


def _mix(a: tuple[int, int, int], b: tuple[int, int, int], t: float) -> tuple[int, int, int]:
    r, g, bl = (round(x + (y - x) * t) for x, y in zip(a, b, strict=True))
    return r, g, bl


def weight_color(weight: float, scale: float) -> tuple[int, int, int]:
    """Background colour (RGB) of a weight on a diverging scale where ``±scale`` is full colour."""
    t = 0.0 if scale <= 0 else max(-1.0, min(1.0, weight / scale))
    return _mix(ZERO, POSITIVE if t >= 0 else NEGATIVE, abs(t))


def weight_cell(weight: float, scale: float) -> Text:
    """A cell: the weight with two decimals on its colour, in black or white for contrast."""
    r, g, b = weight_color(weight, scale)
    luminance = 0.2126 * r + 0.7152 * g + 0.0722 * b
    fg = "black" if luminance > 140 else "white"
    return Text(f"{weight:+.2f}", style=Style(color=fg, bgcolor=f"rgb({r},{g},{b})"), justify="right")


class MatrixHeatmap(DataTable[Text]):
    """A read-only DataTable of the conversion matrix (student rows x teacher columns)."""

    def __init__(self, *, id: str | None = None, classes: str | None = None) -> None:
        super().__init__(id=id, classes=classes, cursor_type="cell", zebra_stripes=False)
        self.matrix: Matrix | None = None

    def set_matrix(self, matrix: Matrix | None) -> None:
        """Show ``matrix`` (or clear the table for a job without a committed generation)."""
        if matrix == self.matrix:
            return
        self.matrix = matrix
        if matrix is None:
            self.clear(columns=True)
            return
        scale = max((abs(w) for row in matrix.weights for w in row), default=0.0)
        columns = [(literal(f"{matrix.student} \\ {matrix.teacher}", style="bold"), "student"),
                   *((literal(t, justify="right"), t) for t in matrix.teacher_joints)]
        rows = [(s, [literal(s, style="bold"), *(weight_cell(w, scale) for w in row)])
                for s, row in zip(matrix.student_joints, matrix.weights, strict=True)]
        fill_table(self, columns, rows)
