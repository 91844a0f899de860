"""The paper's protocol (``--method paper``): what holds on every machine, and the recorded run.

The reference run (two islands of ten, three generations, ``--dt 0.02``, seed 0) was recorded on
commit 57b8d4f, before the hold-out split, the regularised step, the module split of
``identify.py`` and the engine's new plug-ins existed. Its population digest is bit-exact only for
the numerical kernels it was recorded with (:data:`RECORDED_ON`): the paper's data sit at the
rounding floor (training MSE about 1e-18 Nm^2), so another OpenBLAS kernel (another CPU, or
``OPENBLAS_CORETYPE``) or a newer NumPy / SciPy build evolves another population, with 61 instead
of 63 distinct evaluations for example, both equally correct. So:

- every machine checks what does not depend on rounding: the method, the number of genomes the
  GA asked to evaluate (fixed by the configuration), the paper's error targets, the structure;
- every machine checks bit-identity where it must hold, within one run on that machine: the
  serial backend against the process pool, and a run split by a resume against a straight one;
- only a machine with the recorded fingerprint compares the recorded digest (the regression
  guard that the reproduction of Nemes (2016) still evolves the same population, bit for bit).
"""

from __future__ import annotations

import json

import pytest
from machine_fingerprint import fingerprint, matches

from evo.config import GAConfig
from experiments import identify

DIGEST_57B8D4F = "cf182248f013eb8017c5586f2983074a719bb46e51bad2457cb5c4d920e281bd"
EVALUATIONS_57B8D4F = 63

#: The kernels the digest reproduces on (checked on an AVX-512 machine with OPENBLAS_CORETYPE
#: unset or SkylakeX; Haswell, Zen and Sandybridge kernels give other, equally valid, populations).
RECORDED_ON = {
    "numpy": "2.4.6",
    "scipy": "1.17.1",
    "blas": "openblas 0.3.30 SkylakeX; openblas 0.3.31.188.0 SkylakeX",
    "simd": "X86_V3 X86_V4 AVX512_ICL",
}

ISLANDS, ISLAND_SIZE, GENERATIONS = 2, 10, 3

#: Nemes (2016)'s reported training errors on its data: MSE about 5e-7 Nm^2, max error < 5e-3 Nm.
PAPER_MSE, PAPER_MAX_ERROR = 5e-7, 5e-3


def _run(tmp_path, name, *extra):
    toml = tmp_path / "tiny.toml"
    toml.write_text(
        f'[ga]\npreset = "nemes2016"\nislands = {ISLANDS}\nisland_size = {ISLAND_SIZE}\n'
    )
    out = tmp_path / name
    argv = ["--method", "paper", "--dt", "0.02", "--config", str(toml), "--no-progress"]
    assert identify.main([*argv, "--out", str(out), *extra]) == 0
    return json.loads((out / "summary.json").read_text())


@pytest.fixture(scope="module")
def serial_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("paper")
    return _run(tmp, "serial", "--generations", str(GENERATIONS), "--backend", "serial")


def test_paper_protocol_properties_hold_on_any_machine(serial_run):
    s = serial_run
    assert s["method"]["name"] == "paper"
    # Genomes asked for: the initial islands, then round(gap * size) offspring per island per
    # generation; how many of them are duplicates (cache hits) depends on rounding, the sum not.
    gap = GAConfig().generation_gap  # the nemes2016 preset's, 0.8
    asked = ISLANDS * ISLAND_SIZE + GENERATIONS * ISLANDS * round(gap * ISLAND_SIZE)
    assert s["evaluations"] + s["cache_hits"] == asked
    assert 0.8 * EVALUATIONS_57B8D4F <= s["evaluations"] <= asked
    # The paper's targets are reached at generation 0 on its data, by orders of magnitude (the
    # recorded run: 2e-18 Nm^2); any correct kernel gets there.
    assert s["mse"] <= PAPER_MSE
    assert s["max_abs_error"] < PAPER_MAX_ERROR
    assert s["generation_reaching_paper_mse"] == 0
    # The paper's structure: D13(theta), D22(phi) with 5 memberships, D23 and D33 on 5 x 5 rules.
    assert s["n_linear"] == 172
    assert len(s["population_digest"]) == 64


def test_paper_protocol_is_bit_identical_across_backends_and_resume(serial_run, tmp_path):
    pooled = _run(
        tmp_path,
        "pool",
        "--generations",
        str(GENERATIONS),
        "--backend",
        "process",
        "--workers",
        "2",
    )
    assert pooled["population_digest"] == serial_run["population_digest"]
    assert pooled["evaluations"] == serial_run["evaluations"]
    assert _run(tmp_path, "split", "--generations", "1", "--backend", "serial")
    resumed = _run(
        tmp_path, "split", "--generations", str(GENERATIONS), "--backend", "serial", "--resume"
    )
    assert resumed["population_digest"] == serial_run["population_digest"]
    assert resumed["mse"] == serial_run["mse"]


def test_paper_protocol_population_is_the_recorded_one_on_the_recording_kernels(serial_run):
    """Bit for bit the run of commit 57b8d4f, where the kernels are those it was recorded on."""
    if not matches(RECORDED_ON):
        # Not a skip: the two tests above hold here; the recorded bits cannot, by construction.
        assert fingerprint() != RECORDED_ON
        return
    assert serial_run["evaluations"] == EVALUATIONS_57B8D4F
    assert serial_run["population_digest"] == DIGEST_57B8D4F
