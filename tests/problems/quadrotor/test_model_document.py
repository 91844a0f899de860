"""A hostile or hand-edited ``model.json`` is refused with one ModelError naming the field
(issue 11, item 8); models written by the code still load."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from problems.quadrotor.final_model import fit_model
from problems.quadrotor.fuzzy.fuzzy_model import FuzzyInertiaModel, ModelError, load_model
from problems.quadrotor.fuzzy.genes import GENE_MAX
from problems.quadrotor.physics.data import dataset_arrays, simulate_dataset
from problems.quadrotor.solve.training import TrainingData


@pytest.fixture(scope="module")
def model_and_data():
    df = simulate_dataset("paper", dt=0.05)
    data = TrainingData.from_dataset(df)
    genes = np.random.default_rng(4).integers(1, GENE_MAX + 1, data.n_genes)
    return fit_model(genes, data, refine=False, provenance={"seed": 1}), df


def _doc(model):
    return json.loads(json.dumps(model.to_dict()))


def test_a_saved_model_loads_back_exactly(model_and_data, tmp_path):
    model, df = model_and_data
    model.save(tmp_path / "model.json")
    again = load_model(tmp_path / "model.json")
    _, q, dq, ddq, _ = dataset_arrays(df)
    np.testing.assert_array_equal(again.torque(q, dq, ddq), model.torque(q, dq, ddq))
    assert again.provenance["seed"] == 1


def _set(path):
    """An edit of the document at ``path`` (keys and indices) to a value."""

    def edit(d, value):
        node = d
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value

    return edit


CASES = [
    (_set(["consequents", 0]), float("nan"), r"consequents\[0\]: must be a finite number"),
    (_set(["consequents", 3]), 1e308, r"consequents\[3\]: \|1e\+308\| exceeds 1e\+100"),
    (_set(["structure", "memberships"]), "5", "structure.memberships: must be a JSON int"),
    (_set(["structure", "memberships"]), 5.9, "structure.memberships: must be a JSON int"),
    (_set(["structure", "memberships"]), 1, r"structure.memberships: must be an integer in \[2"),
    (_set(["structure", "entries", 2, "inputs", 0]), 1.5, r"entries\[2\].inputs: must be a JSON"),
    (_set(["structure", "entries", 1, "index", 1]), 1.0, r"entries\[1\].index: must be a JSON"),
    (_set(["structure", "entries", 1, "index", 1]), 7, r"entries\[1\].index: must be an integer"),
    (_set(["structure", "entries"]), [], "structure.entries: is empty"),
    (_set(["normalisation_ranges", 0]), [1.0, -1.0], r"normalisation_ranges\[0\] \(phi\): must"),
    (_set(["normalisation_ranges", 1, 1]), float("inf"), r"normalisation_ranges\[1\] \(theta\)"),
    # ranges that pass lo < hi but overflow when an angle is normalised
    (_set(["normalisation_ranges", 0]), [0.0, 5e-324], r"\(phi\): must be at least 1e-09 rad"),
    (_set(["normalisation_ranges", 1]), [-1e308, 1e308], r"\(theta\): must lie in \[-100, 100\]"),
    (_set(["normalisation_ranges", 2]), [0.0, 1e300], r"\(psi\): must lie in \[-100, 100\]"),
    (_set(["breakpoints", 0, 0]), 1.5, r"breakpoints\[0\]: must lie in \[0, 1\]"),
    (_set(["breakpoints", 1]), [0.9, 0.5, 0.7], r"breakpoints\[1\]: must be non-decreasing"),
    (_set(["breakpoints", 1]), [0.5], r"breakpoints\[1\]: must hold 3 values"),
    (_set(["provenance"]), [1, 2], "provenance: must be a JSON object"),
    (_set(["structure", "coordinates"]), ["x", "y", "z"], "structure.coordinates"),
]


@pytest.mark.parametrize(("edit", "value", "message"), CASES)
def test_bad_fields_are_one_model_error_naming_the_field(model_and_data, edit, value, message):
    d = _doc(model_and_data[0])
    edit(d, value)
    with pytest.raises(ModelError, match=message) as info:
        FuzzyInertiaModel.from_dict(d, source="m.json")
    assert str(info.value).startswith("m.json: ")
    assert isinstance(info.value, ValueError)


def test_duplicate_entries_are_refused(model_and_data):
    d = _doc(model_and_data[0])
    entries = d["structure"]["entries"]
    entries[1] = copy.deepcopy(entries[0])
    with pytest.raises(ModelError, match=r"entries\[1\].name: duplicate entry 'D11'"):
        FuzzyInertiaModel.from_dict(d, source="m.json")
    entries[1]["name"] = "D11bis"
    with pytest.raises(ModelError, match=r"entries\[1\].index: duplicate entry for D\[0\]\[0\]"):
        FuzzyInertiaModel.from_dict(d, source="m.json")


def test_missing_fields_are_named(model_and_data):
    d = _doc(model_and_data[0])
    del d["consequents"]
    with pytest.raises(ModelError, match="consequents: missing"):
        FuzzyInertiaModel.from_dict(d, source="m.json")


def test_hostile_files_name_the_file(tmp_path):
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 100000 + "]" * 100000)
    with pytest.raises(ModelError, match=f"{deep}: nested more than"):
        load_model(deep)
    binary = tmp_path / "latin1.json"
    binary.write_bytes(b'{"format": "caf\xe9"}')
    with pytest.raises(ModelError, match=f"{binary}: not a UTF-8 text file"):
        load_model(binary)
    broken = tmp_path / "broken.json"
    broken.write_text('{"format": ')
    with pytest.raises(ModelError, match=f"{broken}: not valid JSON"):
        load_model(broken)
    huge = tmp_path / "huge_int.json"
    huge.write_text('{"format": "x", "n": 1' + "0" * 5000 + "}")
    with pytest.raises(ModelError, match=f"{huge}: not a model file .*integer string"):
        load_model(huge)
    # brackets inside strings do not count as nesting
    strings = tmp_path / "strings.json"
    strings.write_text(json.dumps({"format": "x", "note": "[" * 1000}))
    with pytest.raises(ModelError, match="not a fuzzygenetic.FuzzyInertiaModel/1 document"):
        load_model(strings)


def test_every_accepted_range_normalises_and_predicts_finite_torques(model_and_data):
    """The range checks' boundary: the narrowest and widest ranges accepted still give finite
    torques on the training motion (the refused ones above overflowed)."""
    model, df = model_and_data
    _, q, dq, ddq, _ = dataset_arrays(df)
    for phi_range in ([-100.0, 100.0], [0.0, 1e-9]):
        d = _doc(model)
        d["normalisation_ranges"][0] = phi_range
        with np.errstate(all="raise"):
            torques = FuzzyInertiaModel.from_dict(d, source="m.json").torque(q, dq, ddq)
        assert np.all(np.isfinite(torques))
