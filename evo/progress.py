"""A progress bar over generations, usable as an engine callback.

:class:`ProgressBar` is called with each generation's report (any object with ``generation``,
``evaluations``, ``cache_hits``, ``wall_seconds`` and ``best`` attributes, such as
:class:`evo.engine.GenerationReport`) and shows, with tqdm, the generation, the evaluation rate
since the previous report, the cache hit rate and the best value of each objective. By default
it is drawn only when standard error is a terminal, so logs and CI output stay clean.
:class:`ProgressLine` prints instead a one-line report at intervals (every 30 s by default), for
output that is not a terminal (a log file, ``nohup``, CI); :func:`progress_callback` picks one.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any, TextIO

import numpy as np

__all__ = ["ProgressBar", "ProgressLine", "progress_callback"]


class ProgressBar:
    """Engine callback ``cb(report) -> None`` drawing a tqdm bar over generations.

    Args:
        total_generations: generations of the run (the bar's length), or None if unknown.
        enabled: draw the bar; None means only when ``file`` is a terminal.
        objective_names: labels of the best objectives; None uses ``report.objective_names``
            when the report has them, else ``f0, f1, ...``.
        file: the stream to draw on (default: standard error).
    """

    def __init__(
        self,
        total_generations: int | None = None,
        enabled: bool | None = None,
        objective_names: Sequence[str] | None = None,
        file: TextIO | None = None,
    ) -> None:
        if total_generations is not None and (
            isinstance(total_generations, bool)
            or not isinstance(total_generations, int | np.integer)
            or total_generations < 0
        ):
            raise ValueError(
                "The 'total_generations' parameter of ProgressBar must be None or an integer "
                f">= 0; got {total_generations!r}."
            )
        self.total_generations = None if total_generations is None else int(total_generations)
        self.file = sys.stderr if file is None else file
        if enabled is None:
            isatty = getattr(self.file, "isatty", None)
            enabled = bool(isatty()) if callable(isatty) else False
        self.enabled = bool(enabled)
        self.objective_names = None if objective_names is None else tuple(objective_names)
        self._bar: Any = None
        self._last: tuple[int, float] | None = None  # (evaluations, wall_seconds) last seen

    def describe(self, report: Any) -> dict[str, str]:
        """The bar's postfix for ``report``: evaluation rate, cache hit rate, best objectives.

        The rate is over the interval since the previous report (the whole run for the first).
        """
        evaluations = int(report.evaluations)
        wall = float(report.wall_seconds)
        prev_evals, prev_wall = self._last if self._last is not None else (0, 0.0)
        dt = wall - prev_wall
        rate = (evaluations - prev_evals) / dt if dt > 0 else float("nan")
        looked_up = evaluations + int(report.cache_hits)
        hit_rate = int(report.cache_hits) / looked_up if looked_up else 0.0
        best = np.atleast_1d(np.asarray(report.best, dtype=np.float64))
        names = self.objective_names or getattr(report, "objective_names", None)
        if names is None or len(names) != best.size:
            names = [f"f{i}" for i in range(best.size)]
        out = {"eval/s": f"{rate:.1f}", "cache": f"{100 * hit_rate:.0f}%"}
        out.update({str(n): f"{v:.4g}" for n, v in zip(names, best, strict=True)})
        return out

    def __call__(self, report: Any) -> None:
        """Advance the bar to ``report.generation`` and refresh its statistics."""
        postfix = self.describe(report)
        self._last = (int(report.evaluations), float(report.wall_seconds))
        if not self.enabled:
            return
        if self._bar is None:
            from tqdm import tqdm

            self._bar = tqdm(
                total=self.total_generations,
                initial=int(report.generation),
                unit="gen",
                desc="generation",
                file=self.file,
                dynamic_ncols=True,
            )
        self._bar.n = int(report.generation)
        self._bar.set_postfix(postfix, refresh=True)

    def close(self) -> None:
        """Finish the bar (safe to call more than once)."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None


class ProgressLine:
    """Engine callback printing a one-line progress report at intervals (for logs and CI).

    A line is printed for the first report, whenever ``interval`` seconds have passed since the
    last line, and for the last generation: generation, evaluations, the best objectives, the
    elapsed time and an estimate of the time left (from the mean time per generation so far).

    Args:
        total_generations: generations of the run, or None if unknown (no estimate then).
        objective_names: labels of the best objectives (as :class:`ProgressBar`).
        interval: seconds between lines (> 0).
        file: the stream (default: standard error).
    """

    def __init__(
        self,
        total_generations: int | None = None,
        objective_names: Sequence[str] | None = None,
        interval: float = 30.0,
        file: TextIO | None = None,
    ) -> None:
        if not (isinstance(interval, int | float) and np.isfinite(interval) and interval > 0):
            raise ValueError(
                f"The 'interval' parameter of ProgressLine must be a positive number of "
                f"seconds; got {interval!r}."
            )
        self._bar = ProgressBar(total_generations, False, objective_names)
        self.total_generations = self._bar.total_generations
        self.interval = float(interval)
        self.file = sys.stderr if file is None else file
        self._first: tuple[int, float] | None = None  # (generation, wall) of the first report
        self._printed_at: float | None = None

    def format(self, report: Any) -> str:
        """The line for ``report``."""
        generation, wall = int(report.generation), float(report.wall_seconds)
        if self._first is None:
            self._first = (generation, wall)
        stats = self._bar.describe(report)
        best = ", ".join(f"{k} {v}" for k, v in stats.items() if k not in ("eval/s", "cache"))
        total = self.total_generations
        left = "?"
        g0, w0 = self._first
        if total is not None and generation > g0:
            left = f"{(wall - w0) / (generation - g0) * max(total - generation, 0):.0f} s"
        of = f"/{total}" if total is not None else ""
        return (
            f"generation {generation}{of}: {int(report.evaluations)} evaluations, best {best}, "
            f"elapsed {wall:.0f} s, left ~{left}"
        )

    def __call__(self, report: Any) -> None:
        """Print a line if one is due (class docstring)."""
        line = self.format(report)
        self._bar(report)  # keeps the evaluation-rate bookkeeping
        wall = float(report.wall_seconds)
        last = (
            self.total_generations is not None and int(report.generation) >= self.total_generations
        )
        if self._printed_at is None or wall - self._printed_at >= self.interval or last:
            print(line, file=self.file, flush=True)
            self._printed_at = wall

    def close(self) -> None:
        """Nothing to release (the same interface as :class:`ProgressBar`)."""


def progress_callback(
    total_generations: int | None,
    objective_names: Sequence[str] | None = None,
    quiet: bool = False,
    file: TextIO | None = None,
    interval: float = 30.0,
) -> ProgressBar | ProgressLine | None:
    """A tqdm bar when ``file`` (default standard error) is a terminal, a :class:`ProgressLine`
    otherwise, None when ``quiet``."""
    if quiet:
        return None
    stream = sys.stderr if file is None else file
    isatty = getattr(stream, "isatty", None)
    if callable(isatty) and isatty():
        return ProgressBar(total_generations, True, objective_names, stream)
    return ProgressLine(total_generations, objective_names, interval, stream)
