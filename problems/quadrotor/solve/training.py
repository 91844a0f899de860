"""A training set of the quadrotor identification with its precomputed regression constants."""

from __future__ import annotations

import copy
from collections.abc import Sequence
from typing import Any

import numpy as np

from problems.quadrotor.fuzzy.regression import (
    PAPER_ENTRIES,
    Entry,
    TorqueRegression,
    stack_torques,
)

__all__ = ["TrainingData"]


class TrainingData:
    """A training set with its precomputed regression constants (arrays only; picklable).

    Args:
        q, dq, ddq, tau: ``(N, 3)`` attitude, rates, accelerations and generalised torques.
        memberships: K, memberships per partition, or one K per partition.
        entries: model structure (default the paper's).
        ranges: ``(3, 2)`` normalisation ranges (default the training range).
        source: free text (e.g. the data file) recorded in the provenance of fitted models.
        family: the membership family (:mod:`problems.quadrotor.fuzzy.families`; default the
            paper's Zadeh memberships) or its name.
        consequent_order: 1 (local linear consequents, the paper's) or 0 (constants).
        predict_only: the set is only predicted, never fitted (a hold-out's selection part),
            so it may have fewer equations than the model has consequents.

    Attributes:
        regression: the :class:`~problems.quadrotor.fuzzy.regression.TorqueRegression` of ``q``,
            ``dq``, ``ddq``.
        y: ``(3N,)`` the torques in the row order of the regression matrix.
        source: as given.
    """

    def __init__(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        ddq: np.ndarray,
        tau: np.ndarray,
        memberships: int | Sequence[int] = 5,
        entries: Sequence[Entry] = PAPER_ENTRIES,
        ranges: np.ndarray | None = None,
        source: str | None = None,
        family: Any = "zadeh",
        consequent_order: int = 1,
        predict_only: bool = False,
    ) -> None:
        self.regression = TorqueRegression(
            q, dq, ddq, memberships, entries, ranges, family, consequent_order
        )
        tau = np.asarray(tau, dtype=np.float64)
        if tau.shape != (self.regression.n_samples, 3):
            raise ValueError(
                f"tau must have shape ({self.regression.n_samples}, 3) like q; got {tau.shape}"
            )
        if not np.all(np.isfinite(tau)):
            raise ValueError("tau must be finite")
        self.y = stack_torques(tau)
        self.source = source
        self.predict_only = bool(predict_only)
        self._check_size()

    def _check_size(self) -> None:
        reg = self.regression
        if not self.predict_only and 3 * reg.n_samples < reg.n_linear:
            raise ValueError(
                f"the model has {reg.n_linear} linear parameters ({len(reg.entries)} entries, "
                f"{reg.memberships} memberships) but the data give only 3 x {reg.n_samples} = "
                f"{3 * reg.n_samples} equations; use at least {-(-reg.n_linear // 3)} samples"
            )

    @classmethod
    def from_dataset(cls, df: Any, **kwargs: Any) -> TrainingData:
        """Build from a data-set table (:mod:`problems.quadrotor.physics.data`)."""
        from problems.quadrotor.physics.data import dataset_arrays

        _, q, dq, ddq, tau = dataset_arrays(df)
        return cls(q, dq, ddq, tau, **kwargs)

    def matrix(self, bs: Sequence[np.ndarray]) -> np.ndarray:
        """The regression matrix ``A(b)`` of this set (:meth:`TorqueRegression.matrix`)."""
        return self.regression.matrix(bs)

    def derivatives(self, bs: Sequence[np.ndarray]) -> Any:
        """Its breakpoint derivatives (:meth:`TorqueRegression.derivatives`)."""
        return self.regression.derivatives(bs)

    def with_structure(self, memberships: int | Sequence[int]) -> TrainingData:
        """The same training set with other memberships per partition (arrays shared)."""
        other = copy.copy(self)
        other.regression = self.regression.with_structure(memberships)
        other._check_size()
        return other

    @property
    def memberships(self) -> int | tuple[int, ...]:
        """K, memberships per partition (the tuple when partitions differ)."""
        return self.regression.memberships

    @property
    def structure(self) -> tuple[int, ...]:
        """Memberships of each partition, in order."""
        return self.regression.structure

    @property
    def group_sizes(self) -> tuple[int, ...]:
        """Genes of each partition: ``K_p - 1``."""
        return tuple(k - 1 for k in self.regression.structure)

    @property
    def n_partitions(self) -> int:
        """Number of partitions (gene groups)."""
        return len(self.regression.partitions)

    @property
    def n_genes(self) -> int:
        """Genes per chromosome: (K_p - 1) per partition."""
        return sum(self.group_sizes)
