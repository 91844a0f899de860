"""Configuration: validation names the field, round-trips, TOML loading, the nemes2016 preset."""

from __future__ import annotations

import pytest

from evo.config import (
    ConfigError,
    GAConfig,
    MigrationConfig,
    Termination,
    load_toml,
    load_toml_tables,
    preset,
)


def test_nemes2016_preset_is_the_papers_settings():
    c = preset("nemes2016")
    assert (c.islands, c.island_size, c.population_size) == (5, 25, 125)
    assert c.migration.rate == 0.2 and c.migration.interval == 5
    assert c.migration.n_migrants(25) == 5
    assert c.crossover_rate == 0.8 and c.generation_gap == 0.8 and c.insertion_rate == 0.8
    assert c.selection == "sus" and c.selection_pressure == 1.5
    assert dict(c.mutation_params) == {"individual_rate": 0.04, "bit_rate": 0.01}
    assert c.elitism == 0 and c.ranker == "quantity"
    # round(0.8 * 25) = 20 offspring, round(0.8 * 20) = 16 of them inserted
    assert c.n_offspring == 20 and c.n_inserted == 16
    assert c == GAConfig()
    with pytest.raises(ConfigError, match="unknown preset 'nemes2017'; valid presets are"):
        preset("nemes2017")


def test_round_trip_through_dict_and_overrides():
    c = GAConfig(
        ranker="weighted-sum",
        ranker_params={"weights": [0.5, 0.5]},
        migration=MigrationConfig(rate=3, topology=[[1], [2], [0]], interval=2),
        islands=3,
    )
    assert isinstance(c.migration.topology, tuple)
    d = c.to_dict()
    assert GAConfig.from_dict(d) == c
    assert d["migration"]["topology"] == [[1], [2], [0]]
    o = c.with_overrides({"ranker": "block", "ranker_params": {}, "migration.rate": 0.4})
    assert o.ranker == "block" and o.migration.rate == 0.4 and o.islands == 3
    with pytest.raises(ConfigError, match="unknown override key 'foo.bar'"):
        c.with_overrides({"foo.bar": 1})
    with pytest.raises(ConfigError, match="'rat'"):
        c.with_overrides({"migration.rat": 1})


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"crossover_rate": -0.1}, "crossover_rate"),
        ({"crossover_rate": 1.5}, "crossover_rate"),
        ({"insertion_rate": -1.0}, "insertion_rate"),
        ({"mutation_params": {"individual_rate": -0.5, "bit_rate": 0.01}}, "individual_rate"),
        ({"mutation_params": {"flip": 0.5}}, "unknown parameter 'flip'"),
        ({"selection_pressure": 2.5}, "selection_pressure"),
        ({"selection_pressure": 0.9}, "selection_pressure"),
        ({"selection_pressure": float("nan")}, "selection_pressure"),
        ({"ranker": "pareto"}, "GAConfig.ranker"),
        ({"selection": "roulette-x"}, "GAConfig.selection"),
        ({"crossover": "nine-point"}, "GAConfig.crossover"),
        ({"reinsertion": "plus"}, "GAConfig.reinsertion"),
        ({"write_back": "darwinian"}, "GAConfig.write_back"),
        ({"island_size": 2, "generation_gap": 0.4}, "island_size=2 is too small"),
        ({"island_size": 1}, "GAConfig.island_size"),
        ({"islands": 0}, "GAConfig.islands"),
        ({"islands": True}, "GAConfig.islands"),
        ({"generation_gap": -0.8}, "generation_gap"),
        ({"elitism": 25}, "GAConfig.elitism"),
        ({"elitism": 10}, "elitism=10 leaves 15"),
        ({"ranker_params": {"bogus": 1}}, "ranker_params"),
    ],
)
def test_bad_ga_config_names_the_field(changes, field):
    with pytest.raises(ConfigError, match=field) as info:
        GAConfig(**changes)
    assert isinstance(info.value, ValueError)


def test_unknown_ranker_lists_valid_names():
    with pytest.raises(
        ConfigError, match=r"\['block', 'quantity', 'slice', 'weighted-sum'"
    ) as info:
        GAConfig(ranker="pareto")
    assert "'pareto'" in str(info.value)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"rate": -0.2}, "MigrationConfig.rate"),
        ({"rate": 1.2}, "MigrationConfig.rate"),
        ({"rate": -3}, "MigrationConfig.rate"),
        ({"rate": "0.2"}, "MigrationConfig.rate"),
        ({"interval": -1}, "MigrationConfig.interval"),
        ({"topology": "star"}, "MigrationConfig.topology"),
        ({"topology": [[0]]}, r"MigrationConfig.topology\[0\]"),
        ({"topology": [[1, 1], [0]]}, "twice"),
        ({"emigrants": "elite"}, "MigrationConfig.emigrants"),
        ({"immigrants": "best"}, "MigrationConfig.immigrants"),
        ({"neighbours": 0}, "MigrationConfig.neighbours"),
    ],
)
def test_bad_migration_config_names_the_field(kwargs, field):
    with pytest.raises(ConfigError, match=field):
        MigrationConfig(**kwargs)


def test_migration_must_fit_the_islands():
    with pytest.raises(ConfigError, match="fewer than GAConfig.island_size=25"):
        GAConfig(migration=MigrationConfig(rate=25))
    with pytest.raises(ConfigError, match="adjacency list of 2 islands"):
        GAConfig(migration=MigrationConfig(topology=[[1], [0]]))


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({}, "at least one of"),
        ({"generations": -1}, "Termination.generations"),
        ({"max_evaluations": 0}, "Termination.max_evaluations"),
        ({"wall_time": 0.0}, "Termination.wall_time"),
        ({"target": {}}, "Termination.target"),
        ({"target": {"x": 1.0}}, "Termination.target keys"),
        ({"target": {0: float("inf")}}, r"Termination.target\[0\]"),
    ],
)
def test_bad_termination_names_the_field(kwargs, field):
    with pytest.raises(ConfigError, match=field):
        Termination(**kwargs)


def test_termination_round_trip():
    t = Termination(generations=50, target={"1": 0.5})
    assert dict(t.target) == {1: 0.5}
    assert Termination.from_dict(t.to_dict()) == t


def test_load_toml_with_preset_and_overrides(tmp_path):
    path = tmp_path / "run.toml"
    path.write_text(
        '[ga]\npreset = "nemes2016"\nranker = "block"\nisland_size = 30\n'
        '[ga.migration]\nrate = 2\ntopology = "ring"\n'
        "[termination]\ngenerations = 40\nmax_evaluations = 1000\n"
    )
    ga, term = load_toml(path)
    assert ga == preset("nemes2016").replace(
        ranker="block", island_size=30, migration=MigrationConfig(rate=2, topology="ring")
    )
    assert term == Termination(generations=40, max_evaluations=1000)
    assert GAConfig.from_toml(path) == ga


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("[ga]\nrankr = 'block'\n", "unknown key 'rankr' for GAConfig"),
        ("[ga.migration]\nrat = 0.1\n", "unknown key 'rat' for MigrationConfig"),
        ("[termination]\ngens = 3\n", "unknown key 'gens' for Termination"),
        ("[gaa]\nranker = 'block'\n", "unknown table 'gaa'"),
        ("[ga]\ncrossover_rate = 1.8\n", "GAConfig.crossover_rate"),
    ],
)
def test_bad_toml_names_the_key(tmp_path, text, match):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=match):
        load_toml(path)


def test_a_commands_own_tables_are_returned_as_read(tmp_path):
    path = tmp_path / "run.toml"
    path.write_text('[ga]\nranker = "block"\n[method]\nholdout = "final"\n[method.x]\ny = 1\n')
    ga, term, tables = load_toml_tables(path, ("method", "plot"))
    assert ga == GAConfig(ranker="block") and term is None
    assert tables == {"method": {"holdout": "final", "x": {"y": 1}}}
    with pytest.raises(ConfigError, match=r"unknown table 'method'.*\['ga', 'termination'\]"):
        load_toml(path)
    with pytest.raises(ConfigError, match=r"valid tables: \['ga', 'termination', 'plot'\]"):
        load_toml_tables(path, ("plot",))


def test_configs_are_frozen():
    c = GAConfig()
    with pytest.raises(AttributeError):
        c.islands = 3  # type: ignore[misc]
    with pytest.raises(TypeError):
        c.mutation_params["bit_rate"] = 0.5  # type: ignore[index]


def test_configs_are_hashable_by_value():
    a, b = preset("nemes2016"), GAConfig()
    assert hash(a) == hash(b) and {a: 1}[b] == 1
    assert hash(Termination(generations=3, target={0: 1.0})) == hash(
        Termination(generations=3, target={"0": 1.0})
    )


def test_line_rate_one_over_n_round_trips_and_bad_values_name_the_field(tmp_path):
    c = preset("general-constrained")
    assert c.crossover == "sbx" and c.crossover_params["line_rate"] == "1/n"
    assert GAConfig.from_dict(c.to_dict()) == c
    path = tmp_path / "run.toml"
    path.write_text(
        '[ga]\npreset = "general"\ncrossover_params = { eta = 30.0, line_rate = "1/n" }\n'
    )
    ga, _ = load_toml(path)
    assert ga.crossover_params == {"eta": 30.0, "line_rate": "1/n"}
    with pytest.raises(ConfigError, match=r"crossover_params\['line_rate'\] must be a float in"):
        c.replace(crossover_params={"line_rate": "1/m"})
    with pytest.raises(ConfigError, match=r"line_rate'\] must be a float in \[0, 1\] \(or \"1/n\""):
        c.replace(crossover_params={"line_rate": 2})
    # "1/n" passes the generic rate check only where the operator accepts it
    with pytest.raises(ConfigError, match=r"mutation_params=.*rejected: rate must be a float"):
        c.replace(mutation_params={"rate": "1/n"})


def test_general_many_has_one_individual_per_reference_direction_at_5_and_8_objectives():
    import math

    from evo.diversity import get_diversity

    c = preset("general-many")
    niching = get_diversity(c.diversity, **c.diversity_params).chosen(5)
    for m, divisions in ((5, 7), (8, 4)):
        # Das-Dennis: C(H + M - 1, M - 1) directions for H divisions; H + 1 would exceed 330
        assert math.comb(divisions + m - 1, m - 1) == c.island_size == 330
        assert math.comb(divisions + m, m - 1) > 330
        assert niching.directions(m).shape == (330, m)
