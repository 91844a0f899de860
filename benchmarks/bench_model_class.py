"""The floor of the fuzzy model class: torque errors of the best D(q) it can represent.

No torque data and no GA are involved. For each case of :mod:`problems.quadrotor.cases` and
each number of memberships K (uniform partitions), every unknown entry of the fuzzy inertia
matrix is fitted by least squares directly to the *true* entry J_ij(q) on a 60 x 60 grid of
the training data's (phi, theta) box (the normalisation box of the identification), with
first-order (linear) consequents as in Nemes (2016) or zero-order (constant) ones. The torques
of that model (its D(q) and dD/dq through the Euler-Lagrange equation, the same code as the
ground truth) are compared with the case's training and test torques, as the relative RMS
torque error. An identification of that structure cannot be expected to do much better on the
test window, however good its search and its data (it can do a little better: the torque fit
weighs D's gradient, this fit only D's values).

Run: ``python -m benchmarks.bench_model_class [--cases unequal-sines small-wide]
[--memberships 3 5 7 9]``.
"""

from __future__ import annotations

import argparse

import numpy as np

from problems.quadrotor.cases import CASES, get_case
from problems.quadrotor.fuzzy import (
    PAPER_ENTRIES,
    partition,
    replace_factor,
    rule_product,
    uniform_breakpoints,
)
from problems.quadrotor.physics import dataset_arrays, euler_lagrange_torques, inertia_matrix

GRID = 60


def _regressors(x: np.ndarray, inputs: tuple[int, ...], b: np.ndarray, linear: bool):
    """``F (N, P)`` with ``D_ij = F c`` and per input ``dF/dx_m (N, P)``, for consequents of
    order 1 (``linear``) or 0 on the uniform partition ``b`` of every input."""
    parts = [partition(x[:, m], b) for m in inputs]
    mus, dmus = [p[0] for p in parts], [p[1] for p in parts]
    w = rule_product(mus)
    n = x.shape[0]
    X = np.column_stack([np.ones(n), *(x[:, m] for m in inputs)]) if linear else np.ones((n, 1))
    F = (w[:, :, None] * X[:, None, :]).reshape(n, -1)
    grads = []
    for j in range(len(inputs)):
        dw = rule_product(replace_factor(mus, j, dmus[j]))
        G = dw[:, :, None] * X[:, None, :]
        if linear:
            G[:, :, j + 1] += w
        grads.append(G.reshape(n, -1))
    return F, grads


def floor(case_name: str, memberships: int, linear: bool) -> tuple[int, float, float]:
    """``(consequents, train %, test %)`` of the best representable model of a case."""
    case = get_case(case_name)
    train, test = case.datasets()
    _, q, *_ = dataset_arrays(train)
    lo, hi = q.min(axis=0), q.max(axis=0)
    g = np.linspace(0.0, 1.0, GRID)
    P, T = np.meshgrid(g, g)
    xg = np.column_stack([P.ravel(), T.ravel(), np.zeros(P.size)])
    J = inertia_matrix(lo + xg * (hi - lo), case.params)
    b = uniform_breakpoints(memberships)
    coefficients = []
    for e in PAPER_ENTRIES:
        r, s = e.index
        if not e.inputs:
            coefficients.append(np.array([J[0, r, s]]))
            continue
        F, _ = _regressors(xg, e.inputs, b, linear)
        coefficients.append(np.linalg.lstsq(F, J[:, r, s], rcond=None)[0])

    def error(df) -> float:
        _, qq, dq, ddq, tau = dataset_arrays(df)
        x = (qq - lo) / (hi - lo)
        D = np.zeros((len(qq), 3, 3))
        dD = np.zeros((len(qq), 3, 3, 3))
        for e, c in zip(PAPER_ENTRIES, coefficients, strict=True):
            r, s = e.index
            if not e.inputs:
                D[:, r, s] = D[:, s, r] = c[0]
                continue
            F, grads = _regressors(x, e.inputs, b, linear)
            D[:, r, s] = D[:, s, r] = F @ c
            for j, m in enumerate(e.inputs):
                dD[:, r, s, m] = dD[:, s, r, m] = grads[j] @ c / (hi[m] - lo[m])
        pred = euler_lagrange_torques(D, dD, dq, ddq)
        return float(np.linalg.norm(pred - tau) / np.linalg.norm(tau))

    n = sum(len(c) for c in coefficients)
    return n, 100 * error(train), 100 * error(test)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    exact = [n for n, c in CASES.items() if not c.log_form]
    ap.add_argument("--cases", nargs="+", default=exact, help="case names (default: all exact)")
    ap.add_argument("--memberships", type=int, nargs="+", default=[3, 5, 7, 9, 12])
    args = ap.parse_args(argv)
    try:
        for name in args.cases:
            get_case(name)
    except ValueError as exc:
        ap.error(f"--cases: {exc}")
    if any(k < 2 for k in args.memberships):
        ap.error(f"--memberships must be integers >= 2; got {args.memberships}")
    print("| case | consequents | K | parameters | train % | test % |")
    print("|---|---|---|---|---|---|")
    for name in args.cases:
        for linear in (True, False):
            for k in args.memberships:
                n, tr, te = floor(name, k, linear)
                kind = "linear" if linear else "constant"
                print(f"| {name} | {kind} | {k} | {n} | {tr:.3g} | {te:.3g} |", flush=True)


if __name__ == "__main__":
    main()
