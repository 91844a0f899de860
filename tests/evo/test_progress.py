"""The generation progress bar: rates from report deltas, hit rate, best objectives, TTY default."""

from __future__ import annotations

import io
from types import SimpleNamespace

import numpy as np
import pytest

from evo.progress import ProgressBar


def report(generation, evaluations, cache_hits, wall_seconds, best, **extra):
    return SimpleNamespace(
        generation=generation,
        evaluations=evaluations,
        cache_hits=cache_hits,
        wall_seconds=wall_seconds,
        best=np.asarray(best, dtype=float),
        **extra,
    )


def test_rate_is_over_the_interval_since_the_previous_report():
    bar = ProgressBar(total_generations=5, enabled=False)
    first = report(0, 100, 0, 4.0, [1.0, 2.0])
    assert bar.describe(first)["eval/s"] == "25.0"  # 100 evaluations in 4 s
    bar(first)
    second = report(1, 250, 50, 6.0, [0.5, 2.0])
    described = bar.describe(second)
    assert described["eval/s"] == "75.0"  # (250 - 100) / (6 - 4)
    assert described["cache"] == "17%"  # 50 hits of 300 lookups
    assert (described["f0"], described["f1"]) == ("0.5", "2")


def test_objective_names_from_argument_or_report():
    assert "rms_x" in ProgressBar(enabled=False, objective_names=["rms_x", "rms_y"]).describe(
        report(0, 1, 0, 1.0, [1.0, 2.0])
    )
    described = ProgressBar(enabled=False).describe(
        report(0, 1, 0, 1.0, [3.25, np.nan], objective_names=("a", "b"))
    )
    assert (described["a"], described["b"]) == ("3.25", "nan")


def test_enabled_bar_draws_generation_and_statistics():
    out = io.StringIO()
    bar = ProgressBar(total_generations=3, enabled=True, file=out)
    for g in range(4):
        bar(report(g, 10 * (g + 1), g, float(g + 1), [1.0 / (g + 1)]))
    bar.close()
    bar.close()  # idempotent
    text = out.getvalue()
    assert "3/3" in text and "eval/s=10.0" in text and "f0=0.25" in text


def test_off_by_default_when_not_a_terminal():
    out = io.StringIO()  # isatty() is False
    bar = ProgressBar(total_generations=2, file=out)
    assert bar.enabled is False
    bar(report(0, 5, 0, 1.0, [1.0]))
    bar.close()
    assert out.getvalue() == ""


def test_on_by_default_when_a_terminal():
    class FakeTTY(io.StringIO):
        def isatty(self):
            return True

    assert ProgressBar(file=FakeTTY()).enabled is True


@pytest.mark.parametrize("bad", [-1, 2.5, True])
def test_bad_total_generations_named(bad):
    with pytest.raises(ValueError, match=f"'total_generations'.*got {bad!r}"):
        ProgressBar(total_generations=bad)


def test_progress_line_prints_first_every_interval_and_last():
    from evo.progress import ProgressLine

    out = io.StringIO()
    line = ProgressLine(total_generations=4, objective_names=["mse"], interval=30.0, file=out)
    for gen, wall in enumerate([10.0, 20.0, 45.0, 50.0, 60.0]):
        line(report(gen, 100 * (gen + 1), 0, wall, [1.0 / (gen + 1)]))
    lines = out.getvalue().splitlines()
    # generation 0 (first), 2 (35 s after the last line), 4 (the last); not 1 nor 3
    assert [ln.split(":")[0] for ln in lines] == [
        "generation 0/4",
        "generation 2/4",
        "generation 4/4",
    ]
    assert "300 evaluations, best mse 0.3333, elapsed 45 s" in lines[1]
    # time left from the mean time per generation since the first report: (45 - 10) / 2 x 2
    assert lines[1].endswith("left ~35 s")
    assert lines[2].endswith("left ~0 s")


def test_progress_callback_is_a_bar_on_a_terminal_a_line_elsewhere_and_none_when_quiet():
    from evo.progress import ProgressLine, progress_callback

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    assert isinstance(progress_callback(3, file=Terminal()), ProgressBar)
    assert isinstance(progress_callback(3, file=io.StringIO()), ProgressLine)
    assert progress_callback(3, quiet=True, file=io.StringIO()) is None
    with pytest.raises(ValueError, match="'interval' parameter of ProgressLine"):
        ProgressLine(3, interval=0)
