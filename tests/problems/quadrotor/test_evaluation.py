"""Chromosome evaluation (steps 1-7): objectives, degenerate genes, refinement, write-back."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from problems.quadrotor.fuzzy.genes import GENE_MAX, decode_genes, uniform_genes
from problems.quadrotor.fuzzy.partitions import breakpoints
from problems.quadrotor.fuzzy.regression import unstack_torques
from problems.quadrotor.scoring.evaluation import WORST_OBJECTIVES, evaluate_chromosome
from problems.quadrotor.solve.training import TrainingData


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


def test_evaluation_is_exact_when_truth_is_in_the_model_class(sum_of_sines):
    q, dq, ddq, _ = sum_of_sines(n=120, seed=9)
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


def _lstsq_objectives(data, genes):
    """mse, max |error| and log10 cond of the minimum-norm fit at ``genes``, by numpy alone."""
    A = data.regression.matrix(decode_genes_breakpoints(genes))
    c = np.linalg.lstsq(A, data.y, rcond=None)[0]
    r = data.y - A @ c
    s = np.linalg.svd(A, compute_uv=False)
    cond = np.log10(s[0] / s[-1]) if s[-1] > 0 else np.inf
    return np.array([np.mean(r * r), np.max(np.abs(r)), cond]), c


def decode_genes_breakpoints(genes):
    return [breakpoints(a) for a in decode_genes(np.asarray(genes))]


def test_objectives_and_refined_genes_of_fixed_chromosomes_match_numpy_lstsq(excited, paper_data):
    """On a fixed set of chromosomes, start and refined objectives are numpy's lstsq at the start
    and at the returned genes; the refinement never makes the fit worse."""
    rng = np.random.default_rng(12)
    fixed = [uniform_genes(), *rng.integers(1, GENE_MAX + 1, (3, 24))]
    for data in (excited, paper_data):
        for genes in fixed:
            ev = evaluate_chromosome(genes, data)
            start, _ = _lstsq_objectives(data, genes)
            ref, c = _lstsq_objectives(data, ev.genes)
            scale = np.abs(data.y).max()
            np.testing.assert_allclose(ev.start_objectives[0], start[0], rtol=1e-6, atol=1e-20)
            np.testing.assert_allclose(ev.start_objectives[1], start[1], rtol=1e-6, atol=1e-12)
            # On a singular A (the paper's: condition numbers 1e17 to 1e21) two factorisations
            # (this QR + SVD, LAPACK's gelsd in numpy) give minimum-norm fits whose largest
            # residual differs by rounding amplified along near-null directions: up to 2.6e-6
            # relative, measured across OpenBLAS kernels (Haswell, SkylakeX, Sandybridge).
            rtol_max = 1e-6 if ref[2] < 12 else 2e-5
            np.testing.assert_allclose(ev.objectives[0], ref[0], rtol=1e-6, atol=1e-12 * scale)
            np.testing.assert_allclose(ev.objectives[1], ref[1], rtol=rtol_max, atol=1e-12 * scale)
            assert ev.objectives[0] <= ev.start_objectives[0]
            if ref[2] < 12:  # a well-determined condition number (the paper's A is singular)
                assert ev.objectives[2] == pytest.approx(ref[2], abs=1e-6)
                np.testing.assert_allclose(ev.c, c, rtol=1e-6, atol=1e-9 * np.abs(c).max())
            else:
                assert ev.objectives[2] > 12


def test_blocked_qr_gives_the_same_evaluation_off_the_rounding_floor(sum_of_sines):
    """The compact-WY QR is the same factorisation with other rounding: on noisy data (fits far
    from the rounding floor) the refinement takes the same path."""
    q, dq, ddq, tau = sum_of_sines(n=150, seed=3)
    noisy = tau + np.random.default_rng(0).normal(0, 0.01 * np.abs(tau).max(), tau.shape)
    data = TrainingData(q, dq, ddq, noisy)
    rng = np.random.default_rng(5)
    for genes in rng.integers(1, GENE_MAX + 1, (4, 24)):
        ref = evaluate_chromosome(genes, data)
        fast = evaluate_chromosome(genes, data, blocked_qr=True)
        np.testing.assert_array_equal(fast.genes, ref.genes)
        np.testing.assert_allclose(fast.objectives[:2], ref.objectives[:2], rtol=1e-7)
        if ref.objectives[2] < 12:
            assert fast.objectives[2] == pytest.approx(ref.objectives[2], abs=1e-6)
        else:  # a numerically singular A: its smallest singular value is rounding
            assert fast.objectives[2] > 12
        # the fitted torques agree (ill-determined consequents may differ at their rounding)
        A = data.regression.matrix(fast.breakpoints)
        np.testing.assert_allclose(A @ fast.c, A @ ref.c, atol=1e-7 * np.abs(data.y).max())
