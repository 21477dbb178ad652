"""Line plots of a job's history and of trajectories, drawn by textual-plotext.

Every plot is a :class:`LinePlot` fed whole series (``x`` and ``y`` of equal length, ``None`` where a
value is missing, e.g. the test concordance of a job without test motions); the widget redraws on
:meth:`LinePlot.set_lines`. Data is passed in, never read here: the screens read in thread workers.
"""

from __future__ import annotations

import itertools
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
            label = line.label if self.legend and line.label else None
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
        ys = [y for ln in self.lines for y in _points(ln)[1]]
        if self.y_range is not None:
            plt.ylim(*self.y_range)
        if ys or self.y_range is not None:
            lo, hi = self.y_range if self.y_range is not None else (min(ys), max(ys))
            if self.y_range is None and hi - lo < 1e-9:
                lo, hi = lo - 1.0, hi + 1.0
                plt.ylim(lo, hi)
            # round ticks placed by us, at most one every other row: plotext's own drop labels at some
            # heights and put the ones after on the wrong rows
            yticks = nice_ticks(lo, hi, min(6, self._rows() // 2 + 1))
            plt.yticks(yticks, [tick_label(t, yticks) for t in yticks])
        self.refresh()

    def _rows(self) -> int:
        """Rows of the plot's canvas: the widget's height less the title, the frame, the x tick labels and
        the x axis label."""
        return max(1, (self.size.height or 24) - 4 - (1 if self.xlabel else 0))

    def on_resize(self) -> None:
        self._draw()  # the y ticks follow the height

    def render(self) -> RenderResult:
        # plotext silently drops a title wider than the canvas: shorten it to the widget instead
        room = max(self.size.width - 8, 1)
        title = self._title if len(self._title) <= room else self._title[: room - 1] + "…"
        self.plt.title(title)
        return super().render()


NICE_STEPS = tuple(sorted(s * m for s in (1, 2, 5) for m in (1, 10, 100, 1000, 10_000)))


def nice_ticks(lo: float, hi: float, count: int = 5) -> list[float]:
    """At most ``count`` (at least 1) round ticks (steps 1, 2, 2.5 or 5 x a power of ten) inside
    ``[lo, hi]``, as many as fit."""
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi < lo:
        return []
    if hi - lo < 1e-12:
        return [lo]
    count = max(1, count)
    power = 10.0 ** math.floor(math.log10((hi - lo) / max(1, count - 1)))
    for step in (m * power for m in (1.0, 2.0, 2.5, 5.0, 10.0, 20.0, 25.0, 50.0, 100.0)):
        first, last = math.ceil(lo / step - 1e-9), math.floor(hi / step + 1e-9)
        if 1 <= last - first + 1 <= count:
            return [round(k * step, 10) for k in range(first, last + 1)]
    return [lo]


def tick_label(value: float, ticks: Sequence[float]) -> str:
    """``value`` with as many decimals as the ticks' step needs (``20``, ``2.5``, ``0.25``)."""
    step = min((b - a for a, b in itertools.pairwise(ticks)), default=1.0)
    decimals = 0
    while decimals < 4 and abs(round(step, decimals) - step) > 1e-9:
        decimals += 1
    return f"{value:.{decimals}f}"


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


def run_concordance_lines(history: Sequence[Generation]) -> list[Line]:
    """A cross-validation job's concordance, one line per run (its folds, then the fit on all motions),
    over the run's own generations: the records of one run share their ``training`` label (``fold 2/5``,
    ``all motions``) and its first generation is the run's 0. Training solid in the run's colour, the
    held-out (test) concordance of a fold dotted in its bright variant; only the training lines are in
    the legend, and only when there are at most as many runs as colours."""
    runs: dict[str, list[Generation]] = {}
    for g in history:
        runs.setdefault(g.training or "run", []).append(g)
    named = len(runs) <= len(COLORS)
    lines = []
    for k, (label, gens) in enumerate(runs.items()):
        color = COLORS[k % len(COLORS)]
        first = gens[0].generation
        x = [float(g.generation - first) for g in gens]
        lines.append(Line(label if named else "", x, [g.train_concordance for g in gens], color))
        if any(g.test_concordance is not None for g in gens):
            lines.append(Line("", x, [g.test_concordance for g in gens], f"{color}+", "dot"))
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
