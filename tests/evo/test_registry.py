"""The one registry every plug-in kind uses."""

from __future__ import annotations

import pytest

from evo.registry import Registry


def test_register_look_up_list_and_one_error_message():
    reg: Registry = Registry("topology", "topologies")
    reg.register("ring", 1)

    @reg.register("star")
    def star():
        return 2

    assert reg.get("ring") == 1 and reg["star"] is star
    assert reg.names() == ["ring", "star"] and list(reg) == ["ring", "star"] and len(reg) == 2
    assert "ring" in reg and "mesh" not in reg and 3 not in reg
    with pytest.raises(
        ValueError, match=r"^unknown topology 'mesh'; valid topologies are 'ring', 'star'$"
    ):
        reg.get("mesh")
    with pytest.raises(ValueError, match="a topology named 'ring' is already registered"):
        reg.register("ring", 5)
    reg.register("ring", 1)  # the same entry again is fine
    with pytest.raises(ValueError, match="topology name must be a non-empty string"):
        reg.register("", 1)


def test_build_reports_bad_parameters():
    reg: Registry = Registry("ranker")
    reg.register("weighted", lambda weights=None: weights)
    assert reg.build("weighted", weights=[1]) == [1]
    with pytest.raises(ValueError, match="bad parameters for ranker 'weighted'"):
        reg.build("weighted", scale=2)


def test_every_plugin_kind_uses_the_registry():
    from evo import diversity, migration, operators, ranking, reinsertion, selection
    from evo.backends import BACKENDS
    from evo.config import PRESETS
    from problems.benchmarks import PROBLEMS
    from problems.quadrotor.physics import TRAJECTORIES

    for reg in (
        ranking.RANKERS,
        diversity.DIVERSITIES,
        selection.SELECTIONS,
        operators.CROSSOVERS,
        operators.MUTATIONS,
        reinsertion.REINSERTIONS,
        migration.TOPOLOGIES,
        migration.EMIGRANT_SELECTIONS,
        migration.IMMIGRANT_REPLACEMENTS,
        BACKENDS,
        PRESETS,
        PROBLEMS,
        TRAJECTORIES,
    ):
        assert isinstance(reg, Registry)
        with pytest.raises(ValueError, match=rf"unknown {reg.kind} 'nope'; valid {reg.plural} are"):
            reg.get("nope")
