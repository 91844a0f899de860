"""Chromosome evaluation: decoding, SVD least squares, VP refinement, the identified model."""

import json

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from threadpoolctl import threadpool_limits

from problems.quadrotor.data import dataset_arrays, simulate_dataset
from problems.quadrotor.fuzzy import breakpoints, breakpoints_jacobian
from problems.quadrotor.identify import (
    GENE_MAX,
    WORST_OBJECTIVES,
    FuzzyInertiaModel,
    TrainingData,
    _Projection,
    decode_genes,
    encode_groups,
    evaluate_chromosome,
    fit_model,
    load_model,
    projected_jacobian,
    solve_linear,
    uniform_genes,
)
from problems.quadrotor.model import QuadrotorParams, inertia_matrix, inverse_dynamics
from problems.quadrotor.regression import stack_torques, unstack_torques


@pytest.fixture(autouse=True)
def _one_blas_thread():
    """Single-threaded BLAS, as in the evaluation backends (and faster on a shared machine)."""
    with threadpool_limits(1):
        yield


PAPER_GENES = np.array([
    61029, 8550, 10175, 18348, 6668, 22470, 11993, 57404, 608, 18024, 25310, 39946,
    26698, 53573, 39807, 47476, 1909, 46, 52007, 47288, 3712, 920, 50956, 5174,
])  # fmt: skip
PAPER_B = [
    [0.6221, 0.7093, 0.8130],
    [0.0677, 0.2957, 0.4174],
    [0.0072, 0.2221, 0.5238],
    [0.1593, 0.4791, 0.7167],
    [0.0189, 0.0193, 0.5330],
    [0.0611, 0.0762, 0.9148],
]
UNEQUAL = QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9)


def _excited_data(n=150, seed=0, params=UNEQUAL):
    """Smooth sum-of-sines attitude over +-0.5 rad with exact torques (well conditioned)."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 6, n)
    amp = rng.uniform(0.15, 0.3, (3, 2))
    w = 2 * np.pi * rng.uniform(0.2, 0.8, (3, 2))
    ph = rng.uniform(0, 2 * np.pi, (3, 2))
    arg = w[None] * t[:, None, None] + ph[None]
    q = (amp * np.sin(arg)).sum(-1)
    dq = (amp * w * np.cos(arg)).sum(-1)
    ddq = (-amp * w**2 * np.sin(arg)).sum(-1)
    return q, dq, ddq, inverse_dynamics(q, dq, ddq, params)


@pytest.fixture(scope="module")
def excited():
    return TrainingData(*_excited_data(), source="test:excited")


@pytest.fixture(scope="module")
def paper_data():
    return TrainingData.from_dataset(simulate_dataset("paper", dt=0.01), source="paper dt=0.01")


def test_decode_paper_chromosome_gives_paper_breakpoints():
    groups = decode_genes(PAPER_GENES)
    assert len(groups) == 6
    for a, expected in zip(groups, PAPER_B, strict=True):
        np.testing.assert_allclose(breakpoints(a), expected, atol=5e-5)


@pytest.mark.parametrize(
    ("genes", "word"),
    [
        (np.full(24, 65536), r"\[0, 65535\]"),
        (np.full(24, -1), r"\[0, 65535\]"),
        (np.full(23, 5), "multiple of K - 1"),
        (np.full(24, 0.5), "integers"),
        (np.ones((2, 24), dtype=int), "shape"),
    ],
)
def test_decode_rejects_bad_genes(genes, word):
    with pytest.raises(ValueError, match=word):
        decode_genes(genes)


def test_encode_round_trip_keeps_breakpoints():
    rng = np.random.default_rng(0)
    groups = [rng.uniform(0.01, 3.0, 4) for _ in range(6)]
    genes = encode_groups(groups)
    assert genes.dtype == np.int64 and genes.max() == GENE_MAX and genes.min() >= 0
    for a, back in zip(groups, decode_genes(genes), strict=True):
        np.testing.assert_allclose(breakpoints(back), breakpoints(a), atol=2e-5)


def test_solve_linear_is_minimum_norm_on_rank_deficient_matrix():
    rng = np.random.default_rng(1)
    A = rng.normal(size=(40, 6)) @ np.diag([1, 1, 1, 1, 0, 0]) @ rng.normal(size=(6, 6))
    y = rng.normal(size=40)
    sol = solve_linear(A, y)
    np.testing.assert_allclose(sol.c, np.linalg.pinv(A) @ y, atol=1e-10)
    assert sol.rank == 4
    assert sol.log10_cond > 12
    np.testing.assert_allclose(sol.residual, y - A @ np.linalg.pinv(A) @ y, atol=1e-10)
    U = sol.range_basis()
    np.testing.assert_allclose(U.T @ U, np.eye(4), atol=1e-12)
    np.testing.assert_allclose(U @ (U.T @ A), A, atol=1e-10)
    full = rng.normal(size=(30, 5))
    sol = solve_linear(full, y[:30])
    np.testing.assert_allclose(sol.s, np.linalg.svd(full, compute_uv=False), rtol=1e-12)
    s = np.linalg.svd(full, compute_uv=False)
    assert sol.log10_cond == pytest.approx(np.log10(s[0] / s[-1]))
    with pytest.raises(ValueError, match="rows"):
        solve_linear(full.T, y[:5])


def test_fast_solution_has_the_exact_residual_and_kaufman_jacobian(paper_data):
    reg, y = paper_data.regression, paper_data.y
    bs = [np.array([0.2, 0.5, 0.7])] * 6
    exact = solve_linear(reg.matrix(bs), y)
    fast = solve_linear(reg.matrix(bs), y, exact=False, overwrite_a=True)
    assert exact.rank == fast.rank < reg.n_linear  # equal inertias: rank-deficient A
    np.testing.assert_allclose(fast.residual, exact.residual, atol=1e-9 * np.abs(y).max())
    der = reg.derivatives(bs)
    Jf = projected_jacobian(der.dA_c(fast.c), der.dAT_r(fast.residual), fast, "kaufman")
    Je = projected_jacobian(der.dA_c(exact.c), der.dAT_r(exact.residual), exact, "kaufman")
    # a basic and the minimum-norm solution differ by a null vector z of A, and
    # (I - P) dA z = 0: the Kaufman Jacobians agree
    np.testing.assert_allclose(Jf, Je, atol=1e-6 * np.abs(Je).max())
    assert np.linalg.norm(fast.c) > np.linalg.norm(exact.c)
    with pytest.raises(ValueError, match="exact"):
        projected_jacobian(der.dA_c(fast.c), der.dAT_r(fast.residual), fast)


def test_vp_jacobian_matches_finite_differences(excited):
    reg, y = excited.regression, excited.y
    rng = np.random.default_rng(2)
    bs = [np.sort(rng.uniform(0.1, 0.9, 3)) for _ in range(6)]
    sol = solve_linear(reg.matrix(bs), y)
    der = reg.derivatives(bs)
    J = projected_jacobian(der.dA_c(sol.c), der.dAT_r(sol.residual), sol)
    JK = projected_jacobian(der.dA_c(sol.c), der.dAT_r(sol.residual), sol, "kaufman")
    flat = np.concatenate(bs)
    h = 1e-6
    fd = np.empty_like(J)
    for k in range(flat.size):
        e = np.zeros(flat.size)
        e[k] = h
        rp = solve_linear(reg.matrix(list((flat + e).reshape(6, 3))), y).residual
        rm = solve_linear(reg.matrix(list((flat - e).reshape(6, 3))), y).residual
        fd[:, k] = (rp - rm) / (2 * h)
    scale = np.abs(fd).max()
    # (the FD has O(h) errors where a perturbed breakpoint moves an interval midpoint past
    # a sample: the second derivative of the z-function jumps there)
    np.testing.assert_allclose(J, fd, atol=1e-4 * scale)
    # Kaufman drops the second term: a different (approximate) Jacobian
    assert np.abs(JK - fd).max() > 1e-2 * scale


def test_refinement_jacobian_in_a_matches_finite_differences(excited):
    rng = np.random.default_rng(3)
    x = rng.uniform(0.2, 1.0, 24)
    proj = _Projection(excited, 6, 4, None, "golub-pereyra", rotate=False)
    J = proj.jac(x)
    h = 1e-6
    fd = np.column_stack(
        [(proj.fun(x + h * e) - proj.fun(x - h * e)) / (2 * h) for e in np.eye(24)]
    )
    # the rotated residual and Jacobian (what the refinement uses) are the same linear model
    for method in ("golub-pereyra", "kaufman"):
        rot = _Projection(excited, 6, 4, None, method, rotate=True)
        plain = _Projection(excited, 6, 4, None, method, rotate=False)
        Jr, rr, Jp, rp = rot.jac(x), rot.fun(x), plain.jac(x), plain.fun(x)
        np.testing.assert_allclose(rr @ rr, rp @ rp, rtol=1e-10)
        np.testing.assert_allclose(
            Jr.T @ Jr, Jp.T @ Jp, rtol=1e-8, atol=1e-10 * np.abs(Jp).max() ** 2
        )
        np.testing.assert_allclose(Jr.T @ rr, Jp.T @ rp, atol=1e-8 * np.abs(Jp.T @ rp).max())
    np.testing.assert_allclose(J, fd, atol=1e-4 * np.abs(fd).max())  # O(h) FD kinks, as above
    # chain rule block: b depends on ratios only, so each group's own a is a null direction
    for g in range(6):
        d = np.zeros(24)
        d[4 * g : 4 * g + 4] = x[4 * g : 4 * g + 4]
        np.testing.assert_allclose(J @ d, 0.0, atol=1e-8 * np.abs(J).max())
    np.testing.assert_allclose(breakpoints_jacobian(x[:4]) @ x[:4], 0.0, atol=1e-12)


def test_degenerate_chromosomes_get_finite_worst_objectives(excited):
    genes = uniform_genes()
    genes[4:8] = 0
    ev = evaluate_chromosome(genes, excited)
    np.testing.assert_array_equal(ev.objectives, WORST_OBJECTIVES)
    assert "D22(phi)" in ev.reason and "all-zero" in ev.reason
    np.testing.assert_array_equal(ev.genes, genes)
    # collapsed (but valid) partitions: many memberships empty, A singular; still finite
    collapsed = np.tile([0, 0, 0, 7], 6)
    ev = evaluate_chromosome(collapsed, excited)
    assert np.all(np.isfinite(ev.objectives)) and ev.reason == ""
    assert ev.objectives[2] > 10  # log10 condition number of a singular A


@settings(
    max_examples=20, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    st.lists(
        st.one_of(st.integers(0, GENE_MAX), st.sampled_from([0, 1, GENE_MAX])),
        min_size=24,
        max_size=24,
    )
)
def test_any_genes_give_finite_objectives_and_never_raise(excited, genes):
    ev = evaluate_chromosome(np.array(genes), excited, max_nfev=2)
    assert np.all(np.isfinite(ev.objectives))
    assert ev.objectives[0] <= ev.start_objectives[0]
    assert ev.genes.shape == (24,) and 0 <= ev.genes.min() and ev.genes.max() <= GENE_MAX
    assert bool(ev.reason) == any(not any(genes[4 * g : 4 * g + 4]) for g in range(6))


def test_refinement_is_never_worse_and_write_back_is_consistent(excited):
    rng = np.random.default_rng(4)
    for genes in [uniform_genes(), rng.integers(0, GENE_MAX + 1, 24)]:
        ev = evaluate_chromosome(genes, excited, max_nfev=6)
        assert ev.objectives[0] <= ev.start_objectives[0]
        assert ev.genes.dtype == np.int64
        assert ev.genes.min() >= 0 and ev.genes.max() <= GENE_MAX
        # the reported objectives are those of the returned genes (no hidden continuous state)
        again = evaluate_chromosome(ev.genes, excited, refine=False)
        np.testing.assert_array_equal(again.objectives, ev.objectives)
        # deterministic
        twice = evaluate_chromosome(genes, excited, max_nfev=6)
        np.testing.assert_array_equal(twice.objectives, ev.objectives)
        np.testing.assert_array_equal(twice.genes, ev.genes)
    assert ev.refined and ev.objectives[0] < 0.9 * ev.start_objectives[0]


def test_evaluation_is_exact_when_truth_is_in_the_model_class():
    q, dq, ddq, _ = _excited_data(n=120, seed=9)
    rng = np.random.default_rng(10)
    genes = rng.integers(1, GENE_MAX + 1, 24)
    reg = TrainingData(q, dq, ddq, np.zeros_like(q)).regression
    bs = [breakpoints(a) for a in decode_genes(genes)]
    tau = unstack_torques(reg.matrix(bs) @ rng.normal(size=reg.n_linear))
    data = TrainingData(q, dq, ddq, tau)
    ev = evaluate_chromosome(genes, data)
    assert ev.objectives[0] <= 1e-20 * np.mean(tau**2)  # 1e-10 relative in RMS
    np.testing.assert_array_equal(ev.genes, genes)  # nothing to improve: start returned


def test_paper_data_reaches_paper_accuracy(paper_data):
    ev = evaluate_chromosome(uniform_genes(), paper_data, refine=False)
    assert ev.objectives[0] <= 5e-7 and ev.objectives[1] <= 0.005
    ev = evaluate_chromosome(uniform_genes(), paper_data, max_nfev=5)
    assert ev.objectives[0] <= 5e-7 and ev.objectives[1] <= 0.005
    assert ev.objectives[0] < ev.start_objectives[0]


def test_evaluate_rejects_bad_options(excited):
    with pytest.raises(ValueError, match="jacobian"):
        evaluate_chromosome(uniform_genes(), excited, jacobian="exact")
    with pytest.raises(ValueError, match="max_nfev"):
        evaluate_chromosome(uniform_genes(), excited, max_nfev=0)
    with pytest.raises(ValueError, match="24 entries"):
        evaluate_chromosome(uniform_genes()[:20], excited)


def test_fitted_model_torques_inertia_and_json_round_trip(excited, tmp_path):
    q, dq, ddq, tau = _excited_data()
    model = fit_model(uniform_genes(), excited, max_nfev=4, provenance={"seed": 7})
    ev = evaluate_chromosome(uniform_genes(), excited, max_nfev=4)
    # the model's own inverse dynamics (analytic TSK gradients, Christoffel formula) equals the
    # regression's prediction A c
    pred = model.torque(q, dq, ddq)
    np.testing.assert_allclose(stack_torques(tau - pred), _residual(excited, ev), atol=1e-9)
    assert np.sqrt(np.mean((pred - tau) ** 2)) < 1e-2 * np.abs(tau).max()
    D = model.inertia_matrix(q)
    np.testing.assert_array_equal(D, D.transpose(0, 2, 1))
    # each entry against the truth (identified up to the data's excitation: a loose check)
    truth = inertia_matrix(q, UNEQUAL)
    assert abs(model.entry("D11", q)[0] - truth[0, 0, 0]) < 0.05
    np.testing.assert_allclose(model.entry("D13", q), truth[:, 0, 2], atol=0.05)
    values = model.entry_values(q)
    assert list(values) == ["D11", "D12", "D13", "D22", "D23", "D33"]
    for name, (r, s) in [("D13", (0, 2)), ("D23", (1, 2)), ("D33", (2, 2))]:
        np.testing.assert_array_equal(values[name], D[:, r, s])
    path = model.save(tmp_path / "model.json")
    loaded = load_model(path)
    np.testing.assert_array_equal(loaded.torque(q, dq, ddq), pred)
    assert loaded.provenance["seed"] == 7
    assert loaded.provenance["data_source"] == "test:excited"
    assert loaded.provenance["objectives"]["mse"] == pytest.approx(ev.objectives[0])
    assert json.loads(path.read_text())["structure"]["memberships"] == 5


def _residual(data, ev):
    return data.y - data.regression.matrix(ev.breakpoints) @ ev.c


def test_model_errors(tmp_path, excited):
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "something else"}')
    with pytest.raises(ValueError, match="format"):
        load_model(bad)
    model = fit_model(uniform_genes(), excited, refine=False)
    d = model.to_dict()
    del d["consequents"]
    with pytest.raises(ValueError, match="consequents"):
        FuzzyInertiaModel.from_dict(d)
    with pytest.raises(ValueError, match="unknown entry"):
        model.entry("D99", np.zeros((1, 3)))
    genes = uniform_genes()
    genes[:4] = 0
    with pytest.raises(ValueError, match="degenerate"):
        fit_model(genes, excited)


def test_paper_dataset_columns_round_trip():
    _, q, dq, ddq, tau = dataset_arrays(simulate_dataset("paper", dt=0.05))
    data = TrainingData(q, dq, ddq, tau)
    assert data.n_genes == 24 and data.regression.n_linear == 172
