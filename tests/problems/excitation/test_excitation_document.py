"""The designed parameters file: round trip, and one message per bad field."""

from __future__ import annotations

import json

import numpy as np
import pytest

from problems.excitation.design import SineExcitation
from problems.excitation.document import (
    FORMAT,
    ExcitationDocumentError,
    load_excitation,
    load_vehicle_params,
    save_excitation,
)
from problems.quadrotor.physics import QuadrotorParams

E = SineExcitation(
    np.array([[0.1, 0.2], [0.3, 0.0], [0.01, 0.02]]),
    np.array([[0.3, 0.7], [0.5, 0.2], [0.1, 0.9]]),
    np.array([[0.0, 1.0], [2.0, 0.5], [0.3, 0.0]]),
    6.0,
    0.05,
)


def test_round_trip_is_exact(tmp_path):
    path = save_excitation(E, tmp_path / "e.json", vehicle={"params": {"Ix": 0.5, "Iz": 0.9}})
    back = load_excitation(path)
    for name in ("amplitudes", "frequencies", "phases"):
        np.testing.assert_array_equal(getattr(back, name), getattr(E, name))
    assert (back.duration, back.dt) == (6.0, 0.05)
    assert load_vehicle_params(path) == QuadrotorParams(Ix=0.5, Iz=0.9)


def test_the_yaw_rate_round_trips_and_documents_without_it_have_none(tmp_path):
    ramped = SineExcitation(E.amplitudes, E.frequencies, E.phases, 6.0, 0.05, yaw_rate=2.75)
    back = load_excitation(save_excitation(ramped, tmp_path / "r.json"))
    assert back.yaw_rate == 2.75
    np.testing.assert_array_equal(back.phases, E.phases)
    older = _write(tmp_path, _doc())  # a document written before the ramp existed
    assert "yaw_rate" not in json.loads(older.read_text())["excitation"]
    assert load_excitation(older).yaw_rate == 0.0


def _write(tmp_path, doc):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    return path


def _doc():
    return json.loads(
        json.dumps(
            {
                "format": FORMAT,
                "excitation": {
                    "duration": 6.0,
                    "dt": 0.05,
                    "amplitudes": E.amplitudes.tolist(),
                    "frequencies": E.frequencies.tolist(),
                    "phases": E.phases.tolist(),
                },
            }
        )
    )


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d.update(format="other"), r"format: must be 'fuzzygenetic-excitation-1'"),
        (lambda d: d["excitation"].pop("dt"), r"excitation.dt: missing"),
        (lambda d: d["excitation"].update(duration=-1), r"excitation.duration: must be positive"),
        (lambda d: d["excitation"]["phases"].pop(), r"excitation.phases: must be three lists"),
        (
            lambda d: d["excitation"]["frequencies"][1].append(0.4),
            r"frequencies\[1\]: has 3 terms; expected 2",
        ),
        (
            lambda d: d["excitation"]["amplitudes"][2].__setitem__(0, "x"),
            r"amplitudes\[2\]\[0\]: must be a finite number; got 'x'",
        ),
        (
            lambda d: d["excitation"].update(yaw_rate="fast"),
            r"excitation.yaw_rate: must be a finite number; got 'fast'",
        ),
        (
            lambda d: d["excitation"]["amplitudes"][0].__setitem__(0, -0.1),
            r"amplitudes must be >= 0",
        ),
        (
            lambda d: d.update(vehicle={"params": {"Iq": 1}}),
            r"vehicle.params: unknown field\(s\) \['Iq'\]",
        ),
    ],
)
def test_a_bad_field_is_named(tmp_path, edit, message):
    doc = _doc()
    edit(doc)
    path = _write(tmp_path, doc)
    with pytest.raises(ExcitationDocumentError, match=message):
        load_excitation(path)
        load_vehicle_params(path)


def test_not_json_and_missing_files(tmp_path):
    path = tmp_path / "x.json"
    path.write_text("{not json")
    with pytest.raises(ExcitationDocumentError, match=r"x.json: not JSON"):
        load_excitation(path)
    with pytest.raises(ExcitationDocumentError, match=r"cannot read"):
        load_excitation(tmp_path / "missing.json")
