"""The Ray backend on the session's local Ray: bit-identical to serial, faults isolated or retried."""

from __future__ import annotations

import os

import numpy as np
import pytest
from toy_problems import (
    ThreadProbeProblem,
    ToyProblem,
    assert_identical,
    serial_result,
    toy_genes,
    toy_reference,
)

from evo.backends import make_backend
from evo.backends.base import EvaluationError
from evo.backends.ray import RayBackend


class PickleCountingProblem(ToyProblem):
    """Counts its picklings in this process; logs each unpickling (pid) to ``log_path``."""

    pickled = 0

    def __init__(self, log_path: str):
        super().__init__()
        self.log_path = log_path

    def __getstate__(self):
        type(self).pickled += 1
        return self.__dict__.copy()

    def __setstate__(self, state):
        self.__dict__.update(state)
        with open(self.log_path, "a") as f:
            f.write(f"{os.getpid()}\n")


@pytest.mark.parametrize(("workers", "n"), [(1, 5), (2, 1), (2, 3), (2, 37), (3, 20)])
def test_bit_identical_to_serial(ray_session, workers, n):
    genes = toy_genes(n, seed=n)
    with RayBackend(workers=workers) as backend:
        backend.start(ToyProblem())
        result = backend.evaluate(genes)
    assert_identical(result, serial_result(ToyProblem(), genes))
    objectives, refined = toy_reference(genes)
    np.testing.assert_allclose(result.objectives, objectives, rtol=1e-12, atol=0)
    np.testing.assert_array_equal(result.genes, refined)


def test_reuses_and_keeps_an_existing_ray(ray_session):
    backend = make_backend("ray", workers=2, batches_per_worker=3)
    backend.start(ToyProblem())
    backend.evaluate(toy_genes(4))
    backend.close()
    assert ray_session.is_initialized()  # not shut down: the fixture started it


def test_problem_put_once_and_deserialised_once_per_worker(ray_session, tmp_path):
    log = tmp_path / "unpickled.txt"
    PickleCountingProblem.pickled = 0
    with RayBackend(workers=2, batches_per_worker=4) as backend:
        backend.start(PickleCountingProblem(str(log)))
        for seed in range(3):
            genes = toy_genes(24, seed=seed)
            assert_identical(backend.evaluate(genes), serial_result(ToyProblem(), genes))
    assert PickleCountingProblem.pickled == 1  # one ray.put for 3 x 8 tasks
    pids = log.read_text().split()
    assert 1 <= len(pids) == len(set(pids))  # no worker deserialised it twice


def test_raising_evaluation_recorded_as_failed_with_its_genome(ray_session):
    genes = toy_genes(12, seed=3)
    bad = int(genes[7, 0])
    problem = ToyProblem(raise_on_first_gene=bad)
    with RayBackend(workers=2) as backend:
        backend.start(problem)
        result = backend.evaluate(genes)
    assert_identical(result, serial_result(problem, genes))
    is_bad = genes[:, 0] == bad
    np.testing.assert_array_equal(result.failed, is_bad)
    assert np.isnan(result.objectives[is_bad]).all()
    reference, _ = toy_reference(genes[~is_bad])
    np.testing.assert_allclose(result.objectives[~is_bad], reference, rtol=1e-12)
    assert "ValueError" in result.reasons[7] and str(genes[7].tolist()) in result.reasons[7]


def test_fail_fast_raises_evaluation_error(ray_session):
    genes = toy_genes(8, seed=4)
    with RayBackend(workers=2, fail_fast=True) as backend:
        backend.start(ToyProblem(raise_on_first_gene=int(genes[2, 0])))
        with pytest.raises(EvaluationError, match="ValueError"):
            backend.evaluate(genes)


def test_worker_killed_mid_task_is_retried_and_result_unchanged(ray_session, tmp_path):
    genes = toy_genes(16, seed=5)
    marker = tmp_path / "kill-once"
    marker.touch()
    with RayBackend(workers=2, max_retries=2) as backend:
        backend.start(ToyProblem(kill_marker=str(marker)))
        result = backend.evaluate(genes)
    assert not marker.exists()  # a worker did end itself
    assert_identical(result, serial_result(ToyProblem(), genes))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"workers": 0}, "'workers' parameter of the ray backend must be an integer >= 1; got 0"),
        ({"batches_per_worker": 0}, "'batches_per_worker'.*>= 1; got 0"),
        ({"max_retries": -2}, "'max_retries'.*>= 0; got -2"),
        ({"address": ""}, "'address'.*'ray://host:port'; got ''"),
    ],
)
def test_bad_arguments_name_the_parameter(kwargs, match):
    with pytest.raises(ValueError, match=match):
        RayBackend(**kwargs)


def test_evaluate_before_start():
    with pytest.raises(RuntimeError, match="before start"):
        RayBackend().evaluate(toy_genes(2))


@pytest.mark.parametrize(
    "changes",
    [
        {},
        # the new pieces: diversity, SBX / polynomial operators on genes, elitist survival
        {
            "ranker": "slice",
            "diversity": "crowding",
            "crossover": "sbx",
            "mutation": "polynomial",
            "mutation_params": {},
            "reinsertion": "elitist",
            "insertion_rate": 1.0,
        },
        {
            "ranker": "block",
            "diversity": "hv-contribution",
            "selection": "tournament",
            "selection_pressure": 2.0,
            "reinsertion": "elitist",
        },
    ],
    ids=["nemes2016", "nsga2-pieces", "hv-contribution"],
)
def test_ga_run_on_ray_identical_to_serial_with_one_and_two_workers(ray_session, changes):
    import evo

    config = evo.preset("nemes2016").replace(islands=2, island_size=8, **changes)
    term = evo.Termination(generations=4)
    ref = evo.run(problem=ToyProblem(), config=config, termination=term, seed=3)
    for workers in (1, 2):
        with RayBackend(workers=workers) as backend:
            run = evo.run(
                problem=ToyProblem(), config=config, termination=term, seed=3, backend=backend
            )
        assert run.population_digest() == ref.population_digest()
        np.testing.assert_array_equal(run.objectives, ref.objectives)
        np.testing.assert_array_equal(run.genes, ref.genes)
        assert (run.evaluations, run.cache_hits) == (ref.evaluations, ref.cache_hits)


def test_quadrotor_genomes_bit_identical_to_serial(ray_session):
    from problems.quadrotor.problem import QuadrotorProblem

    problem = QuadrotorProblem.paper(max_nfev=2)  # refinement on: refined genes come back
    genes = np.random.default_rng(8).integers(0, 65536, size=(5, problem.layout.n_genes))
    expected = serial_result(problem, genes)
    assert (expected.genes != genes).any()  # the refinement moved some genes
    with RayBackend(workers=2) as backend:
        backend.start(problem)
        assert_identical(backend.evaluate(genes), expected)


def test_without_retries_a_dead_worker_is_an_error(ray_session, tmp_path):
    marker = tmp_path / "kill-once"
    marker.touch()
    with RayBackend(workers=1, max_retries=0) as backend:
        backend.start(ToyProblem(kill_marker=str(marker)))
        with pytest.raises(ray_session.exceptions.WorkerCrashedError):
            backend.evaluate(toy_genes(4))


def test_blas_pinned_to_one_thread_in_ray_workers(ray_session):
    with RayBackend(workers=2) as backend:
        backend.start(ThreadProbeProblem())
        reasons = backend.evaluate(np.zeros((4, 2), dtype=np.int64)).reasons
    assert all(r and set(r.split(",")) == {"1"} for r in reasons), reasons


def test_missing_ray_gives_an_install_hint(monkeypatch):
    import sys

    from evo.backends.ray import import_ray

    monkeypatch.setitem(sys.modules, "ray", None)  # what an environment without Ray looks like
    with pytest.raises(ImportError, match=r'pip install "ray\[default\]'):
        import_ray()


def test_ray_is_imported_only_when_a_ray_backend_starts():
    import subprocess
    import sys

    code = (
        "import sys; from evo.backends import make_backend; "
        "make_backend('ray', workers=2); print('ray' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
