"""Warnings in a command's run are one line each, ``warning: <message>`` (issue 26: Python's
RuntimeWarning and SQLAlchemy's SAWarning reached stderr as two lines with a file path and a
source line)."""

from __future__ import annotations

import warnings

import pytest

from experiments._cli import run_main


class SAWarning(Warning):
    """Stands for SQLAlchemy's warning class: a category of another library."""


def _warning_main(argv):
    warnings.warn(
        "3 evaluation(s) failed in generation 1 (they rank worst)", RuntimeWarning, stacklevel=1
    )
    warnings.warn_explicit(
        "relationship X will copy column Y",
        SAWarning,
        "/usr/lib/python3/site-packages/sqlalchemy/orm/relationships.py",
        1234,
    )
    return 0


def test_warnings_are_one_line_each_without_a_path(capsys):
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        with pytest.raises(SystemExit) as exited:
            run_main(_warning_main, [])
    assert exited.value.code == 0
    lines = capsys.readouterr().err.splitlines()
    assert lines == [
        "warning: 3 evaluation(s) failed in generation 1 (they rank worst)",
        "warning: SAWarning: relationship X will copy column Y",
    ]


def test_the_previous_warning_display_is_restored_after_the_command():
    before = warnings.showwarning
    with pytest.raises(SystemExit):
        run_main(lambda argv: 0, [])
    assert warnings.showwarning is before
