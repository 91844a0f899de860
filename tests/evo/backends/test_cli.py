"""Backend registry and the shared --backend / --workers / --ray-address / --fail-fast flags."""

from __future__ import annotations

import argparse

import pytest

from evo.backends import BACKENDS, make_backend
from evo.backends.cli import add_backend_arguments, backend_from_args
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


def test_default_is_serial():
    args = parse()
    backend = backend_from_args(args)
    assert isinstance(backend, SerialBackend) and args.backend == "serial"
    assert backend.fail_fast is False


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
        backend_from_args(parse("--workers", "4"))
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
    assert "--ray-address ADDR" in text and "(default: serial, or" in text
