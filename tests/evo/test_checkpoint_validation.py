"""A checkpoint is never trusted: damaged, edited or foreign files are refused, naming the file
and the field; a problem's fingerprint is part of what must match (issue 11, items 3, 7 and 9)."""

from __future__ import annotations

import numpy as np
import pytest

import evo
from evo.checkpoint import CHECKPOINT_NAME, CheckpointError, load_checkpoint, save_checkpoint
from evo.config import MAX_POPULATION_SIZE, ConfigError
from evo.engine import CheckpointMismatchError
from evo.problem import EvaluationResult, GenomeLayout

CONFIG = evo.GAConfig(islands=2, island_size=6)


class Bowl:
    """Two objectives over 3 genes of 6 bits, with an optional fingerprint."""

    objective_names = ("a", "b")
    layout = GenomeLayout(3, 6)

    def __init__(self, fingerprint=None, overflow: bool = False) -> None:
        self._fingerprint = fingerprint
        self.overflow = overflow

    def evaluate(self, genes):
        g = genes.astype(float)
        obj = np.column_stack([((g - 10) ** 2).sum(axis=1), ((g - 50) ** 2).sum(axis=1)])
        if self.overflow:  # an objective that overflows for odd first genes
            obj[genes[:, 0] % 2 == 1, 0] = np.inf
        return EvaluationResult(obj)


class FingerprintedBowl(Bowl):
    def fingerprint(self):
        return self._fingerprint


def _run(tmp_path, problem=None, generations=2, resume=False):
    return evo.run(
        problem=problem or Bowl(),
        config=CONFIG,
        termination=evo.Termination(generations=generations),
        seed=3,
        checkpoint_dir=tmp_path,
        resume=resume,
    )


def _rewrite(tmp_path, edit):
    """Re-save the checkpoint (valid digest) after ``edit(arrays, meta)``."""
    arrays, meta = load_checkpoint(tmp_path)
    edit(arrays, meta)
    save_checkpoint(tmp_path, arrays, meta)


def _damage(path, how: str) -> None:
    data = path.read_bytes()
    if how == "empty":
        path.write_bytes(b"")
    elif how == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif how == "bit-flipped":
        flipped = bytearray(data)
        flipped[len(data) // 3] ^= 0x10
        path.write_bytes(bytes(flipped))
    else:  # garbage
        path.write_bytes(b"not a zip file at all\n" * 10)


@pytest.mark.parametrize("how", ["empty", "truncated", "bit-flipped", "garbage"])
def test_a_damaged_checkpoint_is_one_error_naming_the_file(tmp_path, how):
    _run(tmp_path)
    path = tmp_path / CHECKPOINT_NAME
    _damage(path, how)
    with pytest.raises(CheckpointError, match=str(path)) as info:
        _run(tmp_path, generations=4, resume=True)
    assert "\n" not in str(info.value)


def test_an_array_edited_by_hand_is_refused_by_the_digest(tmp_path):
    _run(tmp_path)
    path = tmp_path / CHECKPOINT_NAME
    with np.load(path, allow_pickle=False) as data:
        payload = {name: data[name] for name in data.files}
    payload["objectives"] = np.full_like(payload["objectives"], -1e300)  # "the best ever"
    with open(path, "wb") as fh:
        np.savez(fh, **payload)
    with pytest.raises(CheckpointError, match="do not match the SHA-256"):
        _run(tmp_path, generations=4, resume=True)


@pytest.mark.parametrize(
    ("edit", "field"),
    [
        (lambda a, m: a.update(genomes=a["genomes"][:, :-1]), "genomes: shape"),
        (lambda a, m: a.update(genes=a["genes"].astype(float)), "genes: dtype"),
        (lambda a, m: a.update(genes=a["genes"] + 64), "genes: values"),
        (lambda a, m: a.update(genomes=a["genomes"] * 2), "genomes: holds the value 2"),
        (lambda a, m: a["objectives"].__setitem__((0, 0, 0), -np.inf), "objectives: value -inf"),
        (lambda a, m: a["cache_objectives"].__setitem__((0, 1), np.inf), "cache_objectives"),
        (lambda a, m: a.pop("cache_keys"), "cache_keys: missing"),
        (lambda a, m: a.update(cache_genes=a["cache_genes"][:-1]), "cache_genes: shape"),
        (lambda a, m: m.update(evaluations=m["evaluations"] + 1), "evaluations"),
        (lambda a, m: m.update(generation="2"), "generation: must be an integer"),
        (lambda a, m: m.update(island_states=m["island_states"][:1]), "island_states"),
        (lambda a, m: m["island_states"][1].update(bit_generator="Nope"), r"island_states\[1\]"),
        (lambda a, m: m["migration_state"]["state"].pop("state"), "migration_state"),
        (lambda a, m: m["init_state"]["state"].update(state="x"), "init_state"),
        (lambda a, m: m.update(wall_seconds=-1.0), "wall_seconds"),
        (lambda a, m: m.update(history={}), "history: must be a list"),
    ],
)
def test_checkpoint_contents_are_validated_naming_the_field(tmp_path, edit, field):
    _run(tmp_path)
    _rewrite(tmp_path, edit)
    with pytest.raises(CheckpointError, match=field) as info:
        _run(tmp_path, generations=4, resume=True)
    assert str(tmp_path / CHECKPOINT_NAME) in str(info.value)


def test_an_intact_checkpoint_still_resumes_to_the_uninterrupted_run(tmp_path):
    straight = _run(tmp_path / "a", generations=4)
    _run(tmp_path / "b", generations=2)
    resumed = _run(tmp_path / "b", generations=4, resume=True)
    assert resumed.population_digest() == straight.population_digest()


def test_a_changed_fingerprint_is_refused_naming_the_field(tmp_path):
    _run(tmp_path, FingerprintedBowl({"data_sha256": "aa", "max_nfev": 1}))
    with pytest.raises(CheckpointMismatchError, match="problem_fingerprint.max_nfev: 1 vs 3") as e:
        _run(tmp_path, FingerprintedBowl({"data_sha256": "aa", "max_nfev": 3}), 4, resume=True)
    assert e.value.differences == (("problem_fingerprint.max_nfev", 1, 3),)
    with pytest.raises(CheckpointMismatchError, match="problem_fingerprint.data_sha256"):
        _run(tmp_path, FingerprintedBowl({"data_sha256": "bb", "max_nfev": 1}), 4, resume=True)
    # the same fingerprint resumes
    _run(tmp_path, FingerprintedBowl({"data_sha256": "aa", "max_nfev": 1}), 4, resume=True)


class DescribedBowl(FingerprintedBowl):
    def describe_fingerprint_difference(self, option, stored, now):
        return f"the data differ ({stored} then, {now} now)" if option == "data" else None


def test_a_mismatch_is_explained_in_the_problems_words(tmp_path):
    _run(tmp_path, DescribedBowl({"data": "aa", "max_nfev": 1}))
    changed = DescribedBowl({"data": "bb", "max_nfev": 2})
    with pytest.raises(CheckpointMismatchError) as e:
        _run(tmp_path, changed, 4, resume=True)
    assert e.value.explain(changed) == (
        "the data differ (aa then, bb now); problem option max_nfev: 1 in the checkpoint, 2 now"
    )
    # without the problem (or a problem without the method) every fingerprint field is an option
    assert e.value.explain().startswith("problem option data: 'aa' in the checkpoint, 'bb' now")
    other = CheckpointMismatchError("m", [("seed.entropy", "3", "9")])
    assert other.explain(changed) == "seed.entropy: '3' in the checkpoint, '9' now"
    assert CheckpointMismatchError("no fields").explain() == "no fields"


def test_a_fingerprint_must_be_json(tmp_path):
    with pytest.raises(TypeError, match="fingerprint"):
        _run(tmp_path, FingerprintedBowl({"x": object()}))


def test_resuming_past_the_asked_generations_is_refused(tmp_path):
    _run(tmp_path, generations=4)
    with pytest.raises(CheckpointError, match="at generation 4, past the 2 generations"):
        _run(tmp_path, generations=2, resume=True)
    assert _run(tmp_path, generations=4, resume=True).generations == 4


def test_infinite_objectives_are_failed_evaluations(tmp_path):
    with pytest.warns(RuntimeWarning, match="infinite objectives"):
        r = _run(tmp_path, Bowl(overflow=True), generations=3)
    assert r.failed_evaluations > 0
    assert not np.isinf(r.objectives).any()  # stored as NaN: they rank worst
    assert np.isnan(r.objectives).any()
    assert np.all(np.isfinite(r.front_objectives))


def test_an_oversized_population_is_a_config_error():
    with pytest.raises(ConfigError, match="at most 1,000,000"):
        evo.GAConfig(islands=100000, island_size=100000)
    evo.GAConfig(islands=10, island_size=MAX_POPULATION_SIZE // 10)  # the limit itself is fine
