"""Checkpoints: atomic pickle-free files, and stop/kill-then-resume equals an uninterrupted run."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import numpy as np
import pandas as pd
import pytest

import evo
from evo.checkpoint import generator_from_state, generator_state, load_checkpoint, save_checkpoint
from evo.engine import CheckpointMismatchError

PROBLEM_SOURCE = textwrap.dedent(
    """
    import numpy as np
    from evo.problem import EvaluationResult, GenomeLayout

    class Refining:
        '''Two objectives over 5 genes of 7 bits; refines the last gene to a multiple of 4.'''

        objective_names = ("near", "far")
        layout = GenomeLayout(5, 7)

        def evaluate(self, genes):
            refined = genes.copy()
            refined[:, -1] &= ~np.int64(3)
            g = refined.astype(float)
            obj = np.column_stack([((g - 20) ** 2).sum(axis=1), ((g - 100) ** 2).sum(axis=1)])
            return EvaluationResult(obj, genes=refined)
    """
)
_namespace: dict = {}
exec(PROBLEM_SOURCE, _namespace)  # the same class the killed subprocess uses
Refining = _namespace["Refining"]

CONFIG = evo.preset("nemes2016").replace(
    islands=3, island_size=12, migration=evo.MigrationConfig(rate=0.25, interval=3)
)
REF = [20000.0, 60000.0]


def _run(term, **kwargs):
    return evo.run(
        problem=Refining(), config=CONFIG, termination=term, seed=11, reference_point=REF, **kwargs
    )


def _assert_same(a: evo.RunResult, b: evo.RunResult) -> None:
    assert a.population_digest() == b.population_digest()
    pd.testing.assert_frame_equal(
        a.history.drop(columns=["wall_seconds"]), b.history.drop(columns=["wall_seconds"])
    )
    pd.testing.assert_frame_equal(a.migrations, b.migrations)
    assert (a.generations, a.evaluations, a.cache_hits) == (
        b.generations,
        b.evaluations,
        b.cache_hits,
    )
    np.testing.assert_array_equal(a.genes, b.genes)
    np.testing.assert_array_equal(a.objectives, b.objectives)
    np.testing.assert_array_equal(a.front_genes, b.front_genes)


def test_save_and_load_round_trip_without_pickle(tmp_path):
    arrays = {"a": np.arange(6, dtype=np.uint8).reshape(2, 3), "b": np.array([np.nan, 1.5])}
    meta = {"generation": 4, "rows": [{"x": float("nan"), "y": 0.1 + 0.2}], "big": 2**100}
    path = save_checkpoint(tmp_path / "ck", arrays, meta)
    loaded, meta2 = load_checkpoint(tmp_path / "ck")
    np.testing.assert_array_equal(loaded["a"], arrays["a"])
    np.testing.assert_array_equal(loaded["b"], arrays["b"])
    assert meta2["rows"][0]["y"] == 0.1 + 0.2 and np.isnan(meta2["rows"][0]["x"])
    assert meta2["big"] == 2**100
    # loadable with pickling forbidden; no temporary files left behind; readable JSON beside it
    with np.load(path, allow_pickle=False) as data:
        assert set(data.files) == {"a", "b", "__meta__", "__sha256__"}
    assert sorted(p.name for p in path.parent.iterdir()) == ["checkpoint.json", "checkpoint.npz"]
    assert json.loads((path.parent / "checkpoint.json").read_text())["generation"] == 4
    with pytest.raises(ValueError, match="dtype object"):
        save_checkpoint(tmp_path / "ck", {"o": np.array([{}, []], dtype=object)}, {})
    with pytest.raises(FileNotFoundError, match="no checkpoint"):
        load_checkpoint(tmp_path / "nothing")


def test_generator_state_round_trip_continues_the_stream():
    rng = np.random.default_rng(123)
    rng.random(7)
    state = json.loads(json.dumps(generator_state(rng)))
    clone = generator_from_state(state)
    np.testing.assert_array_equal(rng.integers(0, 1000, 20), clone.integers(0, 1000, 20))
    with pytest.raises(ValueError, match="unknown bit generator"):
        generator_from_state({"bit_generator": "os"})


def test_finish_at_n_then_resume_to_m_equals_an_uninterrupted_run(tmp_path):
    full = _run(evo.Termination(generations=14))
    first = _run(evo.Termination(generations=8), checkpoint_dir=tmp_path)
    assert first.generations == 8
    resumed = _run(evo.Termination(generations=14), checkpoint_dir=tmp_path, resume=True)
    _assert_same(full, resumed)
    assert resumed.wall_seconds >= first.wall_seconds
    # resuming a run that already meets its termination returns it unchanged, evaluating nothing
    again = _run(evo.Termination(generations=14), checkpoint_dir=tmp_path, resume=True)
    _assert_same(full, again)


def test_resume_after_a_kill_in_another_process(tmp_path):
    """A process is killed (os._exit, no cleanup) during generation 7; checkpoints every 3."""
    script = tmp_path / "killed.py"
    script.write_text(
        PROBLEM_SOURCE
        + textwrap.dedent(
            f"""
            import os
            import evo

            def kill(report):
                if report.generation == 7:
                    os._exit(3)

            cfg = evo.GAConfig.from_dict({CONFIG.to_dict()!r})
            evo.run(problem=Refining(), config=cfg, termination=evo.Termination(generations=20), seed=11,
                    reference_point={REF}, checkpoint_dir={str(tmp_path / "ck")!r},
                    checkpoint_every=3, callbacks=[kill])
            """
        )
    )
    proc = subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 3, proc.stderr
    _, meta = load_checkpoint(tmp_path / "ck")
    assert meta["generation"] == 6  # the last scheduled checkpoint before the kill
    resumed = _run(evo.Termination(generations=12), checkpoint_dir=tmp_path / "ck", resume=True)
    _assert_same(_run(evo.Termination(generations=12)), resumed)


def test_a_callback_exception_leaves_the_checkpoint_of_that_generation(tmp_path):
    class Pruned(Exception):
        pass

    def prune(report):
        if report.generation == 5:
            raise Pruned

    with pytest.raises(Pruned):
        _run(evo.Termination(generations=30), checkpoint_dir=tmp_path, callbacks=[prune])
    _, meta = load_checkpoint(tmp_path)
    assert meta["generation"] == 5
    resumed = _run(evo.Termination(generations=9), checkpoint_dir=tmp_path, resume=True)
    _assert_same(_run(evo.Termination(generations=9)), resumed)


def test_resume_with_a_different_configuration_is_a_clear_error(tmp_path):
    _run(evo.Termination(generations=2), checkpoint_dir=tmp_path)
    with pytest.raises(CheckpointMismatchError, match="config.ranker: 'quantity' vs 'block'"):
        evo.run(
            problem=Refining(),
            config=CONFIG.replace(ranker="block"),
            termination=evo.Termination(generations=4),
            seed=11,
            reference_point=REF,
            checkpoint_dir=tmp_path,
            resume=True,
        )
    with pytest.raises(CheckpointMismatchError, match="seed.entropy: '11' vs '12'"):
        evo.run(
            problem=Refining(),
            config=CONFIG,
            termination=evo.Termination(generations=4),
            seed=12,
            reference_point=REF,
            checkpoint_dir=tmp_path,
            resume=True,
        )
    with pytest.raises(CheckpointMismatchError, match="migration.interval: 3 vs 4"):
        evo.run(
            problem=Refining(),
            config=CONFIG.with_overrides({"migration.interval": 4}),
            termination=evo.Termination(generations=4),
            seed=11,
            reference_point=REF,
            checkpoint_dir=tmp_path,
            resume=True,
        )
    with pytest.raises(FileNotFoundError, match="no checkpoint"):
        _run(evo.Termination(generations=4), checkpoint_dir=tmp_path / "empty", resume=True)


def test_checkpoint_holds_the_cache(tmp_path):
    r = _run(evo.Termination(generations=3), checkpoint_dir=tmp_path)
    arrays, meta = load_checkpoint(tmp_path)
    assert arrays["cache_keys"].shape == (r.evaluations, 5)  # 35 bits packed in 5 bytes
    assert arrays["cache_has_genes"].all()
    assert np.all(arrays["cache_genes"][:, -1] % 4 == 0)
    assert meta["evaluations"] == r.evaluations and meta["cache_hits"] == r.cache_hits
    assert len(meta["island_states"]) == CONFIG.islands


def test_checkpoints_follow_the_schedule_and_the_end(tmp_path):
    seen = []

    def look(report):
        seen.append((report.generation, load_checkpoint(tmp_path)[1]["generation"]))

    r = _run(
        evo.Termination(generations=7),
        checkpoint_dir=tmp_path,
        checkpoint_every=3,
        callbacks=[look],
    )
    # written before the callbacks at generations 0, 3, 6 and at the end (7)
    assert seen == [(0, 0), (1, 0), (2, 0), (3, 3), (4, 3), (5, 3), (6, 6), (7, 7)]
    assert load_checkpoint(tmp_path)[1]["generation"] == r.generations == 7


def test_resume_with_another_problem_is_refused(tmp_path):
    from problems.benchmarks import ZDT1, ZDT2

    config = evo.GAConfig(islands=1, island_size=10)
    evo.run(
        problem=ZDT1(n_vars=3, bits=8),
        config=config,
        termination=evo.Termination(generations=1),
        seed=0,
        checkpoint_dir=tmp_path,
    )
    # same layout and objective names, different problem: its stored objectives would be wrong
    with pytest.raises(CheckpointMismatchError, match="problem"):
        evo.run(
            problem=ZDT2(n_vars=3, bits=8),
            config=config,
            termination=evo.Termination(generations=2),
            seed=0,
            checkpoint_dir=tmp_path,
            resume=True,
        )


def test_readable_checkpoint_copy_equals_the_stored_metadata(tmp_path):
    meta = {"generation": 3, "history": [{"generation": g, "best": 0.5 * g} for g in range(4)]}
    save_checkpoint(tmp_path, {"x": np.arange(3)}, meta)
    assert json.loads((tmp_path / "checkpoint.json").read_text()) == meta
    assert load_checkpoint(tmp_path)[1] == meta


def test_a_checkpoint_that_cannot_be_written_is_reported_and_the_run_goes_on(tmp_path):
    """With ``on_checkpoint_error`` a failed checkpoint write (a full disk) is handed to it and
    the run ends as one without checkpoints; without it the OSError propagates."""
    (tmp_path / "file").write_text("")
    blocked = tmp_path / "file" / "ckpt"  # under a file: every write fails (ENOTDIR)
    term = evo.Termination(generations=4)
    failures = []
    result = _run(
        term, checkpoint_dir=blocked, checkpoint_every=2, on_checkpoint_error=failures.append
    )
    assert failures and all(isinstance(e, NotADirectoryError) for e in failures)
    assert result.population_digest() == _run(term).population_digest()
    with pytest.raises(NotADirectoryError):
        _run(term, checkpoint_dir=blocked)
