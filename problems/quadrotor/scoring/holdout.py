"""Time-blocked hold-out of a training set: which samples score a chromosome, fitted on which.

The GA's error objectives are measured on samples the consequents were not fitted to, so that a
chromosome is scored by how well its model predicts unseen samples of the flight. Samples of a
flight are correlated in time, so the held-out samples are contiguous time blocks, and a guard
gap of samples next to every boundary of a held-out block is left out of the fit (neighbouring
samples would otherwise leak the held-out data into the fit).

Kinds:

- ``"folds"`` (default): blocked cross-validation. The flight is cut into ``blocks`` equal
  contiguous blocks; each block in turn is held out and predicted by the consequents fitted on
  the other blocks (less the guard gaps). Every training sample is predicted once, every fit
  uses most of the data, and the score is far less noisy than one hold-out block's. The
  regularised normal equations make this cheap: the Gram matrix of the rest is the full one
  minus the block's (:func:`problems.quadrotor.solve.regularisation.choose_lambda_cv`).
- ``"blocks"``: one hold-out: a ``fraction`` of the blocks, spread evenly over the flight, form a
  *selection* part (covering the same attitude range as the fit part, which a final block of a
  sum-of-sines flight does not); the consequents are fitted on the rest.
- ``"final"``: one hold-out: the last ``fraction`` of the samples.

A split is written ``KIND[:key=value,...]``, e.g. ``folds:blocks=8,guard=0.25``,
``blocks:blocks=8,fraction=0.25,guard=0.25`` or ``final:fraction=0.2``; ``guard`` is in seconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from evo.messages import shown
from problems.quadrotor.physics.option_text import parse_option_text

__all__ = ["HOLDOUT_KINDS", "HoldoutSplit", "parse_holdout"]

HOLDOUT_KINDS = ("folds", "blocks", "final")


@dataclass(frozen=True)
class HoldoutSplit:
    """Which samples are held out (see the module docstring).

    Attributes:
        kind: ``"folds"``, ``"blocks"`` or ``"final"``.
        fraction: share of the samples in the selection part, in (0, 0.5] (``"blocks"`` and
            ``"final"``).
        blocks: number of contiguous blocks (``"folds"`` and ``"blocks"``), >= 2.
        guard: seconds of fit samples dropped next to each boundary of a held-out block, >= 0.
    """

    kind: str = "folds"
    fraction: float = 0.25
    blocks: int = 8
    guard: float = 0.25

    def __post_init__(self) -> None:
        if self.kind not in HOLDOUT_KINDS:
            raise ValueError(
                f"holdout kind must be one of {', '.join(HOLDOUT_KINDS)}; got {self.kind!r}"
            )
        f = self.fraction
        if isinstance(f, bool) or not isinstance(f, int | float) or not (0 < f <= 0.5):
            raise ValueError(f"holdout fraction must be a number in (0, 0.5]; got {shown(f)}")
        b = self.blocks
        if isinstance(b, bool) or not isinstance(b, int) or b < 2:
            raise ValueError(f"holdout blocks must be an integer >= 2; got {shown(b)}")
        g = self.guard
        if (
            isinstance(g, bool)
            or not isinstance(g, int | float)
            or not (math.isfinite(g) and g >= 0)
        ):
            raise ValueError(
                f"holdout guard must be a non-negative number of seconds; got {shown(g)}"
            )
        object.__setattr__(self, "fraction", float(f))
        object.__setattr__(self, "guard", float(g))

    @property
    def cross_validation(self) -> bool:
        """Whether every block is held out in turn (``"folds"``)."""
        return self.kind == "folds"

    def _block_of(self, n: int) -> np.ndarray:
        """Block index of each of ``n`` samples, 0..blocks-1."""
        return (np.arange(n) * self.blocks) // n

    def selection_mask(self, n: int) -> np.ndarray:
        """``(n,)`` bool: the single selection part (``"blocks"``, ``"final"``)."""
        if self.cross_validation:
            raise ValueError("a 'folds' split holds out every block in turn: use fold_indices")
        if self.kind == "final":
            n_sel = max(1, int(round(self.fraction * n)))
            mask = np.zeros(n, dtype=bool)
            mask[n - n_sel :] = True
            return mask
        n_sel = max(1, int(round(self.fraction * self.blocks)))
        chosen = np.zeros(self.blocks, dtype=bool)
        chosen[((np.arange(n_sel) + 0.5) * self.blocks / n_sel).astype(int)] = True  # spread
        return chosen[self._block_of(n)]

    def _guarded_fit(self, t: np.ndarray, held: np.ndarray) -> np.ndarray:
        """``~held`` less the samples within ``guard`` seconds of a boundary of ``held``."""
        fit = ~held
        if self.guard > 0:
            edges = np.flatnonzero(np.diff(held.astype(np.int8)) != 0)  # boundary after sample i
            for e in edges:
                boundary = 0.5 * (t[e] + t[e + 1])
                fit &= ~(np.abs(t - boundary) <= self.guard) | held
        return fit

    def indices(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Fit and selection sample indices of a single hold-out, for sample times ``t``.

        Raises:
            ValueError: for a ``"folds"`` split, or if either part would be empty.
        """
        t = np.asarray(t, dtype=np.float64)
        sel = self.selection_mask(t.shape[0])
        fit_idx, sel_idx = np.flatnonzero(self._guarded_fit(t, sel)), np.flatnonzero(sel)
        if fit_idx.size == 0 or sel_idx.size == 0:
            raise ValueError(
                f"the hold-out split {self.spec()} leaves an empty "
                f"{'fit' if fit_idx.size == 0 else 'selection'} part on {t.shape[0]} samples"
            )
        return fit_idx, sel_idx

    def fold_indices(self, t: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per fold (``"folds"``): the held-out samples and every sample left out of its fit.

        Returns:
            ``blocks`` pairs ``(held, excluded)`` of sample indices; ``excluded`` is ``held``
            plus the guard gaps around it, so the fold's fit uses the complement of
            ``excluded``. The held-out blocks partition the samples.

        Raises:
            ValueError: for a single hold-out split, or if a fold's fit would be empty.
        """
        if not self.cross_validation:
            raise ValueError(f"the split {self.spec()} is a single hold-out: use indices")
        t = np.asarray(t, dtype=np.float64)
        n = t.shape[0]
        block = self._block_of(n)
        folds = []
        for k in range(self.blocks):
            held = block == k
            fit = self._guarded_fit(t, held)
            if not fit.any() or not held.any():
                raise ValueError(
                    f"the hold-out split {self.spec()} leaves fold {k} with an empty "
                    f"{'fit' if not fit.any() else 'held-out'} part on {n} samples"
                )
            folds.append((np.flatnonzero(held), np.flatnonzero(~fit)))
        return folds

    def spec(self) -> str:
        """The split as a string that :func:`parse_holdout` reads back."""
        if self.kind == "final":
            return f"final:fraction={self.fraction:g},guard={self.guard:g}"
        if self.kind == "folds":
            return f"folds:blocks={self.blocks},guard={self.guard:g}"
        return f"blocks:blocks={self.blocks},fraction={self.fraction:g},guard={self.guard:g}"

    def to_dict(self) -> dict:
        """JSON-able fields."""
        return {
            "kind": self.kind,
            "fraction": self.fraction,
            "blocks": self.blocks,
            "guard": self.guard,
        }


def parse_holdout(text: str) -> HoldoutSplit:
    """Read ``KIND[:key=value,...]`` (see the module docstring).

    Raises:
        ValueError: naming the bad part and what is expected.
    """
    kind, kwargs = parse_option_text(
        text, "holdout", {"fraction": float, "blocks": int, "guard": float}
    )
    unused = {"folds": "fraction", "final": "blocks"}.get(kind)
    if unused in kwargs:
        raise ValueError(f"holdout option {unused!r} does not apply to a {kind!r} split")
    return HoldoutSplit(kind=kind, **kwargs)  # type: ignore[arg-type]
