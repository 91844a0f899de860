"""What the commands say about themselves: ``--version`` everywhere, identify's true default."""

from __future__ import annotations

import importlib
from importlib.metadata import version

import pytest

COMMANDS = ["identify", "sweep", "ablation", "simulate", "design_excitation"]


def _exit_output(command: str, argv: list[str], capsys) -> str:
    module = importlib.import_module(f"experiments.{command}")
    with pytest.raises(SystemExit) as exited:
        module.main(argv)
    assert exited.value.code == 0
    return capsys.readouterr().out


@pytest.mark.parametrize("command", COMMANDS)
def test_every_command_prints_the_installed_version(command, capsys):
    out = _exit_output(command, ["--version"], capsys)
    assert (
        out.strip() == f"python -m experiments.{command} (fuzzygenetic {version('fuzzygenetic')})"
    )


def test_identify_help_names_its_real_default_and_the_paper_reproduction(capsys):
    out = " ".join(_exit_output("identify", ["--help"], capsys).split())
    assert "By default the grey box (--method greybox" in out
    assert "--method smooth-ga is the fuzzy-genetic GA" in out
    assert "--method paper reproduces Nemes (2016)" in out
    assert "Defaults reproduce Nemes" not in out
