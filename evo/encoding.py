"""Gray-coded binary chromosomes <-> integer genes.

A chromosome is a row of a boolean array of shape ``(n_pop, n_genes * bits)``: ``n_genes``
unsigned integers of ``bits`` bits each, every gene written most-significant bit first in the
reflected binary Gray code (the paper: 24 genes of 16 bits, Nemes 2016, section 6). Gray coding
makes adjacent integers differ in exactly one bit, so a single bit flip can move a gene by one step.

Encoding is ``g = v XOR (v >> 1)``; decoding inverts it with the prefix XOR
``v = g XOR (g >> 1) XOR (g >> 2) XOR ...``, done in ``ceil(log2(bits))`` vectorised steps
(``v ^= v >> 1; v ^= v >> 2; v ^= v >> 4; ...``). Every function works on a whole population at
once; no Python loop runs over individuals.
"""

from __future__ import annotations

import numpy as np

__all__ = ["gray_encode", "gray_decode", "random_genomes"]


def _check_bits(bits: int) -> int:
    if isinstance(bits, bool) or not isinstance(bits, int | np.integer) or not 1 <= bits <= 62:
        raise ValueError(f"bits must be an integer in [1, 62]; got {bits!r}")
    return int(bits)


def gray_encode(genes: np.ndarray, bits: int) -> np.ndarray:
    """Encode integer genes as Gray-coded bits, most significant bit first in each gene.

    Args:
        genes: integers in ``[0, 2**bits)`` of shape ``(n_pop, n_genes)``, or ``(n_genes,)`` for
            one individual.
        bits: bits per gene, in [1, 62].

    Returns:
        bool array of shape ``(n_pop, n_genes * bits)`` (or ``(n_genes * bits,)`` for 1-D input).

    Raises:
        ValueError: if ``bits`` is out of range, ``genes`` is not integral, has the wrong number of
            dimensions, or holds a value outside ``[0, 2**bits)``.
    """
    bits = _check_bits(bits)
    arr = np.asarray(genes)
    if arr.ndim not in (1, 2):
        raise ValueError(
            f"genes must have shape (n_pop, n_genes) or (n_genes,); got shape {arr.shape}"
        )
    if arr.dtype == bool or not np.issubdtype(arr.dtype, np.integer):
        if arr.size and np.issubdtype(arr.dtype, np.floating) and np.all(arr == np.round(arr)):
            arr = arr.astype(np.int64)
        elif arr.size == 0:
            arr = arr.astype(np.int64)
        else:
            raise ValueError(f"genes must be an integer array; got dtype {arr.dtype}")
    if arr.size:
        lo, hi = arr.min(), arr.max()
        if lo < 0 or int(hi) >= (1 << bits):
            raise ValueError(
                f"genes must lie in [0, 2**{bits}) = [0, {(1 << bits) - 1}]; got values in [{lo}, {hi}]"
            )
    one = arr.ndim == 1
    values = np.atleast_2d(arr).astype(np.int64)
    gray = values ^ (values >> 1)
    shifts = np.arange(bits - 1, -1, -1, dtype=np.int64)
    out = ((gray[:, :, None] >> shifts) & 1).astype(bool)
    out = out.reshape(values.shape[0], values.shape[1] * bits)
    return out[0] if one else out


def gray_decode(genome: np.ndarray, bits: int) -> np.ndarray:
    """Decode Gray-coded chromosomes (most significant bit first per gene) to integer genes.

    Args:
        genome: bool (or 0/1 integer) array of shape ``(n_pop, n_genes * bits)``, or
            ``(n_genes * bits,)`` for one individual.
        bits: bits per gene, in [1, 62].

    Returns:
        int64 array of shape ``(n_pop, n_genes)`` (or ``(n_genes,)`` for 1-D input) with values in
        ``[0, 2**bits)``.

    Raises:
        ValueError: if ``bits`` is out of range, the length is not a multiple of ``bits``, or the
            array holds values other than 0 and 1.
    """
    bits = _check_bits(bits)
    arr = np.asarray(genome)
    if arr.ndim not in (1, 2):
        raise ValueError(
            f"genome must have shape (n_pop, n_genes * bits) or (n_genes * bits,); got shape {arr.shape}"
        )
    if arr.shape[-1] % bits:
        raise ValueError(
            f"genome length must be a multiple of bits={bits}; got length {arr.shape[-1]}"
        )
    if arr.dtype != bool:
        if not (np.issubdtype(arr.dtype, np.integer) or np.issubdtype(arr.dtype, np.floating)):
            raise ValueError(f"genome must be a boolean array; got dtype {arr.dtype}")
        if arr.size and not np.all((arr == 0) | (arr == 1)):
            raise ValueError("genome must hold only 0/1 (or False/True) values")
    one = arr.ndim == 1
    b = np.atleast_2d(arr).astype(np.int64)
    n_pop, length = b.shape
    b = b.reshape(n_pop, length // bits, bits)
    shifts = np.arange(bits - 1, -1, -1, dtype=np.int64)
    gray = np.bitwise_or.reduce(b << shifts, axis=2) if bits > 1 else b[:, :, 0]
    values = gray.copy()
    step = 1
    while step < bits:
        values ^= values >> step
        step <<= 1
    return values[0] if one else values


def random_genomes(n: int, length: int, rng: np.random.Generator) -> np.ndarray:
    """Draw ``n`` uniformly random chromosomes of ``length`` bits.

    Args:
        n: number of individuals (>= 0).
        length: bits per chromosome (>= 1).
        rng: the generator to draw from.

    Returns:
        bool array of shape ``(n, length)``, each bit independently True with probability 1/2.
    """
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 0:
        raise ValueError(f"n must be an integer >= 0; got {n!r}")
    if isinstance(length, bool) or not isinstance(length, int | np.integer) or length < 1:
        raise ValueError(f"length must be an integer >= 1; got {length!r}")
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator; got {type(rng).__name__}")
    return rng.integers(0, 2, size=(int(n), int(length)), dtype=np.uint8).astype(bool)
