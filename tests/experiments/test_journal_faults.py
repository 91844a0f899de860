"""A journal survives a writer that dies mid-append while another sweep lives (issue 26).

The attack: a sweep runs; another writer dies holding the journal's lock with half a line
written (``ln -s J J.lock; printf '{"op_code":5,"param_na' >> J``). Optuna's backend broke the
lock after its grace period and appended onto the torn bytes, making a line no reader can
parse: every later run failed with ``line N is not a journal entry``, and there was no backup.
"""

from __future__ import annotations

import json
import os
import threading
import time

import optuna
import pytest
from optuna.storages import JournalStorage
from optuna.storages.journal import JournalFileBackend

from experiments import _journal, _journal_lock
from experiments._cli import UserError
from experiments._journal import check_journal, journal_lock, repair_torn_tail
from experiments._storage import make_storage

TORN = b'{"op_code":5,"param_na'


def _objective(trial):
    return trial.suggest_float("x", 0, 1)


def _load_trials(path) -> int:
    storage = JournalStorage(JournalFileBackend(str(path)))
    return len(optuna.load_study(study_name="j", storage=storage).trials)


@pytest.fixture
def short_grace(monkeypatch):
    monkeypatch.setattr(_journal_lock, "LOCK_GRACE_SECONDS", 1)


def test_a_live_writer_never_appends_onto_a_dead_writer_s_torn_line(tmp_path, short_grace, capsys):
    path = tmp_path / "journal.log"
    live = optuna.create_study(study_name="j", storage=make_storage(str(path)))
    live.optimize(_objective, n_trials=2)
    # another writer dies holding the lock, half a line written
    os.symlink(path, f"{path}.lock")
    with open(path, "ab") as f:
        f.write(TORN)
    live.optimize(_objective, n_trials=2)  # waits out the lock, then appends

    check_journal(path)  # every line reads again
    assert _load_trials(path) == 4
    assert TORN not in path.read_bytes()
    backups = list(tmp_path.glob("journal.log.torn-*"))
    assert len(backups) == 1 and backups[0].read_bytes().endswith(TORN)
    err = capsys.readouterr().err
    assert "cut short" in err and str(backups[0]) in err


def test_a_line_already_merged_onto_torn_bytes_is_repaired_in_place(tmp_path, capsys):
    """A journal an older writer damaged: the torn bytes are blanked, offsets unchanged."""
    path = tmp_path / "journal.log"
    optuna.create_study(study_name="j", storage=make_storage(str(path))).optimize(
        _objective, n_trials=3
    )
    lines = path.read_bytes().splitlines(keepends=True)
    merged = b"".join([*lines[:-3], TORN + lines[-3], *lines[-2:]])
    path.write_bytes(merged)
    with pytest.raises(ValueError):  # Optuna alone cannot read it
        _load_trials(path)

    check_journal(path)
    repaired = path.read_bytes()
    assert len(repaired) == len(merged)
    assert repaired.splitlines()[-3] == b" " * len(TORN) + lines[-3].rstrip(b"\n")
    assert _load_trials(path) == 3
    (backup,) = tmp_path.glob("journal.log.torn-*")
    assert backup.read_bytes() == merged
    assert "never finished" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("line", "needle"),
    [
        ({"op_code": 99}, "unknown op_code 99"),
        ({"op_code": 5}, "op_code 5 without its field(s) 'worker_id', 'trial_id'"),
        ({"op_code": 6, "worker_id": "w", "trial_id": 0}, "'state', 'values'"),
    ],
)
def test_a_valid_json_line_that_is_no_journal_entry_is_one_error(tmp_path, line, needle):
    path = tmp_path / "journal.log"
    optuna.create_study(study_name="j", storage=make_storage(str(path))).optimize(
        _objective, n_trials=1
    )
    with open(path, "ab") as f:
        f.write(json.dumps(line).encode() + b"\n")
    number = len(path.read_bytes().splitlines())
    with pytest.raises(UserError) as err:
        check_journal(path)
    message = str(err.value)
    assert f"{path}: line {number} is not a journal entry" in message and needle in message
    assert "\n" not in message


def test_two_repairs_in_one_second_keep_two_backups(tmp_path):
    path = tmp_path / "journal.log"
    optuna.create_study(study_name="j", storage=make_storage(str(path))).optimize(
        _objective, n_trials=1
    )
    whole = path.read_bytes()
    torn = []
    for extra in (b'{"op_code":8,', b'{"op_code":9,"wor'):
        path.write_bytes(whole + extra)
        torn.append(whole + extra)
        assert repair_torn_tail(path) is not None
    assert sorted(b.read_bytes() for b in tmp_path.glob("journal.log.torn-*")) == sorted(torn)


def test_a_lock_link_whose_target_vanished_is_broken_not_spun_on(tmp_path, short_grace):
    """Optuna's lock stat()s the link, fails once its target is gone, and retries forever."""
    path = tmp_path / "journal.log"
    os.symlink(tmp_path / "moved-away.log", f"{path}.lock")  # dangling
    lock = journal_lock(path)
    done = threading.Event()
    cpu = {}

    def take():
        start = time.thread_time()
        lock.acquire()
        cpu["seconds"] = time.thread_time() - start
        lock.release()
        done.set()

    thread = threading.Thread(target=take, daemon=True)
    thread.start()
    assert done.wait(timeout=30), "the lock was never taken"
    assert cpu["seconds"] < 0.5  # it slept while waiting out the grace period
    assert not os.path.lexists(f"{path}.lock")


def test_a_backup_that_cannot_be_written_leaves_the_journal_as_it_was(tmp_path, monkeypatch):
    path = tmp_path / "journal.log"
    optuna.create_study(study_name="j", storage=make_storage(str(path)))
    torn = path.read_bytes() + TORN
    path.write_bytes(torn)

    def full(*_args, **_kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(_journal.shutil, "copyfileobj", full)
    with pytest.raises(UserError, match="cannot back it up before repairing it"):
        repair_torn_tail(path)
    assert path.read_bytes() == torn
    assert list(tmp_path.glob("journal.log.torn-*")) == []


@pytest.mark.parametrize("kind", ["file-parent", "fifo", "directory"])
def test_a_journal_path_that_cannot_be_a_journal_is_one_error(tmp_path, kind):
    if kind == "file-parent":
        (tmp_path / "FILE").write_text("x")
        storage, needle = tmp_path / "FILE" / "j.log", "is a file, not a directory"
    elif kind == "fifo":
        storage, needle = tmp_path / "fifo", "not a regular file"
        os.mkfifo(storage)
    else:
        storage, needle = tmp_path, "is a directory"
    outcome = {}

    def open_it():  # in a thread: opening a FIFO used to block forever
        try:
            make_storage(str(storage))
        except Exception as exc:  # noqa: BLE001 - checked below
            outcome["error"] = exc

    thread = threading.Thread(target=open_it, daemon=True)
    thread.start()
    thread.join(timeout=30)
    error = outcome.get("error")
    assert isinstance(error, UserError), error or "make_storage hung or accepted the path"
    assert needle in str(error) and str(storage) in str(error)


@pytest.mark.parametrize("name", ["..", "."])
def test_a_study_name_cannot_leave_out(tmp_path, name):
    from experiments import sweep

    out = tmp_path / "out"
    args = ["--problem", "zdt1", "--trials", "0", "--task-backend", "serial"]
    with pytest.raises(UserError, match="--study-name"):
        sweep.main([*args, "--out", str(out), "--study-name", name])
    assert sorted(p.name for p in tmp_path.iterdir()) == []
