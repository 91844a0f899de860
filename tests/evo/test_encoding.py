"""Tests for evo.encoding: Gray code round trips, the one-bit property, validation."""

import numpy as np
import pytest

from evo.encoding import gray_decode, gray_encode, random_genomes


def _reference_gray_bits(value: int, bits: int) -> list[int]:
    """Gray code by the textbook definition: bit k of g is b_k XOR b_{k+1} (pure Python)."""
    binary = [(value >> k) & 1 for k in range(bits - 1, -1, -1)]  # MSB first
    return [binary[0]] + [binary[k - 1] ^ binary[k] for k in range(1, bits)]


@pytest.mark.parametrize("bits", [1, 2, 3, 5, 8, 16])
def test_matches_textbook_gray_code(bits):
    values = np.arange(min(1 << bits, 300))
    enc = gray_encode(values[:, None], bits)
    expected = np.array([_reference_gray_bits(int(v), bits) for v in values], dtype=bool)
    np.testing.assert_array_equal(enc, expected)


@pytest.mark.parametrize("bits", [1, 4, 16, 31, 62])
def test_round_trip_population(bits):
    rng = np.random.default_rng(bits)
    genes = rng.integers(0, 1 << bits, size=(50, 7), dtype=np.int64)
    genes[0, :] = 0
    genes[1, :] = (1 << bits) - 1
    genome = gray_encode(genes, bits)
    assert genome.shape == (50, 7 * bits) and genome.dtype == bool
    np.testing.assert_array_equal(gray_decode(genome, bits), genes)


def test_decode_every_bit_pattern_is_a_bijection():
    bits = 10
    patterns = ((np.arange(1 << bits)[:, None] >> np.arange(bits)) & 1).astype(bool)
    decoded = gray_decode(patterns, bits)[:, 0]
    assert sorted(decoded.tolist()) == list(range(1 << bits))
    np.testing.assert_array_equal(gray_encode(decoded[:, None], bits), patterns)


@pytest.mark.parametrize("bits", [3, 8, 16])
def test_adjacent_integers_differ_in_one_bit(bits):
    values = np.arange(min(1 << bits, 5000))
    enc = gray_encode(values[:, None], bits)
    hamming = np.sum(enc[1:] != enc[:-1], axis=1)
    np.testing.assert_array_equal(hamming, 1)


def test_msb_first_and_gene_order():
    # 3-bit genes 4 (binary 100 -> gray 110) and 1 (001 -> 001)
    enc = gray_encode(np.array([4, 1]), 3)
    np.testing.assert_array_equal(enc, [1, 1, 0, 0, 0, 1])


def test_one_dimensional_input():
    genes = np.array([3, 0, 65535, 12345])
    g = gray_encode(genes, 16)
    assert g.shape == (64,)
    np.testing.assert_array_equal(gray_decode(g, 16), genes)


def test_decode_accepts_01_integers():
    g = gray_encode(np.array([[5, 9]]), 4)
    np.testing.assert_array_equal(gray_decode(g.astype(np.int8), 4), [[5, 9]])


@pytest.mark.parametrize("bits", [0, 63, -1, 2.5, True])
def test_bad_bits(bits):
    with pytest.raises(ValueError, match="bits must be an integer in \\[1, 62\\]"):
        gray_encode(np.array([[1]]), bits)
    with pytest.raises(ValueError, match="bits must be an integer in \\[1, 62\\]"):
        gray_decode(np.zeros((1, 4), dtype=bool), bits)


def test_out_of_range_values():
    with pytest.raises(ValueError, match="genes must lie in"):
        gray_encode(np.array([[0, 16]]), 4)
    with pytest.raises(ValueError, match="genes must lie in"):
        gray_encode(np.array([[-1]]), 4)
    with pytest.raises(ValueError, match="integer array"):
        gray_encode(np.array([[0.5]]), 4)


def test_decode_validation():
    with pytest.raises(ValueError, match="multiple of bits=4"):
        gray_decode(np.zeros((2, 6), dtype=bool), 4)
    with pytest.raises(ValueError, match="only 0/1"):
        gray_decode(np.full((1, 4), 2), 4)


def test_random_genomes_uniform_and_reproducible():
    a = random_genomes(400, 50, np.random.default_rng(1))
    b = random_genomes(400, 50, np.random.default_rng(1))
    assert a.shape == (400, 50) and a.dtype == bool
    np.testing.assert_array_equal(a, b)
    # 20000 fair bits: mean 0.5, sd 0.0035; 5 sd bounds
    assert abs(a.mean() - 0.5) < 0.018
    with pytest.raises(ValueError, match="length must be an integer >= 1"):
        random_genomes(3, 0, np.random.default_rng())
    with pytest.raises(ValueError, match="rng must be a numpy.random.Generator"):
        random_genomes(3, 4, 42)
