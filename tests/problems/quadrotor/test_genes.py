"""The gene codec: decoding to partition parameters, encoding refined ones."""

import numpy as np
import pytest

from problems.quadrotor.fuzzy.genes import GENE_MAX, decode_genes, encode_groups
from problems.quadrotor.fuzzy.partitions import breakpoints


def test_decode_paper_chromosome_gives_paper_breakpoints(paper_chromosome):
    genes, paper_b = paper_chromosome
    groups = decode_genes(genes)
    assert len(groups) == 6
    for a, expected in zip(groups, paper_b, strict=True):
        np.testing.assert_allclose(breakpoints(a), expected, atol=5e-5)


@pytest.mark.parametrize(
    ("genes", "word"),
    [
        (np.full(24, 65536), r"\[0, 65535\]"),
        (np.full(24, -1), r"\[0, 65535\]"),
        (np.full(23, 5), "multiple of K - 1"),
        (np.full(24, 0.5), "integers"),
        (np.ones((2, 24), dtype=int), "shape"),
    ],
)
def test_decode_rejects_bad_genes(genes, word):
    with pytest.raises(ValueError, match=word):
        decode_genes(genes)


def test_encode_round_trip_keeps_breakpoints():
    rng = np.random.default_rng(0)
    groups = [rng.uniform(0.01, 3.0, 4) for _ in range(6)]
    genes = encode_groups(groups)
    assert genes.dtype == np.int64 and genes.max() == GENE_MAX and genes.min() >= 0
    for a, back in zip(groups, decode_genes(genes), strict=True):
        np.testing.assert_allclose(breakpoints(back), breakpoints(a), atol=2e-5)
