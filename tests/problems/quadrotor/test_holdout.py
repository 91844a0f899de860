"""Tests of the time-blocked hold-out split."""

import numpy as np
import pytest

from problems.quadrotor.scoring.holdout import HoldoutSplit, parse_holdout


@pytest.mark.parametrize("blocks,fraction", [(8, 0.25), (10, 0.2), (5, 0.4), (4, 0.5)])
def test_blocks_split_spreads_the_selection_blocks_and_keeps_the_fraction(blocks, fraction):
    t = np.arange(1000) * 0.01
    split = HoldoutSplit("blocks", fraction=fraction, blocks=blocks, guard=0.0)
    fit, sel = split.indices(t)
    assert np.intersect1d(fit, sel).size == 0 and fit.size + sel.size == t.size
    assert sel.size / t.size == pytest.approx(fraction, abs=1.0 / blocks / 2)
    # contiguous runs of the selection part: round(fraction * blocks) of them, none at t = 0
    runs = np.split(sel, np.flatnonzero(np.diff(sel) > 1) + 1)
    assert len(runs) == max(1, round(fraction * blocks))
    assert sel[0] > 0


def test_guard_gap_keeps_fit_samples_away_from_selection_samples():
    t = np.arange(2000) * 0.02
    fit, sel = HoldoutSplit("blocks", guard=0.3).indices(t)
    # brute force: the time distance from every fit sample to the nearest selection sample
    gap = np.min(np.abs(t[fit][:, None] - t[sel][None, :]), axis=1)
    assert gap.min() > 0.3 - 0.01 - 1e-9
    assert np.intersect1d(fit, sel).size == 0


def test_final_split():
    t = np.linspace(0, 10, 501)
    fit, sel = HoldoutSplit("final", fraction=0.2, guard=0.5).indices(t)
    assert sel[0] == 401 and sel[-1] == 500
    assert t[fit].max() < t[sel].min() - 0.5 + 0.02


def test_parse_round_trip_and_errors():
    for s in (HoldoutSplit(), HoldoutSplit("final", fraction=0.3, guard=0.0)):
        assert parse_holdout(s.spec()) == s
    assert parse_holdout("folds") == HoldoutSplit()
    assert parse_holdout("blocks") == HoldoutSplit("blocks")
    with pytest.raises(
        ValueError, match="holdout kind must be one of folds, blocks, final; got 'last'"
    ):
        parse_holdout("last")
    with pytest.raises(
        ValueError, match=r"holdout fraction must be a number in \(0, 0.5\]; got 0.9"
    ):
        parse_holdout("final:fraction=0.9")
    with pytest.raises(ValueError, match="'fraction' does not apply to a 'folds' split"):
        parse_holdout("folds:fraction=0.3")
    with pytest.raises(ValueError, match="'blocks' does not apply to a 'final' split"):
        parse_holdout("final:blocks=4")
    with pytest.raises(ValueError, match="holdout option 'size=3'"):
        parse_holdout("blocks:size=3")
    with pytest.raises(ValueError, match="leaves an empty fit part on 10 samples"):
        HoldoutSplit("blocks", blocks=2, fraction=0.5, guard=100.0).indices(np.arange(10.0))


def test_folds_hold_out_every_block_once_with_guard_gaps():
    t = np.arange(800) * 0.02
    split = HoldoutSplit(blocks=5, guard=0.1)
    folds = split.fold_indices(t)
    assert len(folds) == 5
    held_all = np.concatenate([held for held, _ in folds])
    np.testing.assert_array_equal(np.sort(held_all), np.arange(t.size))  # a partition
    for held, excluded in folds:
        assert np.all(np.diff(held) == 1)  # one contiguous block
        assert set(held) <= set(excluded)
        fit = np.setdiff1d(np.arange(t.size), excluded)
        # brute force: no fit sample within the guard of a held-out sample
        gap = np.min(np.abs(t[fit][:, None] - t[held][None, :]), axis=1)
        assert gap.min() > 0.1 - 0.02 - 1e-9
        assert excluded.size - held.size <= 2 * 6  # at most two guard bands of 0.1 s
    with pytest.raises(ValueError, match="single hold-out: use indices"):
        HoldoutSplit("blocks").fold_indices(t)
    with pytest.raises(ValueError, match="every block in turn: use fold_indices"):
        split.indices(t)
