"""The process-pool backend: bit-identical to serial, faults isolated, dead workers replaced."""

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

from evo.backends.base import EvaluationError
from evo.backends.process import ProcessBackend
from evo.backends.serial import SerialBackend


class PickleCountingProblem(ToyProblem):
    """Appends a line to ``log_path`` each time an instance is unpickled (in whichever process)."""

    def __init__(self, log_path: str):
        super().__init__()
        self.log_path = log_path

    def __setstate__(self, state):
        self.__dict__.update(state)
        with open(self.log_path, "a") as f:
            f.write(f"{os.getpid()}\n")


class UnloadableProblem(ToyProblem):
    """Pickles in the driver but cannot be unpickled anywhere else (like a missing module)."""

    def __init__(self):
        super().__init__()
        self.creator_pid = os.getpid()

    def __setstate__(self, state):
        if state["creator_pid"] != os.getpid():
            raise ImportError("simulated missing module")
        self.__dict__.update(state)


@pytest.fixture(scope="module")
def two_workers():
    backend = ProcessBackend(workers=2)
    backend.start(ToyProblem())
    yield backend
    backend.close()


def test_serial_matches_independent_reference():
    genes = toy_genes(20)
    result = serial_result(ToyProblem(), genes)
    objectives, refined = toy_reference(genes)
    np.testing.assert_allclose(result.objectives, objectives, rtol=1e-12, atol=0)
    np.testing.assert_array_equal(result.genes, refined)


@pytest.mark.parametrize("n", [1, 3, 37])
def test_two_workers_bit_identical_to_serial(two_workers, n):
    genes = toy_genes(n, seed=n)
    assert_identical(two_workers.evaluate(genes), serial_result(ToyProblem(), genes))


def test_one_worker_and_many_batches_bit_identical_to_serial():
    genes = toy_genes(25, seed=7)
    expected = serial_result(ToyProblem(), genes)
    with ProcessBackend(workers=1, batches_per_worker=7) as backend:
        backend.start(ToyProblem())
        assert_identical(backend.evaluate(genes), expected)
        assert_identical(backend.evaluate(genes[::-1]), serial_result(ToyProblem(), genes[::-1]))


def test_problem_sent_once_per_worker(tmp_path):
    log = tmp_path / "unpickled.txt"
    with ProcessBackend(workers=2, batches_per_worker=3) as backend:
        backend.start(PickleCountingProblem(str(log)))
        for seed in range(3):
            backend.evaluate(toy_genes(30, seed=seed))
    pids = log.read_text().split()
    assert len(pids) == len(set(pids)) == 2  # one unpickling in each of the two workers


def test_raising_evaluation_recorded_as_failed_with_its_genome(tmp_path):
    genes = toy_genes(12, seed=3)
    bad = int(genes[5, 0])
    problem = ToyProblem(raise_on_first_gene=bad)
    expected = serial_result(problem, genes)
    with ProcessBackend(workers=2) as backend:
        backend.start(problem)
        result = backend.evaluate(genes)
    assert_identical(result, expected)
    is_bad = genes[:, 0] == bad
    np.testing.assert_array_equal(result.failed, is_bad)
    assert np.isnan(result.objectives[is_bad]).all()
    reference, refined = toy_reference(genes[~is_bad])
    np.testing.assert_allclose(result.objectives[~is_bad], reference, rtol=1e-12)
    np.testing.assert_array_equal(result.genes[~is_bad], refined)
    np.testing.assert_array_equal(result.genes[is_bad], genes[is_bad])  # failed rows unchanged
    assert "ValueError" in result.reasons[5] and str(genes[5].tolist()) in result.reasons[5]
    assert all(r == "" for r, b in zip(result.reasons, is_bad, strict=True) if not b)


def test_fail_fast_raises_evaluation_error():
    genes = toy_genes(8, seed=4)
    with ProcessBackend(workers=2, fail_fast=True) as backend:
        backend.start(ToyProblem(raise_on_first_gene=int(genes[2, 0])))
        with pytest.raises(EvaluationError, match="ValueError"):
            backend.evaluate(genes)


def test_worker_killed_mid_task_is_replaced_and_result_unchanged(tmp_path):
    genes = toy_genes(16, seed=5)
    expected = serial_result(ToyProblem(), genes)
    marker = tmp_path / "kill-once"
    with ProcessBackend(workers=2) as backend:
        backend.start(ToyProblem(kill_marker=str(marker)))
        marker.touch()
        result = backend.evaluate(genes)
        assert backend.restarts == 1
        assert not marker.exists()
        assert_identical(result, expected)
        assert_identical(backend.evaluate(genes), expected)  # the rebuilt pool keeps working


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (
            {"workers": 0},
            "'workers' parameter of the process backend must be an integer >= 1; got 0",
        ),
        ({"workers": 1.5}, "'workers'.*got 1.5"),
        ({"batches_per_worker": 0}, "'batches_per_worker'.*got 0"),
        ({"max_retries": -1}, "'max_retries'.*got -1"),
        ({"start_method": "fork"}, r"'start_method'.*\['spawn', 'forkserver'\]; got 'fork'"),
    ],
)
def test_bad_arguments_name_the_parameter(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ProcessBackend(**kwargs)


def test_evaluate_before_start_and_bad_genes(two_workers):
    with pytest.raises(RuntimeError, match="before start"):
        ProcessBackend(workers=1).evaluate(toy_genes(2))
    with pytest.raises(ValueError, match=r"shape \(batch_size, n_genes\).*shape \(6,\)"):
        two_workers.evaluate(toy_genes(1)[0])


@pytest.mark.parametrize(
    "changes",
    [
        {},
        # the new pieces: diversity, SBX / polynomial operators on genes, elitist survival
        {
            "ranker": "quantity",
            "diversity": "reference-directions",
            "crossover": "sbx",
            "mutation": "polynomial",
            "mutation_params": {},
            "reinsertion": "elitist",
        },
    ],
    ids=["nemes2016", "new-pieces"],
)
def test_ga_run_with_progress_bar_on_processes_identical_to_serial(changes):
    import io

    import evo
    from evo.progress import ProgressBar

    config = evo.preset("nemes2016").replace(islands=2, island_size=8, **changes)
    term = evo.Termination(generations=4)
    ref = evo.run(problem=ToyProblem(), config=config, termination=term, seed=3)
    out = io.StringIO()
    bar = ProgressBar(4, enabled=True, objective_names=ToyProblem.objective_names, file=out)
    with ProcessBackend(workers=2) as backend:
        run = evo.run(
            problem=ToyProblem(),
            config=config,
            termination=term,
            seed=3,
            backend=backend,
            callbacks=[bar],
        )
    bar.close()
    assert run.population_digest() == ref.population_digest()
    np.testing.assert_array_equal(run.objectives, ref.objectives)
    assert "4/4" in out.getvalue() and "distance=" in out.getvalue()


def test_quadrotor_genomes_bit_identical_to_serial():
    from problems.quadrotor.problem import QuadrotorProblem

    problem = QuadrotorProblem.paper(max_nfev=2)  # refinement on: refined genes come back
    genes = np.random.default_rng(8).integers(0, 65536, size=(5, problem.layout.n_genes))
    expected = serial_result(problem, genes)
    assert (expected.genes != genes).any()  # the refinement moved some genes
    with ProcessBackend(workers=2) as backend:
        backend.start(problem)
        assert_identical(backend.evaluate(genes), expected)


def test_without_retries_a_dead_worker_is_an_error(tmp_path):
    from concurrent.futures.process import BrokenProcessPool

    marker = tmp_path / "kill-once"
    with ProcessBackend(workers=1, max_retries=0) as backend:
        backend.start(ToyProblem(kill_marker=str(marker)))
        marker.touch()
        with pytest.raises(
            BrokenProcessPool, match=r"died during evaluation 1 times in a row \(max_retries=0\)"
        ):
            backend.evaluate(toy_genes(4))


def test_blas_pinned_to_one_thread_in_driver_and_workers_even_if_loaded_lazily():
    genes = np.zeros((4, 2), dtype=np.int64)
    for backend in (SerialBackend(), ProcessBackend(workers=2, batches_per_worker=2)):
        with backend:
            backend.start(ThreadProbeProblem())
            for _ in range(2):  # the first batch loads SciPy's BLAS in the fresh workers
                reasons = backend.evaluate(genes).reasons
                assert all(r and set(r.split(",")) == {"1"} for r in reasons), reasons


def test_unpicklable_problem_is_refused_at_start():
    problem = ToyProblem()
    problem.hook = lambda x: x  # lambdas do not pickle
    with pytest.raises(ValueError, match="ToyProblem cannot be pickled"):
        ProcessBackend(workers=1).start(problem)


def test_problem_that_workers_cannot_load_is_a_clear_error_not_a_retry_loop():
    with ProcessBackend(workers=1) as backend:
        backend.start(UnloadableProblem())
        with pytest.raises(RuntimeError, match="could not load the problem.*simulated missing"):
            backend.evaluate(toy_genes(3))
        assert backend.restarts == 0


def test_pool_broken_between_calls_is_rebuilt():
    import signal

    genes = toy_genes(6, seed=9)
    with ProcessBackend(workers=1) as backend:
        backend.start(ToyProblem())
        backend.evaluate(genes)
        (pid,) = backend._pool._processes  # the one worker this test's backend started
        os.kill(pid, signal.SIGKILL)  # an idle worker dies (e.g. the OOM killer)
        assert_identical(backend.evaluate(genes), serial_result(ToyProblem(), genes))
        assert backend.restarts == 1
