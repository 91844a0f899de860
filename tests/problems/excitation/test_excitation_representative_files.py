"""The benchmark's validation flights, written as data sets, are the same representative set."""

from __future__ import annotations

from benchmarks.bench_excitation import representative_flights, write_held_out
from problems.excitation.assessment import Vehicle
from problems.excitation.design import ExcitationLimits
from problems.excitation.prediction import RepresentativeFlights
from problems.quadrotor.physics import QuadrotorParams, dataset_arrays, load_dataset


def test_written_validation_flights_read_back_as_the_in_process_set(tmp_path):
    limits = ExcitationLimits()
    vehicle = Vehicle(QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9))
    paths = write_held_out("validation", tmp_path, limits, vehicle)
    assert sorted(p.name for p in paths) == [
        "validation-rest-to-rest.parquet",
        "validation-sines.parquet",
        "validation-slow-sines.parquet",
    ]
    # read back in another order, as a shell glob lists them: the same flights, bit for bit
    motions = {}
    for path in sorted(paths):
        _, q, dq, ddq, _ = dataset_arrays(load_dataset(path))
        motions[str(path)] = (q, dq, ddq)
    from_files = RepresentativeFlights.from_arrays(motions)
    assert from_files.digest() == representative_flights(limits, vehicle).digest()
