"""Evaluation backends: serial, a local process pool, and Ray (local or any cluster by address).

``BACKENDS`` maps each name to ``"module:Class"``; the module is imported only when the backend
is made, so ``import evo`` never imports Ray. :func:`make_backend` builds one by name.
"""

from __future__ import annotations

import importlib
from typing import Any

from evo.backends.base import Backend, EvaluationError, evaluate_safely, split_batches
from evo.registry import Registry

__all__ = [
    "BACKENDS",
    "Backend",
    "EvaluationError",
    "evaluate_safely",
    "make_backend",
    "split_batches",
]

#: Registered backends: name -> "module:Class" (imported lazily).
BACKENDS: Registry[str] = Registry("backend")
BACKENDS.register("serial", "evo.backends.serial:SerialBackend")
BACKENDS.register("process", "evo.backends.process:ProcessBackend")
BACKENDS.register("ray", "evo.backends.ray:RayBackend")


def backend_class(name: str) -> type:
    """The class registered under ``name``; unknown names fail listing the valid ones."""
    module, cls = BACKENDS.get(name).split(":")
    return getattr(importlib.import_module(module), cls)


def make_backend(
    name: str,
    workers: int | None = None,
    address: str | None = None,
    fail_fast: bool = False,
    **kwargs: Any,
) -> Backend:
    """Build the backend ``name``.

    Args:
        name: one of ``BACKENDS`` (``"serial"``, ``"process"``, ``"ray"``).
        workers: number of parallel workers; None means the backend's default (1 for serial,
            2 for process and a private local Ray, the cluster's CPU count for Ray by address).
        address: Ray cluster address (``"auto"``, ``"ray://host:port"``, ``"host:port"``);
            only valid with ``name="ray"``. None starts a private local Ray.
        fail_fast: raise on the first evaluation that raises instead of recording it as failed.
        **kwargs: further keyword arguments of the backend class (e.g. ``batches_per_worker``).

    Raises:
        ValueError: unknown name, or an address given to a backend that is not Ray.
    """
    cls = backend_class(name)
    options: dict[str, Any] = dict(kwargs, fail_fast=fail_fast)
    if workers is not None:
        options["workers"] = workers
    elif name == "ray" and address is not None:
        options["workers"] = None  # a running cluster: as many workers as it has CPUs
    if address is not None:
        if name != "ray":
            raise ValueError(
                f"a cluster address ({address!r}) is only meaningful for the 'ray' backend; "
                f"got backend {name!r}"
            )
        options["address"] = address
    return cls(**options)
