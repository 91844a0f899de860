"""Atomic, pickle-free checkpoints of a run.

A checkpoint is one ``checkpoint.npz`` (``numpy.savez``; every array numeric or fixed-width
unicode, loaded with ``allow_pickle=False``) holding the population and cache arrays plus a
``__meta__`` entry: a JSON document with the counters, the configuration, the random states
(``Generator.bit_generator.state``, JSON-able dicts of ints), the history rows and the migration
log. The same JSON is also written beside it as ``checkpoint.json`` for people to read; only the
``.npz`` is read back, so a checkpoint is consistent even if the process dies between the two
writes. Each file is written to a temporary file in the same directory, flushed to disk and
moved into place with :func:`os.replace` (:func:`evo.atomic.atomic_write`), so a reader sees
either the old or the new checkpoint, never a torn one.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from evo.atomic import atomic_write

__all__ = [
    "CHECKPOINT_NAME",
    "save_checkpoint",
    "load_checkpoint",
    "generator_state",
    "generator_from_state",
]

CHECKPOINT_NAME = "checkpoint.npz"
_META_KEY = "__meta__"


def save_checkpoint(directory: str | Path, arrays: Mapping[str, np.ndarray], meta: Mapping) -> Path:
    """Write ``arrays`` and the JSON-able ``meta`` atomically to ``directory/checkpoint.npz``.

    Returns:
        The path of the ``.npz`` file.
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    if _META_KEY in arrays:
        raise ValueError(f"array name {_META_KEY!r} is reserved")
    for name, a in arrays.items():
        if np.asarray(a).dtype.hasobject:
            raise ValueError(
                f"checkpoint array {name!r} has dtype object; checkpoints never pickle"
            )
    text = json.dumps(meta)
    payload = {name: np.ascontiguousarray(a) for name, a in arrays.items()}
    payload[_META_KEY] = np.array(text)
    path = directory / CHECKPOINT_NAME
    atomic_write(path, lambda fh: np.savez(fh, **payload))
    # the same compact JSON: json.dumps(indent=...) falls back to the pure-Python encoder, which
    # made this copy of the growing history cost more than the rest of a run
    atomic_write(directory / "checkpoint.json", lambda fh: fh.write(text.encode()))
    return path


def load_checkpoint(directory: str | Path) -> tuple[dict[str, np.ndarray], dict]:
    """Read ``directory/checkpoint.npz``: ``(arrays, meta)``.

    Raises:
        FileNotFoundError: if there is no checkpoint in ``directory``.
    """
    path = Path(directory) / CHECKPOINT_NAME
    if not path.is_file():
        raise FileNotFoundError(f"no checkpoint to resume from: {path} does not exist")
    with np.load(path, allow_pickle=False) as data:
        arrays = {name: data[name] for name in data.files if name != _META_KEY}
        meta = json.loads(str(data[_META_KEY]))
    return arrays, meta


def generator_state(rng: np.random.Generator) -> dict:
    """The JSON-able state of a generator (``rng.bit_generator.state``)."""
    return rng.bit_generator.state


def generator_from_state(state: Mapping) -> np.random.Generator:
    """Rebuild a generator from :func:`generator_state` output (same bit generator, same state)."""
    name = state["bit_generator"]
    cls = getattr(np.random, name, None)
    if cls is None or not isinstance(cls, type) or not issubclass(cls, np.random.BitGenerator):
        raise ValueError(f"unknown bit generator {name!r} in checkpoint")
    bg = cls()
    bg.state = dict(state)
    return np.random.Generator(bg)
