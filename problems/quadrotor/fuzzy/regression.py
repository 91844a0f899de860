"""The regression matrix A(b) of the fuzzy grey-box quadrotor model (Nemes 2016, eqs. 3, 21-24).

The unknown inertia entries are first-order TSK systems (:mod:`problems.quadrotor.fuzzy.partitions`) of the
normalised attitude; with the paper's structure (eq. 22-23, :data:`PAPER_ENTRIES`)::

    D11, D12 constants;  D13(theta), D22(phi): one input;  D23(phi, theta), D33(phi, theta): two,

which is 2 + 10 + 10 + 75 + 75 = 172 linear unknowns with 5 memberships per input. The torques
of the Euler-Lagrange equation (eq. 3)::

    tau_i = sum_j D_ij ddq_j + sum_{j,k} G_ijk dq_j dq_k,
    G_ijk = 1/2 (dD_ij/dq_k + dD_ik/dq_j - dD_jk/dq_i)

are linear in every D_ij and its gradient, so ``tau = A(b) c``. For an entry (r, s) with the
symmetric indicator matrix E (E_rs = E_sr = 1) and a regressor phi(q), the column is::

    tau_i = (E ddq)_i phi + sum_m Q_im dphi/dq_m,
    Q_im = sum_{j,k} 1/2 (E_ij delta_km + E_ik delta_jm - E_jk delta_im) dq_j dq_k,

i.e. the general Christoffel formula applied to E, not the paper's hand-written eq. 24 (which
has an index slip, see the project note). ``E ddq`` and ``Q`` depend on the data only and are
computed once; ``dphi/dq_m = (dphi/dx_m) / range_m`` by the chain rule through the
normalisation ``x_m = (q_m - lo_m) / range_m`` to [0, 1] over the training range.

Rows are component-major: row ``i * N + n`` is torque component ``i`` (phi, theta, psi) of
sample ``n``, so ``A @ c`` matches :func:`stack_torques` of an ``(N, 3)`` torque array. Columns
are entry by entry in the order of the entries, each in the order of
:func:`problems.quadrotor.fuzzy.partitions.tsk_regressors`.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from problems.quadrotor.fuzzy.families import ZADEH, MembershipFamily, parse_family
from problems.quadrotor.fuzzy.partitions import (
    check_memberships,
    replace_factor,
    rule_product,
    tsk_rule_derivatives,
)
from problems.quadrotor.fuzzy.support import unsupported_interval
from problems.quadrotor.physics.model import christoffel_from_gradient

__all__ = [
    "COORDINATES",
    "MIN_RANGE_WIDTH",
    "Entry",
    "PAPER_ENTRIES",
    "TorqueRegression",
    "BreakpointDerivatives",
    "check_consequent_order",
    "check_structure",
    "compact_structure",
    "entry_shapes",
    "partition_names",
    "stack_torques",
    "unstack_torques",
]

#: Names of the generalised coordinates, in order.
COORDINATES = ("phi", "theta", "psi")
#: The narrowest normalisation range of a used coordinate [rad]: far below any attitude sensor's
#: resolution, and wide enough that normalising an angle within the data's limits never
#: overflows (a range of 5e-324 does).
MIN_RANGE_WIDTH = 1e-9


@dataclass(frozen=True)
class Entry:
    """One unknown inertia-matrix entry D_rs as a TSK system of some coordinates.

    Attributes:
        name: e.g. ``"D23"``.
        index: ``(r, s)`` with ``r <= s``, 0-based.
        inputs: coordinate indices (0 phi, 1 theta, 2 psi) the entry depends on; ``()`` means a
            constant.
    """

    name: str
    index: tuple[int, int]
    inputs: tuple[int, ...]

    def __post_init__(self) -> None:
        r, s = self.index
        if not (0 <= r <= s <= 2):
            raise ValueError(
                f"Entry.index must be (r, s) with 0 <= r <= s <= 2; got {self.index!r}"
            )
        if len(set(self.inputs)) != len(self.inputs) or any(
            m not in (0, 1, 2) for m in self.inputs
        ):
            raise ValueError(
                f"Entry.inputs must be distinct coordinate indices in (0, 1, 2); got {self.inputs!r}"
            )

    def n_linear(self, memberships: int | Sequence[int], consequent_order: int = 1) -> int:
        """Number of consequent parameters: 1 for a constant, K_1 ... K_d (d + 1) otherwise
        (K_1 ... K_d with constant consequents, ``consequent_order=0``).

        Args:
            memberships: K for every input, or one K per input (in the order of ``inputs``).
            consequent_order: 1 (the paper's local linear models) or 0 (constants).
        """
        d = len(self.inputs)
        if d == 0:
            return 1
        ks = (memberships,) * d if isinstance(memberships, int | np.integer) else memberships
        if len(ks) != d:
            raise ValueError(f"{self.name} has {d} inputs; got {len(ks)} membership counts")
        return math.prod(int(k) for k in ks) * (d + 1 if consequent_order else 1)


def check_consequent_order(order: int) -> int:
    """``order`` as an int; ValueError unless 0 (constant) or 1 (local linear) consequents."""
    if isinstance(order, bool) or order not in (0, 1):
        raise ValueError(f"consequent_order must be 0 or 1; got {order!r}")
    return int(order)


#: The paper's structure (eqs. 22-23).
PAPER_ENTRIES: tuple[Entry, ...] = (
    Entry("D11", (0, 0), ()),
    Entry("D12", (0, 1), ()),
    Entry("D13", (0, 2), (1,)),
    Entry("D22", (1, 1), (0,)),
    Entry("D23", (1, 2), (0, 1)),
    Entry("D33", (2, 2), (0, 1)),
)


def stack_torques(tau: np.ndarray) -> np.ndarray:
    """``(N, 3)`` torques -> ``(3N,)`` in the row order of A (component-major)."""
    tau = np.asarray(tau, dtype=np.float64)
    if tau.ndim != 2 or tau.shape[1] != 3:
        raise ValueError(f"tau must have shape (N, 3); got shape {tau.shape}")
    return np.ascontiguousarray(tau.T).reshape(-1)


def unstack_torques(y: np.ndarray) -> np.ndarray:
    """``(3N,)`` in the row order of A -> ``(N, 3)`` torques."""
    y = np.asarray(y, dtype=np.float64)
    if y.ndim != 1 or y.shape[0] % 3:
        raise ValueError(f"y must have shape (3N,); got shape {y.shape}")
    return y.reshape(3, -1).T.copy()


def _states(x: np.ndarray, name: str) -> np.ndarray:
    a = np.asarray(x, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(
            f"{name} must have shape (N, 3) ordered (phi, theta, psi); got shape {a.shape}"
        )
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite")
    return a


def _indicator(index: tuple[int, int]) -> np.ndarray:
    E = np.zeros((3, 3))
    r, s = index
    E[r, s] = E[s, r] = 1.0
    return E


def christoffel_pattern(index: tuple[int, int]) -> np.ndarray:
    """T[i, j, k, m] = 1/2 (E_ij d_km + E_ik d_jm - E_jk d_im), shape (3, 3, 3, 3).

    ``G_ijk = sum_m T[i, j, k, m] df/dq_m`` for the inertia matrix ``f(q) E``.
    """
    # dD_ij/dq_k = E_ij delta_km for df/dq_m = 1: one gradient per m, batched on the first axis
    gradients = np.einsum("ij,km->mijk", _indicator(index), np.eye(3))
    return np.ascontiguousarray(christoffel_from_gradient(gradients).transpose(1, 2, 3, 0))


def check_structure(memberships: int | Sequence[int], names: Sequence[str]) -> tuple[int, ...]:
    """Memberships per partition as a tuple; ValueError naming the partition otherwise.

    Args:
        memberships: one K for every partition, or one K per partition (each an integer >= 2).
        names: the partitions' names (e.g. ``"D23(phi)"``), in order.
    """
    if isinstance(memberships, int | np.integer) and not isinstance(memberships, bool):
        return (check_memberships(memberships),) * len(names)
    if isinstance(memberships, str) or not isinstance(memberships, Sequence | np.ndarray):
        raise ValueError(
            f"memberships must be an integer >= 2 or one per partition ({len(names)}); "
            f"got {memberships!r}"
        )
    ks = list(memberships)
    if len(ks) != len(names):
        raise ValueError(
            f"memberships must hold one count per partition ({len(names)}: {', '.join(names)}); "
            f"got {len(ks)}"
        )
    out = []
    for name, k in zip(names, ks, strict=True):
        try:
            out.append(check_memberships(k))
        except ValueError as exc:
            raise ValueError(f"memberships of {name}: {exc}") from None
    return tuple(out)


def partition_names(entries: Sequence[Entry]) -> tuple[str, ...]:
    """``"D13(theta)"``-style names of the partitions (each entry's inputs, in order)."""
    return tuple(f"{e.name}({COORDINATES[m]})" for e in entries for m in e.inputs)


def entry_shapes(entries: Sequence[Entry], structure: Sequence[int]) -> list[tuple[int, ...]]:
    """The rule-lattice shape of each entry: the memberships of each of its inputs, taken in
    order from ``structure`` (one count per partition, as :func:`check_structure` returns);
    ``()`` for a constant."""
    shapes, p = [], 0
    for e in entries:
        shapes.append(tuple(int(k) for k in structure[p : p + len(e.inputs)]))
        p += len(e.inputs)
    return shapes


def compact_structure(structure: Sequence[int]) -> int | tuple[int, ...]:
    """The single K when every partition has it, else the tuple (for display and JSON)."""
    ks = tuple(int(k) for k in structure)
    return ks[0] if ks and all(k == ks[0] for k in ks) else ks


class TorqueRegression:
    """Data-dependent constants and the assembly of A(b) for one training set.

    Args:
        q, dq, ddq: ``(N, 3)`` attitude, rates and accelerations (phi, theta, psi), radians.
        memberships: K, memberships per input partition (the paper: 5), or one K per partition
            in the order of :attr:`partitions`.
        entries: the model structure (default :data:`PAPER_ENTRIES`).
        ranges: ``(3, 2)`` normalisation ranges ``[lo, hi]`` per coordinate; default the
            training range ``[min q, max q]``. Only the ranges of used inputs must be non-empty.

    The instance holds arrays only (cheap to pickle).
    """

    def __init__(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        ddq: np.ndarray,
        memberships: int | Sequence[int] = 5,
        entries: Sequence[Entry] = PAPER_ENTRIES,
        ranges: np.ndarray | None = None,
        family: MembershipFamily | str = ZADEH,
        consequent_order: int = 1,
    ) -> None:
        q, dq, ddq = _states(q, "q"), _states(dq, "dq"), _states(ddq, "ddq")
        if not (q.shape == dq.shape == ddq.shape):
            raise ValueError(
                f"q, dq and ddq must have the same shape; got {q.shape}, {dq.shape}, {ddq.shape}"
            )
        if q.shape[0] < 1:
            raise ValueError("q must hold at least one sample")
        self.entries = tuple(entries)
        if not self.entries or not all(isinstance(e, Entry) for e in self.entries):
            raise ValueError("entries must be a non-empty sequence of Entry")
        #: the partitions (gene groups), in order: (entry index, coordinate index)
        self.partitions = tuple((i, m) for i, e in enumerate(self.entries) for m in e.inputs)
        #: the membership family of every partition
        self.family = parse_family(family)
        #: 1: local linear consequents (the paper's), 0: constants
        self.consequent_order = check_consequent_order(consequent_order)
        self._set_structure(memberships)
        if ranges is None:
            ranges = np.column_stack([q.min(axis=0), q.max(axis=0)])
        ranges = np.asarray(ranges, dtype=np.float64)
        if ranges.shape != (3, 2) or not np.all(np.isfinite(ranges)):
            raise ValueError(f"ranges must be a finite (3, 2) array of [lo, hi]; got {ranges!r}")
        used = sorted({m for e in self.entries for m in e.inputs})
        for m in used:
            if not ranges[m, 1] - ranges[m, 0] >= MIN_RANGE_WIDTH:
                raise ValueError(
                    f"the normalisation range of {COORDINATES[m]} must be non-empty; got "
                    f"[{float(ranges[m, 0])}, {float(ranges[m, 1])}] (narrower than "
                    f"{MIN_RANGE_WIDTH:g} rad: is it constant in the data?)"
                )
        self.ranges = ranges
        self.n_samples = q.shape[0]
        span = np.where(ranges[:, 1] > ranges[:, 0], ranges[:, 1] - ranges[:, 0], 1.0)
        self.x = (q - ranges[:, 0]) / span  # (N, 3) normalised
        self._inertial = []  # per entry (3, N): E ddq
        self._coriolis = []  # per entry (3, N, d): Q[:, :, inputs] / range
        self._coriolis_t = []  # the same as (d, 3, N)
        self._xt = []  # per entry (d + 1, N): 1 and the entry's normalised inputs
        for e in self.entries:
            E = _indicator(e.index)
            self._inertial.append(np.ascontiguousarray((ddq @ E).T))
            T = christoffel_pattern(e.index)
            Q = np.einsum("ijkm,nj,nk->inm", T, dq, dq)
            idx = list(e.inputs)
            self._coriolis.append(np.ascontiguousarray(Q[:, :, idx] / span[idx]))
            self._coriolis_t.append(np.ascontiguousarray(self._coriolis[-1].transpose(2, 0, 1)))
            self._xt.append(np.vstack([np.ones(q.shape[0]), self.x[:, idx].T]))

    def _set_structure(self, memberships: int | Sequence[int]) -> None:
        #: memberships per partition, in the order of :attr:`partitions`
        self.structure = check_structure(memberships, self.partition_names)
        #: the compact form: the single K, or the tuple when partitions differ
        self.memberships = compact_structure(self.structure)
        #: membership functions per partition (the family's count for each structure count K)
        self.lattice = tuple(self.family.n_memberships(k) for k in self.structure)
        sizes = [
            e.n_linear(shape, self.consequent_order)
            for e, shape in zip(self.entries, entry_shapes(self.entries, self.lattice), strict=True)
        ]
        offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
        self.columns = tuple(slice(int(offsets[i]), int(offsets[i + 1])) for i in range(len(sizes)))
        self.n_linear = int(offsets[-1])
        #: per partition, the breakpoints last seen and their memberships (:meth:`_memberships`)
        self._membership_cache: dict[int, tuple[bytes, tuple]] = {}

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["_membership_cache"] = {}  # recomputed where needed: never sent to workers
        return state

    def with_structure(self, memberships: int | Sequence[int]) -> TorqueRegression:
        """The same data with other memberships per partition (the data constants are shared)."""
        other = copy.copy(self)
        other._set_structure(memberships)
        return other

    @property
    def partition_names(self) -> tuple[str, ...]:
        """``"D13(theta)"``-style names of the partitions, in order."""
        return partition_names(self.entries)

    def sorted_inputs(self) -> list[np.ndarray]:
        """Per partition, its normalised inputs sorted ascending, ``(N,)`` each (computed once
        per coordinate, shared by structures; read-only)."""
        if getattr(self, "_sorted_x", None) is None:
            self._sorted_x = np.sort(self.x, axis=0).T.copy()
            self._sorted_x.flags.writeable = False
        return [self._sorted_x[m] for _, m in self.partitions]

    def unsupported_interval(self, bs: Sequence[np.ndarray]) -> str:
        """``""``, or why breakpoints ``bs`` are not supported by these samples: a knot
        interval holding less than :data:`~.support.MIN_INTERVAL_SHARE` of them
        (:func:`~.support.unsupported_interval`)."""
        return unsupported_interval(self.partition_names, self.sorted_inputs(), bs)

    @property
    def n_breakpoints(self) -> int:
        """Total number of interior breakpoints over all partitions."""
        return sum(k - 2 for k in self.structure)

    def _check_breakpoints(self, bs: Sequence[np.ndarray]) -> list[np.ndarray]:
        if len(bs) != len(self.partitions):
            raise ValueError(
                f"breakpoints must hold one array per partition ({len(self.partitions)}: "
                f"{', '.join(self.partition_names)}); got {len(bs)}"
            )
        out = []
        for name, k, b in zip(self.partition_names, self.structure, bs, strict=True):
            arr = np.asarray(b, dtype=np.float64)
            if arr.shape != (k - 2,):
                raise ValueError(
                    f"breakpoints of {name} must have shape ({k - 2},); got {arr.shape}"
                )
            out.append(arr)
        return out

    def _entry_inputs(self, bs: Sequence[np.ndarray]):
        """Yield (entry index, entry, normalised inputs (N, d), the :func:`memberships_at` of
        each of its partitions) per fuzzy entry."""
        p = 0
        for i, e in enumerate(self.entries):
            if not e.inputs:
                continue
            x = self.x[:, list(e.inputs)]
            yield i, e, x, [self._memberships(p + m, x[:, m], bs[p + m]) for m in range(x.shape[1])]
            p += len(e.inputs)

    def _memberships(self, p: int, x: np.ndarray, b: np.ndarray) -> tuple:
        """:func:`memberships_at` of partition ``p`` (inputs ``x``) at breakpoints ``b``,
        computed once for the last breakpoints seen: the refinement asks for A at a point, then
        for its breakpoint derivatives at the same point. The arrays are read-only (shared)."""
        key = b.tobytes()
        hit = self._membership_cache.get(p)
        if hit is not None and hit[0] == key:
            return hit[1]
        at = self.family.memberships_at(x, b)
        for arr in (at[0], at[1], *at[2]):
            arr.flags.writeable = False
        self._membership_cache[p] = (key, at)
        return at

    def matrix(self, bs: Sequence[np.ndarray]) -> np.ndarray:
        """The regression matrix A(b), shape ``(3N, n_linear)``, with ``A @ c`` the torques.

        Returned in Fortran (column-major) order, as LAPACK factorises it.

        Args:
            bs: one ``(K_p - 2,)`` breakpoint array per partition, in the order of
                :attr:`partitions`.
        """
        bs = self._check_breakpoints(bs)
        N = self.n_samples
        At = np.empty((self.n_linear, 3, N))  # C order: A = At.reshape(P, 3N).T is F order
        for i, e in enumerate(self.entries):
            if not e.inputs:
                At[self.columns[i]] = self._inertial[i][None]
        for i, _e, x, parts in self._entry_inputs(bs):
            d = x.shape[1]
            mus = [np.ascontiguousarray(mu.T) for mu, _, _ in parts]  # (K, N) each
            dmus = [np.ascontiguousarray(dmu.T) for _, dmu, _ in parts]
            w = rule_product(mus, axis=0)  # (R, N) rule weights, eq. 11
            R = w.shape[0]
            block = At[self.columns[i]].reshape(R, -1, 3, N)  # a view (contiguous slice)
            M = self._inertial[i][None]  # (1, 3, N)
            Q = self._coriolis_t[i]  # (d, 3, N)
            Xt = self._xt[i]  # (d + 1, N): 1, x_1, ..., x_d
            wx = [rule_product(replace_factor(mus, m, dmus[m]), axis=0) for m in range(d)]
            n_x = d + 1 if self.consequent_order else 1
            block = block[:, :n_x]
            for j in range(n_x):
                # regressor w_l X_j and its x_m-derivatives (eq. 21)
                np.multiply((w * Xt[j])[:, None, :], M, out=block[:, j])
                for m in range(d):
                    Gm = wx[m] * Xt[j]
                    if j == m + 1:
                        Gm += w
                    block[:, j] += Gm[:, None, :] * Q[m][None]
        return At.reshape(self.n_linear, 3 * N).T

    def derivatives(self, bs: Sequence[np.ndarray]) -> BreakpointDerivatives:
        """What the products ``(dA/db_k) c`` and ``(dA/db_k)^T r`` need at breakpoints ``bs``."""
        bs = self._check_breakpoints(bs)
        parts = []
        p = 0
        for i, _e, x, ats in self._entry_inputs(bs):
            fam = self.family
            pd = [fam.partition_derivatives(x[:, m], bs[p + m], at) for m, at in enumerate(ats)]
            p += x.shape[1]
            X = np.concatenate([np.ones((x.shape[0], 1)), x], axis=1)
            if not self.consequent_order:
                X = X[:, :1]
            parts.append((i, X, pd))
        return BreakpointDerivatives(self, parts)


_LETTERS = "abcdefghijklm"


def _contract(T: np.ndarray, m: int, factors: Sequence[np.ndarray], per_sample: bool) -> np.ndarray:
    """Contract every rule index of ``T`` but input ``m``'s with that input's factor.

    ``T`` is ``(N, K_1, ..., K_d)`` (``per_sample``) or ``(K_1, ..., K_d)``; ``factors[j]`` is
    ``(N, K_j)``. Returns ``(N, K_m)``: ``sum_{i_j, j != m} T[n, i] prod_{j != m} f_j[n, i_j]``.
    """
    d = len(factors)
    idx = _LETTERS[:d]
    ops = [T]
    subs = [("n" if per_sample else "") + idx]
    for j in range(d):
        if j != m:
            ops.append(factors[j])
            subs.append("n" + idx[j])
    if len(ops) == 1:  # one input: nothing to contract
        return T if per_sample else np.broadcast_to(T, (factors[m].shape[0], T.shape[0]))
    return np.einsum(",".join(subs) + "->n" + idx[m], *ops, optimize=False)


class BreakpointDerivatives:
    """Breakpoint derivatives of A(b), kept per partition (memberships and their derivatives).

    Built by :meth:`TorqueRegression.derivatives`; breakpoints are ordered partition by
    partition as in :attr:`TorqueRegression.partitions`. :meth:`dA_c` contracts the consequents
    with the memberships of the other inputs first, so it never forms a rule-by-breakpoint
    array; :meth:`dAT_r` (Golub-Pereyra only) builds the rule-weight derivatives.
    """

    def __init__(self, regression: TorqueRegression, parts: list) -> None:
        self.regression = regression
        self._parts = parts
        self._rules: list | None = None

    def _rule_derivatives(self) -> list:
        if self._rules is None:
            self._rules = [(i, X, tsk_rule_derivatives(pd)) for i, X, pd in self._parts]
        return self._rules

    def dA_c(self, c: np.ndarray) -> np.ndarray:
        """``(dA/db_k) c`` for every breakpoint k, shape ``(3N, n_breakpoints)``."""
        reg = self.regression
        N = reg.n_samples
        c = np.asarray(c, dtype=np.float64)
        if c.shape != (reg.n_linear,):
            raise ValueError(f"c must have shape ({reg.n_linear},); got {c.shape}")
        out = np.empty((3, N, reg.n_breakpoints))
        col = 0
        for i, X, pd in self._parts:
            d = len(pd)
            linear = X.shape[1] > 1  # local linear consequents (else constants)
            Ks = tuple(t[0].shape[1] for t in pd)
            C = c[reg.columns[i]].reshape(-1, X.shape[1])  # (R, d+1) or (R, 1)
            g = (X @ C.T).reshape((N, *Ks))  # rule consequents g_l(x_n)
            Cj = [C[:, j + 1].reshape(Ks) for j in range(d)] if linear else None
            mus = [t[0] for t in pd]
            Q = reg._coriolis[i]
            M = reg._inertial[i]
            for m in range(d):
                mu_b, dmu_b = pd[m][2], pd[m][3]  # (N, K_m, k)
                Hg = _contract(g, m, mus, True)  # (N, K_m)
                fb = np.einsum("nik,ni->nk", mu_b, Hg)
                blk = M[:, :, None] * fb[None]  # (3, N, k)
                for mp in range(d):
                    if mp == m:
                        gb = np.einsum("nik,ni->nk", dmu_b, Hg)
                        if linear:
                            Hc = _contract(Cj[m], m, mus, False)
                            gb = gb + np.einsum("nik,ni->nk", mu_b, Hc)
                    else:
                        facs = replace_factor(mus, mp, pd[mp][1])
                        H = _contract(g, m, facs, True)
                        if linear:
                            H = H + _contract(Cj[mp], m, mus, False)
                        gb = np.einsum("nik,ni->nk", mu_b, H)
                    blk += Q[:, :, mp, None] * gb[None]
                kk = mu_b.shape[2]
                out[:, :, col : col + kk] = blk
                col += kk
        return out.reshape(3 * N, -1)

    def dAT_r(self, r: np.ndarray) -> np.ndarray:
        """``(dA/db_k)^T r`` for every breakpoint k, shape ``(n_linear, n_breakpoints)``."""
        reg = self.regression
        N = reg.n_samples
        r = np.asarray(r, dtype=np.float64)
        if r.shape != (3 * N,):
            raise ValueError(f"r must have shape ({3 * N},); got {r.shape}")
        r3 = r.reshape(3, N)
        out = np.zeros((reg.n_linear, reg.n_breakpoints))
        col = 0
        for i, X, (_w, _w_x, w_b, w_xb) in self._rule_derivatives():
            N_, R, d, kk = w_xb.shape
            n_x = X.shape[1]
            if kk == 0:  # two memberships on every input: no breakpoints
                continue
            mr = np.einsum("in,in->n", reg._inertial[i], r3)  # (N,)
            qr = np.einsum("inm,in->nm", reg._coriolis[i], r3)  # (N, d)
            H = mr[:, None, None] * w_b
            for m in range(d):
                H += qr[:, m, None, None] * w_xb[:, :, m, :]
            Hf = H.reshape(N_, R * kk).T
            blk = (Hf @ X).reshape(R, kk, n_x).transpose(0, 2, 1).copy()  # (R, d+1, kk)
            if n_x > 1:  # local linear consequents: d(w_l x_m)/dx_m = w_l
                wq = (w_b.reshape(N_, R * kk).T @ qr).reshape(R, kk, d).transpose(0, 2, 1)
                blk[:, 1:, :] += wq
            out[reg.columns[i], col : col + kk] = blk.reshape(-1, kk)
            col += kk
        return out
