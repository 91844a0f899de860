"""Command-line flags shared by every command that runs the GA.

``--backend {serial,process,ray}``, ``--workers N``, ``--ray-address ADDR`` and ``--fail-fast``;
:func:`backend_from_args` turns the parsed flags into a backend, so that moving a run from a
laptop to a Ray cluster is a change of flags, never of code or results.
"""

from __future__ import annotations

import argparse

from evo.backends import BACKENDS, make_backend
from evo.backends.base import Backend

__all__ = ["add_backend_arguments", "backend_from_args"]


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1; got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1; got {value}")
    return value


#: Renders as nothing; its presence stops ``ArgumentDefaultsHelpFormatter`` from appending
#: "(default: None)" to help texts that already say what the default means.
_NO_DEFAULT_SUFFIX = "%(default).0s"


def add_backend_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the evaluation-backend flags to ``parser`` (in their own argument group)."""
    group = parser.add_argument_group("evaluation backend")
    group.add_argument(
        "--backend",
        choices=sorted(BACKENDS),
        default=None,
        help="where chromosome evaluations run (default: serial, or ray with --ray-address)"
        + _NO_DEFAULT_SUFFIX,
    )
    group.add_argument(
        "--workers",
        type=_positive_int,
        default=None,
        metavar="N",
        help="parallel workers for the process and ray backends (default: 2; for ray with "
        "--ray-address, the cluster's CPU count)" + _NO_DEFAULT_SUFFIX,
    )
    group.add_argument(
        "--ray-address",
        default=None,
        metavar="ADDR",
        help="connect to a running Ray cluster ('auto', 'host:port' or 'ray://host:port') "
        "instead of starting a private local Ray; implies --backend ray if --backend is not given"
        + _NO_DEFAULT_SUFFIX,
    )
    group.add_argument(
        "--fail-fast",
        action="store_true",
        help="stop at the first evaluation that raises instead of recording it as failed",
    )
    return parser


def backend_from_args(args: argparse.Namespace) -> Backend:
    """Build the backend the parsed flags ask for (``args`` from a parser given
    :func:`add_backend_arguments`).

    Without ``--backend``, ``--ray-address`` selects ray and anything else serial; the choice is
    written back to ``args.backend``.

    Raises:
        ValueError: ``--workers`` other than 1 with the serial backend, or ``--ray-address``
            with a backend other than ray.
    """
    name = args.backend
    if name is None:
        name = "ray" if args.ray_address is not None else "serial"
        args.backend = name  # so that callers reporting args.backend see the resolved name
    if name == "serial" and args.workers not in (None, 1):
        raise ValueError(
            f"--workers {args.workers} needs a parallel backend; add --backend process or "
            "--backend ray"
        )
    if args.ray_address is not None and name != "ray":
        raise ValueError(f"--ray-address needs --backend ray; got --backend {name}")
    return make_backend(
        name, workers=args.workers, address=args.ray_address, fail_fast=args.fail_fast
    )
