"""Membership families of the fuzzy partitions: the paper's Zadeh z/s/pi, or B-splines.

Every partition is fixed by its knot vector ``B = (0, b_1, ..., b_{K-2}, 1)``: the interior
breakpoints ``b`` come from the chromosome's numbers ``a`` by eq. 18 whatever the family, so the
genes and the structure's counts ``K`` (one per partition) keep their meaning. A family turns
the knots into memberships:

- ``zadeh`` (:mod:`problems.quadrotor.fuzzy`): the paper's ``K`` z/s/pi memberships, quadratic
  pieces with zero slope at every knot;
- ``bsplineK`` for order ``k`` in 2, 3, 4 (:mod:`problems.quadrotor.fuzzy.bspline`): the ``K + k - 2``
  clamped B-splines of order ``k`` on the same knots (``bspline2`` are ``K`` triangles,
  ``bspline4`` cubic memberships, C2 at simple knots).

A family offers what :class:`problems.quadrotor.fuzzy.regression.TorqueRegression` needs:
:meth:`MembershipFamily.memberships_at` (memberships and x-derivatives, in a form the breakpoint
derivatives can start from) and :meth:`MembershipFamily.partition_derivatives` (also their
derivatives with respect to the interior knots, for the variable-projection Jacobian).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from problems.quadrotor.fuzzy import partitions as fuzzy
from problems.quadrotor.fuzzy.bspline import ORDERS, bspline_partition, check_order

__all__ = ["MembershipFamily", "ZADEH", "FAMILY_SPECS", "parse_family"]

#: The family names accepted by :func:`parse_family`, in order.
FAMILY_SPECS = ("zadeh", *(f"bspline{k}" for k in ORDERS))


@dataclass(frozen=True)
class MembershipFamily:
    """A membership family: ``kind`` ``"zadeh"`` or ``"bspline"`` with its ``order``.

    Attributes:
        kind: ``"zadeh"`` or ``"bspline"``.
        order: the B-spline order (2, 3 or 4); 0 for ``zadeh``.
    """

    kind: str = "zadeh"
    order: int = 0

    def __post_init__(self) -> None:
        if self.kind == "zadeh":
            if self.order != 0:
                raise ValueError(f"the zadeh family has no order; got order={self.order!r}")
        elif self.kind == "bspline":
            object.__setattr__(self, "order", check_order(self.order))
        else:
            raise ValueError(f"family kind must be 'zadeh' or 'bspline'; got {self.kind!r}")

    @property
    def spec(self) -> str:
        """The name :func:`parse_family` reads (``"zadeh"``, ``"bspline4"``)."""
        return "zadeh" if self.kind == "zadeh" else f"bspline{self.order}"

    def n_memberships(self, knot_count: int) -> int:
        """Memberships of a partition with ``knot_count`` knots (its structure count ``K``)."""
        return int(knot_count) if self.kind == "zadeh" else int(knot_count) + self.order - 2

    def memberships_at(self, x: np.ndarray, b: np.ndarray) -> tuple:
        """``(mu, dmu, extra)``: memberships and x-derivatives ``(N, M)`` at interior knots
        ``b``, and what :meth:`partition_derivatives` may reuse (``at``)."""
        if self.kind == "zadeh":
            return fuzzy.memberships_at(x, b)
        mu, dmu = bspline_partition(x, b, self.order, knot_derivatives=False)
        return mu, dmu, ()

    def partition(self, x: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(mu, dmu)``, each ``(N, M)``."""
        mu, dmu, _ = self.memberships_at(x, b)
        return mu, dmu

    def partition_derivatives(
        self, x: np.ndarray, b: np.ndarray, at: tuple | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(mu, dmu, mu_b, dmu_b)``: as :func:`problems.quadrotor.fuzzy.partition_derivatives`
        (``mu_b``, ``dmu_b`` of shape ``(N, M, K-2)``)."""
        if self.kind == "zadeh":
            return fuzzy.partition_derivatives(x, b, at)
        return bspline_partition(x, b, self.order)

    def to_dict(self) -> dict:
        return {"family": self.spec}


#: The paper's family.
ZADEH = MembershipFamily()


def parse_family(text: str | MembershipFamily) -> MembershipFamily:
    """A family from its name (one of :data:`FAMILY_SPECS`), or the family itself.

    Raises:
        ValueError: an unknown name (the message lists the valid ones).
    """
    if isinstance(text, MembershipFamily):
        return text
    if not isinstance(text, str) or text not in FAMILY_SPECS:
        raise ValueError(f"family must be one of {', '.join(FAMILY_SPECS)}; got {text!r}")
    if text == "zadeh":
        return ZADEH
    return MembershipFamily("bspline", int(text[len("bspline") :]))
