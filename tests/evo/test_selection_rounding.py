"""SUS and roulette when floating-point rounding puts a pointer on the end of the wheel.

``np.searchsorted(cumulative, p, side="right")`` returns ``N`` (past the last individual) when a
pointer ``p`` reaches ``cumulative[-1]``; mathematically no pointer does, but rounding can. The
generator below always draws the largest double below 1 (``1 - 2**-53``), which puts the last
pointer as close to the end as any real draw can.
"""

from __future__ import annotations

import numpy as np
import pytest

from evo.selection import roulette_selection, stochastic_universal_sampling

LARGEST_BELOW_ONE = 1.0 - 2.0**-53


class EdgeGenerator(np.random.Generator):
    """A real numpy Generator whose uniform draws are all ``1 - 2**-53``."""

    def random(self, size=None, dtype=np.float64, out=None):
        return LARGEST_BELOW_ONE if size is None else np.full(size, LARGEST_BELOW_ONE)


def _edge_rng() -> EdgeGenerator:
    return EdgeGenerator(np.random.PCG64(0))


# Found by search: (u + n - 1) * (C_N / n) rounds up to exactly C_N for these five values.
ROUNDS_ONTO_THE_END = [
    0.9504636963259353,
    0.14415961271963373,
    0.9486494471372439,
    0.31183145201048545,
    0.42332644897257565,
]


def test_the_constructed_case_really_puts_the_last_sus_pointer_on_the_end():
    f = np.array(ROUNDS_ONTO_THE_END)
    total = np.cumsum(f)[-1]
    n = len(f)
    assert (LARGEST_BELOW_ONE + n - 1) * (total / n) >= total  # the rounding case is reached


def test_sus_last_pointer_rounding_onto_the_end_selects_the_last_individual():
    f = np.array(ROUNDS_ONTO_THE_END)
    idx = stochastic_universal_sampling(f, len(f), _edge_rng())
    assert idx.min() >= 0 and idx.max() < len(f)
    # brute force: pointer k lies in [C_{i-1}, C_i) of individual i; the one on C_N belongs to
    # the last individual with positive fitness
    c = np.concatenate([[0.0], np.cumsum(f)])
    pointers = (LARGEST_BELOW_ONE + np.arange(len(f))) * (c[-1] / len(f))
    expected = [min(int(np.searchsorted(c, p, side="right")) - 1, len(f) - 1) for p in pointers]
    assert sorted(idx.tolist()) == sorted(expected)


@pytest.mark.parametrize("select", [stochastic_universal_sampling, roulette_selection])
def test_a_pointer_on_the_end_never_picks_a_zero_fitness_tail(select):
    """Subnormal fitness: u * C_N rounds to C_N, and the last individuals have fitness 0."""
    f = np.array([2e-320, 1e-320, 0.0, 0.0])
    assert LARGEST_BELOW_ONE * f.sum() == f.sum()  # the rounding case is reached
    idx = select(f, 3, _edge_rng())
    assert idx.max() <= 1, "zero-fitness individuals must never be selected"
    assert 1 in idx.tolist()
