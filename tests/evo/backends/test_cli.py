"""Backend registry and the shared --backend / --workers / --ray-address / --fail-fast flags."""

from __future__ import annotations

import argparse
import os

import pytest

from evo.backends import BACKENDS, cli, make_backend
from evo.backends.cli import (
    TaskParallelism,
    add_backend_arguments,
    backend_from_args,
    task_parallelism_from_args,
)
from evo.backends.process import ProcessBackend
from evo.backends.ray import RayBackend
from evo.backends.serial import SerialBackend


def parse(*argv):
    return add_backend_arguments(argparse.ArgumentParser()).parse_args(list(argv))


def test_registry_names_and_unknown_name_lists_valid_ones():
    assert set(BACKENDS) == {"serial", "process", "ray"}
    with pytest.raises(
        ValueError, match=r"unknown backend 'dask'; valid backends are 'process', 'ray', 'serial'"
    ):
        make_backend("dask")


def test_address_only_for_ray():
    with pytest.raises(ValueError, match="only meaningful for the 'ray' backend"):
        make_backend("process", address="auto")


@pytest.mark.parametrize(
    ("cpus", "kind", "workers"), [(1, SerialBackend, 1), (3, ProcessBackend, 3)]
)
def test_default_is_a_process_pool_on_every_usable_cpu(monkeypatch, cpus, kind, workers):
    monkeypatch.setattr(cli, "usable_cpus", lambda: cpus)
    args = parse()
    backend = backend_from_args(args)
    assert isinstance(backend, kind) and backend.workers == workers
    assert args.backend == ("serial" if cpus == 1 else "process")
    assert backend.fail_fast is False


def test_workers_alone_ask_for_a_process_pool(monkeypatch):
    monkeypatch.setattr(cli, "usable_cpus", lambda: 1)
    backend = backend_from_args(parse("--workers", "4"))
    assert isinstance(backend, ProcessBackend) and backend.workers == 4
    assert isinstance(backend_from_args(parse("--workers", "1")), SerialBackend)


def test_usable_cpus_is_the_affinity_mask():
    expected = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    assert cli.usable_cpus() == expected >= 1


def test_process_with_workers_and_fail_fast():
    backend = backend_from_args(parse("--backend", "process", "--workers", "3", "--fail-fast"))
    assert isinstance(backend, ProcessBackend)
    assert (backend.workers, backend.fail_fast) == (3, True)


def test_ray_local_and_by_address():
    local = backend_from_args(parse("--backend", "ray", "--workers", "2"))
    assert isinstance(local, RayBackend) and (local.workers, local.address) == (2, None)
    args = parse("--ray-address", "ray://10.0.0.1:10001")  # implies --backend ray
    remote = backend_from_args(args)
    assert isinstance(remote, RayBackend) and args.backend == "ray"
    assert remote.address == "ray://10.0.0.1:10001"
    assert remote.workers is None  # the cluster's CPU count, resolved when it connects


def test_inconsistent_flags_are_rejected():
    with pytest.raises(ValueError, match="--workers 4 needs a parallel backend"):
        backend_from_args(parse("--backend", "serial", "--workers", "4"))
    with pytest.raises(
        ValueError, match="--ray-address needs --backend ray; got --backend process"
    ):
        backend_from_args(parse("--backend", "process", "--ray-address", "auto"))


@pytest.mark.parametrize("argv", [["--workers", "0"], ["--workers", "two"], ["--backend", "mpi"]])
def test_bad_flag_values_exit_with_usage(argv, capsys):
    with pytest.raises(SystemExit):
        parse(*argv)
    assert "error" in capsys.readouterr().err


def test_help_under_argument_defaults_formatter_has_no_none_defaults():
    parser = argparse.ArgumentParser(formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    text = add_backend_arguments(parser).format_help()
    assert "(default: None)" not in text
    flat = " ".join(text.split())
    assert "--ray-address ADDR" in flat and "(default: process, on every usable CPU" in flat


def parse_task(*argv, workers=2):
    parser = add_backend_arguments(argparse.ArgumentParser(prog="cmd"), "task", workers)
    return parser.parse_args(list(argv))


def test_task_level_flags_have_their_own_names():
    args = parse_task()
    assert task_parallelism_from_args(args) == TaskParallelism("ray", 2, None)
    args = parse_task("--task-backend", "process", "--task-workers", "3")
    assert task_parallelism_from_args(args) == TaskParallelism("process", 3, None)
    assert task_parallelism_from_args(parse_task("--task-backend", "serial")).workers == 1
    args = parse_task("--ray-address", "auto")
    assert task_parallelism_from_args(args) == TaskParallelism("ray", 2, "auto")
    with pytest.raises(ValueError, match="--ray-address needs --task-backend ray"):
        task_parallelism_from_args(parse_task("--task-backend", "serial", "--ray-address", "x"))
    help_text = add_backend_arguments(argparse.ArgumentParser(), "task").format_help()
    assert "--task-backend" in help_text and "--fail-fast" not in help_text
    assert "--backend " not in help_text  # the old spelling is hidden


def test_the_old_task_level_spellings_still_work_with_a_note(capsys):
    args = parse_task("--backend", "process", "--workers", "4")
    assert task_parallelism_from_args(args) == TaskParallelism("process", 4, None)
    err = capsys.readouterr().err
    assert "--backend is deprecated here; use --task-backend" in err
    assert "--workers is deprecated here; use --task-workers" in err
    with pytest.raises(SystemExit):
        parse_task("--workers", "0")


def test_an_unknown_level_is_refused():
    with pytest.raises(ValueError, match="level must be one of"):
        add_backend_arguments(argparse.ArgumentParser(), "island")
