"""Tests of the per-partition memberships and of the structure search (issue 15, item 1),
against brute force, the Euler-Lagrange torques of the identified model, and finite differences."""

import json

import numpy as np
import pytest
from jacobian_check import central_differences

from problems.quadrotor.fuzzy.fuzzy_model import FuzzyInertiaModel, ModelError
from problems.quadrotor.fuzzy.genes import split_groups, uniform_genes
from problems.quadrotor.fuzzy.partitions import breakpoints, uniform_breakpoints
from problems.quadrotor.fuzzy.regression import PAPER_ENTRIES, TorqueRegression
from problems.quadrotor.physics.data import dataset_arrays, simulate_dataset
from problems.quadrotor.physics.model import QuadrotorParams
from problems.quadrotor.problem import QuadrotorProblem
from problems.quadrotor.scoring.generalising import SplitData, evaluate_generalising
from problems.quadrotor.scoring.holdout import HoldoutSplit
from problems.quadrotor.scoring.structure import StructureSearch
from problems.quadrotor.solve.projection import Projection
from problems.quadrotor.solve.regularisation import Regulariser, penalty_matrix
from problems.quadrotor.solve.training import TrainingData

#: D13(theta), D22(phi), D23(phi), D23(theta), D33(phi), D33(theta)
MIXED = (2, 4, 3, 2, 4, 3)


def _consequents(structure):
    """Brute-force count: 1 per constant entry, K (1 + 1) per 1-D entry, K1 K2 (2 + 1) per 2-D."""
    k13, k22, k23a, k23b, k33a, k33b = structure
    return 1 + 1 + 2 * k13 + 2 * k22 + 3 * k23a * k23b + 3 * k33a * k33b


@pytest.fixture(scope="module")
def flight():
    df = simulate_dataset(
        "excitation", dt=0.05, duration=12.0, params=QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9)
    )
    return df, dataset_arrays(df)


def test_every_count_is_chosen_by_an_equal_share_of_gene_values():
    # brute force over every gene value: g chooses the j-th count when the j-th of n equal
    # shares of [0, 65536) holds g, i.e. j * 65536 <= g * n < (j + 1) * 65536
    for lo, hi in [(2, 7), (2, 2), (3, 5), (2, 9)]:
        search = StructureSearch(lo, hi)
        n = hi - lo + 1
        values = np.arange(65536)
        got = np.array(search.counts(values, values.size))
        expected = np.full(values.size, lo)
        for j in range(1, n):
            expected[values * n >= j * 65536] = lo + j
        assert np.array_equal(got, expected)
        assert got.min() == lo and got.max() == hi  # never outside the range
        shares = np.bincount(got - lo, minlength=n)
        assert shares.max() - shares.min() <= 1  # 65536 values over n counts
        for k in range(lo, hi + 1):
            assert search.counts(np.array([search.count_gene(k)]), 1) == (k,)


def test_decode_and_encode_round_trip():
    search = StructureSearch(2, 6)
    rng = np.random.default_rng(0)
    active = rng.integers(1, 65536, sum(k - 1 for k in MIXED))
    genes = search.chromosome((2, 4, 3, 2, 4, 3), active)
    assert genes.shape == (6 * 6,)
    structure, got = search.decode(genes, 6)
    assert structure == (2, 4, 3, 2, 4, 3)
    assert np.array_equal(got, active)
    # writing other active genes back leaves the count genes and the inactive slots alone
    other = rng.integers(1, 65536, active.size)
    back = search.encode(genes, structure, other)
    assert np.array_equal(back[:6], genes[:6])
    assert np.array_equal(search.decode(back, 6)[1], other)
    inactive = np.ones(back.size, bool)
    inactive[:6] = False
    pos = 6
    for k in structure:
        inactive[pos : pos + k - 1] = False
        pos += search.max_memberships - 1
    assert np.array_equal(back[inactive], genes[inactive])


@pytest.mark.parametrize("text", ["7-2", "1-5", "x", "3"])
def test_bad_structure_ranges_are_refused(text):
    with pytest.raises(ValueError, match="memberships"):
        StructureSearch.parse(text)


def test_mixed_structure_matrix_predicts_the_models_euler_lagrange_torques(flight):
    """``A(b) c`` of a mixed structure equals the torque of the model with those consequents,
    computed by the same Euler-Lagrange code as the ground truth (an independent path)."""
    _, (t, q, dq, ddq, tau) = flight
    reg = TorqueRegression(q, dq, ddq, memberships=MIXED)
    assert reg.n_linear == _consequents(MIXED)
    assert reg.structure == MIXED and reg.memberships == MIXED
    rng = np.random.default_rng(3)
    bs = [np.sort(rng.uniform(0, 1, k - 2)) for k in MIXED]
    c = rng.normal(size=reg.n_linear)
    model = FuzzyInertiaModel(PAPER_ENTRIES, MIXED, reg.ranges, bs, c)
    pred = model.torque(q, dq, ddq)
    np.testing.assert_allclose(reg.matrix(bs) @ c, pred.T.reshape(-1), rtol=1e-10, atol=1e-10)
    # with_structure gives the same matrix as a regression built with that structure
    other = TorqueRegression(q, dq, ddq, memberships=5).with_structure(MIXED)
    np.testing.assert_array_equal(other.matrix(bs), reg.matrix(bs))


def test_mixed_lattice_penalty_counts_neighbour_pairs_and_vanishes_on_equal_local_models():
    L = penalty_matrix("smooth", PAPER_ENTRIES, MIXED)
    assert L.shape[1] == _consequents(MIXED)
    k13, k22, a, b, c, d = MIXED
    # neighbour pairs: K - 1 on a line, (K1 - 1) K2 + K1 (K2 - 1) on a grid; (d + 1) rows each
    pairs = 2 * (k13 - 1) + 2 * (k22 - 1) + 3 * ((a - 1) * b + a * (b - 1))
    pairs += 3 * ((c - 1) * d + c * (d - 1))
    assert L.shape[0] == pairs
    # every rule of an entry with the same local linear model: no roughness
    parts = [np.array([0.3]), np.array([-0.1])]
    parts += [np.tile([0.2, -0.4], k13), np.tile([0.5, 0.1], k22)]
    parts += [np.tile([0.1, 0.2, 0.3], a * b), np.tile([0.7, -0.2, 0.05], c * d)]
    assert np.abs(L @ np.concatenate(parts)).max() < 1e-12
    bumped = np.concatenate(parts)
    bumped[5] += 1.0
    assert np.abs(L @ bumped).max() > 0.1


def test_refinement_jacobian_of_a_mixed_structure_matches_finite_differences(flight):
    _, (t, q, dq, ddq, tau) = flight
    data = TrainingData(q, dq, ddq, tau, memberships=MIXED)
    rng = np.random.default_rng(1)
    x = rng.uniform(0.2, 1.0, data.n_genes)
    proj = Projection(data, "golub-pereyra", rotate=False)
    J = proj.jac(x)
    fd = central_differences(proj.fun, x)
    np.testing.assert_allclose(J, fd, atol=1e-6 * np.abs(fd).max())
    # a two-membership partition has one gene with no effect (b depends on ratios only)
    assert np.abs(J[:, 0]).max() == 0.0


def test_model_json_records_the_structure_and_load_checks_it(flight, tmp_path):
    _, (t, q, dq, ddq, tau) = flight
    reg = TorqueRegression(q, dq, ddq, memberships=MIXED)
    bs = [uniform_breakpoints(k) for k in MIXED]
    model = FuzzyInertiaModel(PAPER_ENTRIES, MIXED, reg.ranges, bs, np.linspace(0, 1, reg.n_linear))
    path = model.save(tmp_path / "m.json")
    doc = json.loads(path.read_text())
    assert doc["structure"]["memberships"] == list(MIXED)
    back = FuzzyInertiaModel.load(path)
    assert back.structure == MIXED
    assert back.structure_summary()["D23"] == {
        "inputs": ["phi", "theta"],
        "memberships": [3, 2],
        "n_linear": 18,
    }
    np.testing.assert_array_equal(back.torque(q, dq, ddq), model.torque(q, dq, ddq))
    bad = json.loads(path.read_text())
    bad["structure"]["memberships"] = [2, 4, 3]
    (tmp_path / "bad.json").write_text(json.dumps(bad))
    with pytest.raises(ModelError, match=r"structure\.memberships.*one count per partition"):
        FuzzyInertiaModel.load(tmp_path / "bad.json")
    bad["structure"]["memberships"] = [2, 4, 3, 2, 5, 3]
    (tmp_path / "bad.json").write_text(json.dumps(bad))
    with pytest.raises(ModelError, match=r"breakpoints\[4\].*3 values"):
        FuzzyInertiaModel.load(tmp_path / "bad.json")


def test_structure_search_problem_scores_the_decoded_structure(flight):
    df, (t, q, dq, ddq, tau) = flight
    search = StructureSearch(2, 4)
    problem = QuadrotorProblem.generalising(df, structure=search, max_nfev=2)
    assert problem.objective_names[-1] == "n_linear"
    assert problem.layout.n_genes == 6 * 4
    structure = (2, 4, 3, 2, 4, 3)
    rng = np.random.default_rng(5)
    active = rng.integers(1, 65536, sum(k - 1 for k in structure))
    genes = search.chromosome(structure, active)
    result = problem.evaluate(genes[None])
    assert result.objectives[0, 3] == _consequents(structure)
    # the error objectives are those of the fixed-structure evaluation of the active genes
    fixed = SplitData(t, q, dq, ddq, tau, HoldoutSplit(), Regulariser("smooth"), structure)
    ev = evaluate_generalising(active, fixed, max_nfev=2)
    np.testing.assert_allclose(result.objectives[0, :3], ev.objectives, rtol=1e-12)
    # refined genes come back in the search layout: counts kept, active slots refined
    assert np.array_equal(result.genes[0, :6], genes[:6])
    assert np.array_equal(search.decode(result.genes[0], 6)[1], ev.genes)
    # the partitions of the refined genes are those the evaluation reports
    groups = split_groups(ev.genes, [k - 1 for k in structure])
    for b, g in zip(ev.breakpoints, groups, strict=True):
        np.testing.assert_allclose(b, breakpoints(g))


def test_structure_search_needs_the_generalising_scoring(flight):
    df, _ = flight
    with pytest.raises(ValueError, match="generalising scoring"):
        QuadrotorProblem.from_dataset(df, structure=StructureSearch())


def test_a_structure_with_more_consequents_than_equations_is_degenerate_not_an_error():
    df = simulate_dataset(
        "excitation", dt=0.1, duration=6.0, params=QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9)
    )
    search = StructureSearch(2, 9)
    problem = QuadrotorProblem.generalising(df, structure=search, refine=False)
    genes = search.chromosome((9,) * 6)  # 2 + 36 + 486: more than 3 x 61 equations
    result = problem.evaluate(genes[None])
    assert "linear parameters" in result.reasons[0]
    assert result.objectives[0, 0] >= 1e29
    small = search.chromosome((2,) * 6, uniform_genes(6, 2))
    assert problem.evaluate(small[None]).reasons == [""]
