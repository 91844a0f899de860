"""A progress bar over generations, usable as an engine callback.

:class:`ProgressBar` is called with each generation's report (any object with ``generation``,
``evaluations``, ``cache_hits``, ``wall_seconds`` and ``best`` attributes, such as
:class:`evo.engine.GenerationReport`) and shows, with tqdm, the generation, the evaluation rate
since the previous report, the cache hit rate and the best value of each objective. By default
it is drawn only when standard error is a terminal, so logs and CI output stay clean.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any, TextIO

import numpy as np

__all__ = ["ProgressBar"]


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
