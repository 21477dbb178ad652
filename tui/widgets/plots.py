"""Line plots of a job's history and of trajectories, drawn by textual-plotext.

Every plot is a :class:`LinePlot` fed whole series (``x`` and ``y`` of equal length, ``None`` where a
value is missing, e.g. the test concordance of a job without test motions); the widget redraws on
:meth:`LinePlot.set_lines`. Data is passed in, never read here: the screens read in thread workers.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from textual.app import RenderResult
from textual_plotext import PlotextPlot

from tui.data import Generation

COLORS = ("cyan", "orange", "green", "magenta", "red", "blue")
"""Plot colours in order (each has a bright ``+`` variant in plotext, used for a job's test curve)."""

ANSI = {"red": 1, "green": 2, "orange": 3, "blue": 4, "magenta": 5, "cyan": 6, "gray": 8}
"""plotext's colour names are the 16 ANSI colours (its "orange" is ANSI yellow); ``+`` adds 8 (bright)."""


def rich_color(color: str) -> str:
    """The Rich style of a plotext colour name, for legends drawn outside a plot."""
    bright = color.endswith("+")
    return f"color({ANSI[color.rstrip('+')] + (8 if bright else 0)})"


@dataclass(frozen=True)
class Line:
    """One series of a plot: ``y[i]`` at ``x[i]`` (``None`` where missing)."""

    label: str
    x: Sequence[float]
    y: Sequence[float | None]
    color: str | None = None
    marker: str = "braille"


def _points(line: Line) -> tuple[list[float], list[float]]:
    xs, ys = [], []
    for x, y in zip(line.x, line.y, strict=False):
        if y is not None and math.isfinite(y):
            xs.append(float(x))
            ys.append(float(y))
    return xs, ys


class LinePlot(PlotextPlot):
    """A titled line plot of several series with a legend, axis labels and optional fixed y range."""

    def __init__(self, title: str = "", xlabel: str = "", ylabel: str = "", *, empty: str = "no data yet",
                 legend: bool = True, integer_x: bool = False, id: str | None = None,
                 classes: str | None = None) -> None:
        super().__init__(id=id, classes=classes)
        self.legend = legend
        self.integer_x = integer_x
        self.plot_title = title
        self.xlabel = xlabel
        self.ylabel = ylabel
        self.empty = empty
        self.lines: tuple[Line, ...] = ()
        self._title = title
        self.y_range: tuple[float, float] | None = None

    def on_mount(self) -> None:
        super().on_mount()
        self._draw()

    def set_lines(self, lines: Sequence[Line], y_range: tuple[float, float] | None = None,
                  title: str | None = None) -> None:
        """Replace the plotted series (and optionally the y range and title) and redraw."""
        self.lines = tuple(lines)
        self.y_range = y_range
        if title is not None:
            self.plot_title = title
        self._draw()

    def point_count(self) -> int:
        """Points drawn (finite values over all series)."""
        return sum(len(_points(ln)[0]) for ln in self.lines)

    def _draw(self) -> None:
        plt = self.plt
        plt.clear_figure()
        plt.xlabel(self.xlabel)
        plt.ylabel(self.ylabel)
        drawn = 0
        for k, line in enumerate(self.lines):
            xs, ys = _points(line)
            if not xs:
                continue
            color = line.color or COLORS[k % len(COLORS)]
            label = line.label if self.legend else None
            if len(xs) == 1:
                plt.scatter(xs, ys, label=label, color=color, marker="dot")
            else:
                plt.plot(xs, ys, label=label, color=color, marker=line.marker)
            drawn += 1
        self._title = self.plot_title if drawn else f"{self.plot_title} ({self.empty})"
        if self.integer_x and drawn:
            xs = [x for ln in self.lines for x in _points(ln)[0]]
            ticks = integer_ticks(min(xs), max(xs))
            plt.xticks([float(t) for t in ticks], [str(t) for t in ticks])
        if self.y_range is not None:
            plt.ylim(*self.y_range)
        self.refresh()

    def render(self) -> RenderResult:
        # plotext silently drops a title wider than the canvas: shorten it to the widget instead
        room = max(self.size.width - 8, 1)
        title = self._title if len(self._title) <= room else self._title[: room - 1] + "…"
        self.plt.title(title)
        return super().render()


NICE_STEPS = tuple(sorted(s * m for s in (1, 2, 5) for m in (1, 10, 100, 1000, 10_000)))


def integer_ticks(lo: float, hi: float, count: int = 5) -> list[int]:
    """About ``count`` round whole-number ticks (steps 1, 2, 5, 10, 20, …) covering ``[lo, hi]``."""
    raw = max(hi - lo, 1.0) / max(count - 1, 1)
    step = next((c for c in NICE_STEPS if c >= raw), math.ceil(raw))
    first = int(math.ceil(lo / step) * step)
    return list(range(first, math.floor(hi) + 1, step)) or [round(lo)]


# ---------------------------------------------------------------------------------------------- history
def _gens(history: Sequence[Generation]) -> list[float]:
    return [float(g.generation) for g in history]


def concordance_lines(history: Sequence[Generation], prefix: str = "", color: str | None = None,
                      test_color: str | None = None, test_marker: str = "braille") -> list[Line]:
    """Training and test concordance (%) over generations (the paper's Figs. 3, 7, 9)."""
    x = _gens(history)
    lines = [Line(f"{prefix}train", x, [g.train_concordance for g in history], color)]
    if any(g.test_concordance is not None for g in history):
        lines.append(Line(f"{prefix}test", x, [g.test_concordance for g in history], test_color, test_marker))
    return lines


def fitness_lines(history: Sequence[Generation]) -> list[Line]:
    """Best, mean ± std and worst fitness of the population over generations."""
    x = _gens(history)

    def band(sign: float) -> list[float | None]:
        return [
            None if g.mean_fitness is None or g.std_fitness is None else g.mean_fitness + sign * g.std_fitness
            for g in history
        ]

    return [
        Line("best", x, [g.best_fitness for g in history], "green"),
        Line("mean", x, [g.mean_fitness for g in history], "cyan"),
        Line("mean+std", x, band(1.0), "blue"),
        Line("mean-std", x, band(-1.0), "blue"),
        Line("worst", x, [g.min_fitness for g in history], "red"),
    ]


def time_to_fall_lines(history: Sequence[Generation]) -> list[Line]:
    """Time to fall (s) of the best individual over generations (generations that simulated)."""
    return [Line("time to fall", _gens(history), [g.time_to_fall_s for g in history], "orange")]
