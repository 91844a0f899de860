"""Time-blocked hold-out split of a training set into a fit part and a selection part.

The GA's error objectives are measured on the selection part of the training data, with the
consequents fitted on the fit part only, so that a chromosome is scored by how well its model
predicts samples it was not fitted to. Samples of a flight are correlated in time, so the split
is made of contiguous time blocks, and a guard gap of samples next to every boundary between a
fit block and a selection block is left out of the fit part (neighbouring samples would
otherwise leak the selection data into the fit).

Kinds:

- ``"blocks"`` (default): the samples are cut into ``blocks`` equal contiguous blocks, and a
  ``fraction`` of them, spread evenly over the flight, form the selection part. The selection
  part then covers the same attitude range as the fit part, which a final block of a
  sum-of-sines flight does not.
- ``"final"``: the last ``fraction`` of the samples.

A split is written ``KIND[:key=value,...]``, e.g. ``blocks:blocks=8,fraction=0.25,guard=0.25``
or ``final:fraction=0.2``; ``guard`` is in seconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["HOLDOUT_KINDS", "HoldoutSplit", "parse_holdout"]

HOLDOUT_KINDS = ("blocks", "final")


@dataclass(frozen=True)
class HoldoutSplit:
    """How a training set is split (see the module docstring).

    Attributes:
        kind: ``"blocks"`` or ``"final"``.
        fraction: share of the samples in the selection part, in (0, 0.5].
        blocks: number of contiguous blocks (``"blocks"`` only), >= 2.
        guard: seconds of fit samples dropped next to each fit/selection boundary, >= 0.
    """

    kind: str = "blocks"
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
            raise ValueError(f"holdout fraction must be a number in (0, 0.5]; got {f!r}")
        b = self.blocks
        if isinstance(b, bool) or not isinstance(b, int) or b < 2:
            raise ValueError(f"holdout blocks must be an integer >= 2; got {b!r}")
        g = self.guard
        if (
            isinstance(g, bool)
            or not isinstance(g, int | float)
            or not (math.isfinite(g) and g >= 0)
        ):
            raise ValueError(f"holdout guard must be a non-negative number of seconds; got {g!r}")
        object.__setattr__(self, "fraction", float(f))
        object.__setattr__(self, "guard", float(g))

    def selection_mask(self, n: int) -> np.ndarray:
        """``(n,)`` bool: True for the samples of the selection part (before the guard)."""
        if self.kind == "final":
            n_sel = max(1, int(round(self.fraction * n)))
            mask = np.zeros(n, dtype=bool)
            mask[n - n_sel :] = True
            return mask
        block = (np.arange(n) * self.blocks) // n  # block index of each sample, 0..blocks-1
        n_sel = max(1, int(round(self.fraction * self.blocks)))
        chosen = np.zeros(self.blocks, dtype=bool)
        chosen[((np.arange(n_sel) + 0.5) * self.blocks / n_sel).astype(int)] = True  # evenly spread
        return chosen[block]

    def indices(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Fit and selection sample indices for sample times ``t`` ``(N,)``.

        Raises:
            ValueError: if either part would be empty.
        """
        t = np.asarray(t, dtype=np.float64)
        n = t.shape[0]
        sel = self.selection_mask(n)
        fit = ~sel
        if self.guard > 0:
            edges = np.flatnonzero(np.diff(sel.astype(np.int8)) != 0)  # boundary after sample i
            for e in edges:
                boundary = 0.5 * (t[e] + t[e + 1])
                fit &= ~(np.abs(t - boundary) <= self.guard) | sel
        fit_idx, sel_idx = np.flatnonzero(fit), np.flatnonzero(sel)
        if fit_idx.size == 0 or sel_idx.size == 0:
            raise ValueError(
                f"the hold-out split {self.spec()} leaves an empty "
                f"{'fit' if fit_idx.size == 0 else 'selection'} part on {n} samples"
            )
        return fit_idx, sel_idx

    def spec(self) -> str:
        """The split as a string that :func:`parse_holdout` reads back."""
        if self.kind == "final":
            return f"final:fraction={self.fraction:g},guard={self.guard:g}"
        return f"blocks:blocks={self.blocks},fraction={self.fraction:g},guard={self.guard:g}"

    def to_dict(self) -> dict:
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
    kind, _, rest = str(text).strip().partition(":")
    kwargs: dict[str, object] = {}
    for item in filter(None, (s.strip() for s in rest.split(","))):
        key, eq, value = item.partition("=")
        key = key.strip()
        if not eq or key not in ("fraction", "blocks", "guard"):
            raise ValueError(
                f"holdout option {item!r}: expected key=value with key fraction, blocks or guard"
            )
        try:
            kwargs[key] = int(value) if key == "blocks" else float(value)
        except ValueError:
            raise ValueError(f"holdout option {key}={value!r}: not a number") from None
    return HoldoutSplit(kind=kind.strip(), **kwargs)  # type: ignore[arg-type]
