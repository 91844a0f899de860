"""Storage URLs never leak a password; a damaged journal is repaired or refused, never appended to."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import optuna
import pandas as pd
import pytest
from optuna.storages import JournalStorage
from optuna.storages.journal import JournalFileBackend, JournalFileSymlinkLock

from experiments import sweep
from experiments._cli import UserError
from experiments._journal import CREATE_STUDY, CREATE_TRIAL, check_journal, repair_torn_tail
from experiments._storage import redact_text, redact_url

ROOT = Path(__file__).resolve().parents[2]
TINY = ["--problem", "zdt1", "--generations", "2", "--budget", "60", "--ga-seeds", "1"]
TINY += ["--task-backend", "serial", "--task-workers", "1"]


def _run(args):
    env = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0", "RAY_AUTH_MODE": "disabled"}
    return subprocess.run(
        [sys.executable, "-m", "experiments.sweep", *args],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )


# ------------------------------------------------------------------------------ redact_url


@pytest.mark.parametrize(
    ("url", "shown"),
    [
        (
            "postgresql+psycopg2://alice:s3cr3tSECRET@db.example:5432/optuna",
            "postgresql+psycopg2://alice:***@db.example:5432/optuna",
        ),
        ("postgresql+psycopg2://u:ab/cdSECRET@host/db", "postgresql+psycopg2://u:***@host/db"),
        ("postgresql+psycopg2://u:p@ssSECRET@host:5/db", "postgresql+psycopg2://u:***@host:5/db"),
        ("postgresql://u:p%40ssSECRET@host/db", "postgresql://u:***@host/db"),
        (
            "postgresql://u@host/db?password=SECRET&sslmode=require",
            "postgresql://u@host/db?password=***&sslmode=require",
        ),
        ("mysql://u@h/db?PassWord=SECRET", "mysql://u@h/db?PassWord=***"),
        ("postgresql://u:SECRET@h:notaport/db", "postgresql://***@h:notaport/db"),
        ("postgresql://u@host/db", "postgresql://u@host/db"),
        ("postgresql://host/db", "postgresql://host/db"),
        ("sqlite:///relative/optuna.db", "sqlite:///relative/optuna.db"),
        ("sqlite:////abs/optuna.db", "sqlite:////abs/optuna.db"),
        ("/tmp/results/sweep/s/journal.log", "/tmp/results/sweep/s/journal.log"),
        ("journal.log", "journal.log"),
    ],
)
def test_redact_url_hides_every_form_of_password(url, shown):
    assert redact_url(url) == shown
    assert "SECRET" not in redact_url(url)


@pytest.mark.parametrize(
    ("url", "echoed"),
    [
        ("postgresql+psycopg2://u:ab/cdSECRET@host/db", "ab/cdSECRET"),
        # a naive parser (SQLAlchemy's, psycopg2's) takes 'ssSECRET@host' for the host name
        ("postgresql+psycopg2://u:p@ssSECRET@host/db", 'host name "ssSECRET@host"'),
        ("postgresql://u@host/db?password=SECRET", "password=SECRET"),
    ],
)
def test_redact_text_hides_the_secret_inside_a_driver_message(url, echoed):
    message = f"connection to {url} failed: {echoed}"
    assert "SECRET" not in redact_text(message, url)


def test_best_json_never_contains_the_password(tmp_path):
    settings = sweep.SweepSettings(
        study_name="s",
        storage=str(tmp_path / "journal.log"),
        problem="zdt1",
        generations=1,
        budget=20,
        ga_seeds=(0,),
    )
    study = sweep.run_sweep(settings, trials=1, workers=1, backend="serial")
    for url in (
        "postgresql+psycopg2://u:ab/cdSECRET@host/db",
        "postgresql+psycopg2://u:p@ssSECRET@host/db",
        "postgresql://u@host/db?password=SECRET",
    ):
        shown = sweep.SweepSettings(**{**settings.__dict__, "storage": url})
        sweep.write_outputs(study, tmp_path / "out", shown)
        text = (tmp_path / "out" / "best.json").read_text()
        assert "SECRET" not in text
        assert json.loads(text)["storage"] == redact_url(url)


@pytest.mark.parametrize(
    "url",
    [
        "postgresql+psycopg2://alice:ab/cdSECRET@127.0.0.1:1/optuna",
        "postgresql+psycopg2://alice:p@ssSECRET@127.0.0.1:1/optuna",
        "postgresql+psycopg2://alice@127.0.0.1:1/optuna?password=SECRET",
    ],
)
def test_printed_output_never_contains_the_password(tmp_path, url):
    proc = _run(["--storage", url, "--trials", "1", "--out", str(tmp_path)])
    assert proc.returncode == 2, proc.stderr
    assert "cannot open the storage" in proc.stderr and "Traceback" not in proc.stderr
    assert "SECRET" not in proc.stdout + proc.stderr


# ------------------------------------------------------------------------------ journal


def _journal(tmp_path: Path, trials: int = 3) -> Path:
    path = tmp_path / "journal.log"
    study = optuna.create_study(
        study_name="j", storage=JournalStorage(JournalFileBackend(str(path)))
    )
    study.optimize(lambda t: t.suggest_float("x", 0, 1), n_trials=trials)
    return path


def _trials_in(path: Path) -> int:
    storage = JournalStorage(JournalFileBackend(str(path)))
    return len(optuna.load_study(study_name="j", storage=storage).trials)


def test_op_codes_match_what_optuna_writes(tmp_path):
    lines = [json.loads(x) for x in _journal(tmp_path, 1).read_text().splitlines()]
    assert lines[0]["op_code"] == CREATE_STUDY and "study_name" in lines[0]
    created = [x for x in lines if x["op_code"] == CREATE_TRIAL]
    assert len(created) == 1 and "datetime_start" in created[0] and "trial_id" not in created[0]


def test_a_valid_journal_passes_unchanged(tmp_path):
    path = _journal(tmp_path)
    before = path.read_bytes()
    check_journal(path)
    assert path.read_bytes() == before
    assert list(tmp_path.glob("journal.log.torn-*")) == []


def test_torn_tail_is_backed_up_then_truncated(tmp_path, capsys):
    path = _journal(tmp_path)
    whole = path.read_bytes()
    last_start = whole.rstrip(b"\n").rfind(b"\n") + 1
    torn = whole[: last_start + (len(whole) - last_start) // 2]
    path.write_bytes(torn)
    backup = repair_torn_tail(path)
    assert backup is not None and backup.read_bytes() == torn  # the damaged file, kept whole
    assert path.read_bytes() == whole[:last_start]  # only the torn line is gone
    assert "cut short" in capsys.readouterr().err
    # Optuna can append again, and every line still reads
    storage = JournalStorage(JournalFileBackend(str(path)))
    optuna.load_study(study_name="j", storage=storage).optimize(
        lambda t: t.suggest_float("x", 0, 1), n_trials=1
    )
    check_journal(path)
    assert _trials_in(path) == 4


def test_an_append_in_progress_is_not_mistaken_for_a_torn_tail(tmp_path):
    path = _journal(tmp_path, 1)
    whole = path.read_bytes()
    lock = JournalFileSymlinkLock(str(path))
    lock.acquire()  # a writer holds the lock and has written half a line
    with open(path, "ab") as f:
        f.write(b'{"op_code": 8, "worker_id": "w", "trial_id": 0, ')
    result = {}
    checker = threading.Thread(target=lambda: result.update(backup=repair_torn_tail(path)))
    checker.start()
    time.sleep(0.3)
    with open(path, "ab") as f:
        f.write(b'"user_attr": {"k": 1}}\n')
    lock.release()
    checker.join(timeout=60)
    assert result == {"backup": None}
    assert path.read_bytes().startswith(whole) and path.read_bytes().endswith(b"}}\n")


@pytest.mark.parametrize(
    ("damage", "needle"),
    [
        (lambda lines: lines[:2] + [b"garbage\n"] + lines[3:], "line 3 is not a journal entry"),
        (lambda lines: lines[:2] + [b"[1, 2]\n"] + lines[3:], "line 3 is not a journal entry"),
        (lambda lines: lines[:2] + [b"\xff\xfe\n"] + lines[3:], "line 3 is not a journal entry"),
        (lambda lines: lines[1:], "line 1 does not create a study"),
    ],
)
def test_damaged_journal_is_refused_naming_the_line(tmp_path, damage, needle):
    path = _journal(tmp_path)
    path.write_bytes(b"".join(damage(path.read_bytes().splitlines(keepends=True))))
    with pytest.raises(UserError, match=needle) as err:
        check_journal(path)
    assert str(path) in str(err.value)


def test_a_missing_trial_creation_line_is_detected(tmp_path):
    path = _journal(tmp_path)
    lines = path.read_bytes().splitlines(keepends=True)
    first_trial = next(i for i, x in enumerate(lines) if json.loads(x)["op_code"] == CREATE_TRIAL)
    path.write_bytes(b"".join(lines[:first_trial] + lines[first_trial + 1 :]))
    # Optuna itself loads this study with a trial silently missing
    assert _trials_in(path) == 2
    with pytest.raises(UserError, match=r"refers to trial \d+, which no earlier line creates"):
        check_journal(path)


def test_sweep_recovers_from_a_torn_journal_and_rejects_garbage(tmp_path):
    """The issue's reproduction: cut the last line in half, run again, then run --trials 0."""
    out = ["--out", str(tmp_path)]
    assert _run([*TINY, "--trials", "1", *out]).returncode == 0
    journal = tmp_path / "ga-zdt1" / "journal.log"
    whole = journal.read_bytes()
    last_start = whole.rstrip(b"\n").rfind(b"\n") + 1
    journal.write_bytes(whole[: last_start + (len(whole) - last_start) // 2])

    proc = _run([*TINY, "--trials", "1", "--resume", *out])
    assert proc.returncode == 0, proc.stderr
    assert "cut short" in proc.stderr and "journal.log.torn-" in proc.stderr
    assert len(list(journal.parent.glob("journal.log.torn-*"))) == 1
    proc = _run([*TINY, "--trials", "0", "--resume", *out])
    assert proc.returncode == 0, proc.stderr
    trials = pd.read_parquet(tmp_path / "ga-zdt1" / "trials.parquet")
    # the torn line was trial 0's final state: it is failed as stale and its parameters re-run
    assert list(trials["state"]) == ["FAIL", "COMPLETE"]
    assert trials.filter(like="params_").iloc[0].equals(trials.filter(like="params_").iloc[1])

    lines = journal.read_bytes().splitlines(keepends=True)
    journal.write_bytes(b"".join(lines[:4] + [b"{not json\n"] + lines[4:]))
    proc = _run([*TINY, "--trials", "1", "--resume", *out])
    assert proc.returncode == 2
    assert f"{journal}: line 5 is not a journal entry" in proc.stderr
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
