"""The paper's protocol (``--method paper``) is unchanged by the generalising work.

The digest below is the population digest of this exact run computed on commit 57b8d4f, before
the hold-out split, the regularised step, the module split of ``identify.py`` and the engine's
new plug-ins existed. It is the one deliberately hard-coded value here: a regression guard that
the reproduction of Nemes (2016) still evolves the same population, bit for bit.
"""

from __future__ import annotations

import json

from experiments import identify

DIGEST_57B8D4F = "cf182248f013eb8017c5586f2983074a719bb46e51bad2457cb5c4d920e281bd"


def test_paper_protocol_population_is_bit_identical_to_before(tmp_path):
    toml = tmp_path / "tiny.toml"
    toml.write_text('[ga]\npreset = "nemes2016"\nislands = 2\nisland_size = 10\n')
    out = tmp_path / "paper"
    argv = ["--method", "paper", "--dt", "0.02", "--generations", "3", "--config", str(toml)]
    assert identify.main([*argv, "--out", str(out), "--backend", "serial", "--no-progress"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["method"]["name"] == "paper"
    assert summary["evaluations"] == 63
    assert summary["population_digest"] == DIGEST_57B8D4F
