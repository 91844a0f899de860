"""An identified TSK system over fuzzy partitions of any membership family (Nemes 2016, eq. 11).

:class:`TSKSystem` holds one entry's breakpoints and consequents and evaluates ``f(x)`` and
its input gradient (eq. 21) through :func:`~problems.quadrotor.fuzzy.partitions.tsk_regressors`.
It lives apart from :mod:`.partitions` because it needs the family
(:mod:`.families`), which builds on the Zadeh partitions.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from problems.quadrotor.fuzzy.families import ZADEH, MembershipFamily
from problems.quadrotor.fuzzy.partitions import knots, tsk_inputs, tsk_regressors

__all__ = ["TSKSystem"]


class TSKSystem:
    """An identified TSK system over ``d`` fuzzy partitions (eq. 11).

    Args:
        breakpoints: ``d`` arrays of interior breakpoints, one per input.
        consequents: ``(P,)`` parameters in the column order of :func:`tsk_regressors`.
        family: the membership family
            (:class:`~problems.quadrotor.fuzzy.families.MembershipFamily`; default the paper's
            Zadeh).
        consequent_order: 1 (local linear, the paper's) or 0 (constant consequents).
    """

    def __init__(
        self,
        breakpoints: Sequence[np.ndarray],
        consequents: np.ndarray,
        family: MembershipFamily | None = None,
        consequent_order: int = 1,
    ) -> None:
        self.family = ZADEH if family is None else family
        self.consequent_order = consequent_order
        self.breakpoints = [knots(b)[1:-1] for b in breakpoints]
        d = len(self.breakpoints)
        if d < 1:
            raise ValueError("breakpoints must hold at least one input's breakpoints")
        lattice = [self.family.n_memberships(b.shape[0] + 2) for b in self.breakpoints]
        P = int(np.prod(lattice)) * (d + 1 if consequent_order else 1)
        c = np.asarray(consequents, dtype=np.float64)
        if c.shape != (P,):
            raise ValueError(f"consequents must have shape ({P},); got shape {c.shape}")
        self.consequents = c

    @property
    def n_inputs(self) -> int:
        """Number of inputs d."""
        return len(self.breakpoints)

    def _regressors(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x = tsk_inputs(x)
        if x.shape[1] != self.n_inputs:
            raise ValueError(f"x must have shape (N, {self.n_inputs}); got shape {x.shape}")
        parts = [self.family.partition(x[:, m], b) for m, b in enumerate(self.breakpoints)]
        return tsk_regressors(x, parts, self.consequent_order)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """f(x), shape ``(N,)`` for normalised inputs ``(N, d)``."""
        F, _ = self._regressors(x)
        return F @ self.consequents

    def gradient(self, x: np.ndarray) -> np.ndarray:
        """df/dx (eq. 21), shape ``(N, d)``, with respect to the normalised inputs."""
        _, G = self._regressors(x)
        return np.einsum("npm,p->nm", G, self.consequents)
