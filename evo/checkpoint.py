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

The ``.npz`` also holds ``__sha256__``, a SHA-256 of every array and the metadata, checked on
load: an empty, truncated, bit-flipped or hand-edited checkpoint is refused with one
:class:`CheckpointError` naming the file (what the contents must satisfy against a run's
configuration is checked by :mod:`evo.checkpoint_state`).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from evo.atomic import atomic_write

__all__ = [
    "CHECKPOINT_NAME",
    "CheckpointError",
    "save_checkpoint",
    "load_checkpoint",
    "generator_state",
    "generator_from_state",
]

CHECKPOINT_NAME = "checkpoint.npz"
_META_KEY = "__meta__"
_DIGEST_KEY = "__sha256__"


class CheckpointError(ValueError):
    """A checkpoint cannot be used: damaged, edited, or not from this run; the message names
    the file and the field."""


def _digest(arrays: Mapping[str, np.ndarray], text: str) -> str:
    """SHA-256 over every array (name, dtype, shape, bytes, in name order) and the metadata."""
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(f"{name}|{a.dtype.str}|{a.shape}|".encode())
        h.update(a.tobytes())
    h.update(text.encode())
    return h.hexdigest()


def save_checkpoint(directory: str | Path, arrays: Mapping[str, np.ndarray], meta: Mapping) -> Path:
    """Write ``arrays`` and the JSON-able ``meta`` atomically to ``directory/checkpoint.npz``.

    Returns:
        The path of the ``.npz`` file.
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    for reserved in (_META_KEY, _DIGEST_KEY):
        if reserved in arrays:
            raise ValueError(f"array name {reserved!r} is reserved")
    for name, a in arrays.items():
        if np.asarray(a).dtype.hasobject:
            raise ValueError(
                f"checkpoint array {name!r} has dtype object; checkpoints never pickle"
            )
    text = json.dumps(meta)
    payload = {name: np.ascontiguousarray(a) for name, a in arrays.items()}
    payload[_DIGEST_KEY] = np.array(_digest(payload, text))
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
        CheckpointError: the file is empty, truncated, damaged (the zip CRC or the recorded
            SHA-256 does not match) or not a checkpoint; the message names the file.
    """
    path = Path(directory) / CHECKPOINT_NAME
    if not path.is_file():
        raise FileNotFoundError(f"no checkpoint to resume from: {path} does not exist")
    try:
        with np.load(path, allow_pickle=False) as data:
            if not hasattr(data, "files"):
                raise ValueError("a bare .npy array, not an .npz archive")
            names = set(data.files)
            if _META_KEY not in names or _DIGEST_KEY not in names:
                missing = sorted({_META_KEY, _DIGEST_KEY} - names)
                raise ValueError(f"no {' or '.join(missing)} entry")
            arrays = {n: data[n] for n in data.files if n not in (_META_KEY, _DIGEST_KEY)}
            text = str(data[_META_KEY])
            recorded = str(data[_DIGEST_KEY])
    except Exception as exc:  # zipfile.BadZipFile, EOFError, ValueError, OSError...
        detail = " ".join(str(exc).split()) or type(exc).__name__
        raise CheckpointError(f"{path}: damaged or not a checkpoint ({detail})") from None
    if _digest(arrays, text) != recorded:
        raise CheckpointError(
            f"{path}: its contents do not match the SHA-256 recorded when it was written "
            "(edited or damaged)"
        )
    try:
        meta = json.loads(text)
    except (json.JSONDecodeError, RecursionError) as exc:
        raise CheckpointError(f"{path}: __meta__ is not valid JSON ({exc})") from None
    if not isinstance(meta, dict):
        raise CheckpointError(f"{path}: __meta__ must be a JSON object; got {type(meta).__name__}")
    return arrays, meta


def generator_state(rng: np.random.Generator) -> dict:
    """The JSON-able state of a generator (``rng.bit_generator.state``)."""
    return rng.bit_generator.state


def generator_from_state(state: Mapping) -> np.random.Generator:
    """Rebuild a generator from :func:`generator_state` output (same bit generator, same state).

    Raises:
        ValueError: ``state`` is not the state of a NumPy bit generator.
    """
    name = state.get("bit_generator") if isinstance(state, Mapping) else None
    cls = getattr(np.random, name, None) if isinstance(name, str) else None
    if cls is None or not isinstance(cls, type) or not issubclass(cls, np.random.BitGenerator):
        raise ValueError(f"unknown bit generator {name!r} in checkpoint")
    bg = cls()
    try:
        bg.state = dict(state)
    except (TypeError, ValueError, KeyError, OverflowError) as exc:
        raise ValueError(f"not a valid {name} state ({type(exc).__name__}: {exc})") from None
    return np.random.Generator(bg)
