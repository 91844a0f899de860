"""Command-line flags shared by every command that runs the GA, at its two levels of parallelism.

* **Evaluation level** (one GA run whose chromosome evaluations are spread over workers:
  ``experiments.identify``): ``--backend {serial,process,ray}``, ``--workers N``,
  ``--ray-address ADDR`` and ``--fail-fast``; :func:`backend_from_args` turns them into an
  :class:`~evo.backends.base.Backend`.
* **Task level** (many whole GA runs side by side, each evaluating serially:
  ``experiments.sweep`` trials, ``experiments.ablation`` cells): ``--task-backend
  {serial,process,ray}``, ``--task-workers N`` and ``--ray-address ADDR``;
  :func:`task_parallelism_from_args` turns them into a :class:`TaskParallelism`. The old
  task-level spellings ``--backend`` and ``--workers`` of those commands still work, with a
  deprecation note on stderr.

Both come from :func:`add_backend_arguments` (``level="evaluation"`` or ``"task"``), so the two
meanings never share a flag name, and moving a run from a laptop to a Ray cluster is a change
of flags, never of code or results.
"""

from __future__ import annotations

import argparse
import os
import sys
from dataclasses import dataclass

from evo.backends import BACKENDS, make_backend
from evo.backends.base import Backend

__all__ = [
    "LEVELS",
    "TaskParallelism",
    "add_backend_arguments",
    "backend_from_args",
    "task_parallelism_from_args",
    "usable_cpus",
]

#: The levels :func:`add_backend_arguments` adds flags for.
LEVELS = ("evaluation", "task")


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1; got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1; got {value}")
    return value


def usable_cpus() -> int:
    """The CPUs this process may run on (its affinity mask where the OS has one)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # macOS, Windows
        return os.cpu_count() or 1


#: Renders as nothing; its presence stops ``ArgumentDefaultsHelpFormatter`` from appending
#: "(default: None)" to help texts that already say what the default means.
_NO_DEFAULT_SUFFIX = "%(default).0s"


def add_backend_arguments(
    parser: argparse.ArgumentParser, level: str = "evaluation", task_workers: int = 2
) -> argparse.ArgumentParser:
    """Add the parallelism flags of ``level`` to ``parser`` (in their own argument group).

    Args:
        parser: the command's parser.
        level: ``"evaluation"`` (``--backend``, ``--workers``, ``--ray-address``,
            ``--fail-fast``) or ``"task"`` (``--task-backend``, default ray; ``--task-workers``,
            default ``task_workers``; ``--ray-address``).
        task_workers: the default of ``--task-workers``.

    Raises:
        ValueError: ``level`` is not in :data:`LEVELS`.
    """
    if level not in LEVELS:
        raise ValueError(f"level must be one of {list(LEVELS)}; got {level!r}")
    if level == "task":
        return _add_task_arguments(parser, task_workers)
    group = parser.add_argument_group("evaluation backend")
    group.add_argument(
        "--backend",
        choices=sorted(BACKENDS),
        default=None,
        help="where chromosome evaluations run (default: process, on every usable CPU, or "
        "serial on a single CPU; ray with --ray-address); the results are the same on every "
        "backend" + _NO_DEFAULT_SUFFIX,
    )
    group.add_argument(
        "--workers",
        type=_positive_int,
        default=None,
        metavar="N",
        help="parallel workers for the process and ray backends (default: the usable CPUs; "
        "for ray with --ray-address, the cluster's CPU count)" + _NO_DEFAULT_SUFFIX,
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


class _DeprecatedSpelling(argparse.Action):
    """Stores like the new flag, and says once on stderr that the spelling is deprecated."""

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        print(
            f"{parser.prog}: note: {option_string} is deprecated here; use {self.metavar_new} "
            "(task-level parallelism)",
            file=sys.stderr,
            flush=True,
        )
        setattr(namespace, self.dest, values)

    def __init__(self, *args, new: str, **kwargs) -> None:
        self.metavar_new = new
        super().__init__(*args, **kwargs)


def _add_task_arguments(parser: argparse.ArgumentParser, workers: int) -> argparse.ArgumentParser:
    group = parser.add_argument_group(
        "task parallelism (whole GA runs side by side; each run evaluates serially)"
    )
    group.add_argument(
        "--task-backend",
        choices=sorted(BACKENDS),
        default="ray",
        help="where the GA runs (sweep trials, ablation cells) run",
    )
    group.add_argument(
        "--task-workers",
        type=_positive_int,
        default=workers,
        metavar="N",
        help="GA runs at a time",
    )
    group.add_argument(
        "--ray-address",
        default=None,
        metavar="ADDR",
        help="connect to a running Ray cluster ('auto', 'host:port' or 'ray://host:port') "
        "instead of starting a private local Ray with --task-workers CPUs" + _NO_DEFAULT_SUFFIX,
    )
    # the spellings these commands used before the two levels got distinct names
    group.add_argument(
        "--backend",
        dest="task_backend",
        choices=sorted(BACKENDS),
        action=_DeprecatedSpelling,
        new="--task-backend",
        help=argparse.SUPPRESS,
    )
    group.add_argument(
        "--workers",
        dest="task_workers",
        type=_positive_int,
        action=_DeprecatedSpelling,
        new="--task-workers",
        help=argparse.SUPPRESS,
    )
    return parser


@dataclass(frozen=True)
class TaskParallelism:
    """How whole tasks run: ``backend`` (serial, process or ray), ``workers`` at a time, and a
    Ray cluster ``address`` (None: a private local Ray)."""

    backend: str
    workers: int
    address: str | None = None


def task_parallelism_from_args(args: argparse.Namespace) -> TaskParallelism:
    """The task-level flags of ``args`` (from a parser given ``add_backend_arguments(p, "task")``).

    Raises:
        ValueError: ``--ray-address`` with a task backend other than ray.
    """
    if args.ray_address is not None and args.task_backend != "ray":
        raise ValueError(f"--ray-address needs --task-backend ray; got {args.task_backend}")
    workers = 1 if args.task_backend == "serial" else int(args.task_workers)
    return TaskParallelism(args.task_backend, workers, args.ray_address)


def backend_from_args(args: argparse.Namespace) -> Backend:
    """Build the backend the parsed flags ask for (``args`` from a parser given
    :func:`add_backend_arguments`).

    Without ``--backend``: ray with ``--ray-address``; otherwise a process pool of
    ``--workers`` (default: :func:`usable_cpus`) workers, or serial when that is one. The
    choice is written back to ``args.backend`` (and the process pool's size to
    ``args.workers``). Every backend gives the same results.

    Raises:
        ValueError: ``--workers`` other than 1 with the serial backend, or ``--ray-address``
            with a backend other than ray.
    """
    name = args.backend
    workers = args.workers
    if name is None:
        if args.ray_address is not None:
            name = "ray"
        else:
            workers = usable_cpus() if workers is None else workers
            name = "process" if workers > 1 else "serial"
            workers = None if name == "serial" else workers
        args.backend, args.workers = name, workers  # what callers report is what runs
    if name == "serial" and workers not in (None, 1):
        raise ValueError(
            f"--workers {workers} needs a parallel backend; add --backend process or --backend ray"
        )
    if args.ray_address is not None and name != "ray":
        raise ValueError(f"--ray-address needs --backend ray; got --backend {name}")
    return make_backend(name, workers=workers, address=args.ray_address, fail_fast=args.fail_fast)
