"""The evaluation cache: distinct misses, lookups, and the array round trip of checkpoints."""

from __future__ import annotations

import numpy as np

from evo.cache import EvaluationCache


def test_missing_store_lookup_and_round_trip():
    rng = np.random.default_rng(0)
    genomes = rng.integers(0, 2, (6, 13), dtype=np.uint8)
    genomes[3] = genomes[1]  # a duplicate within the batch
    cache = EvaluationCache(13, 2, 3)
    keys = cache.keys(genomes)
    missing = cache.missing(keys)
    np.testing.assert_array_equal(missing, [0, 1, 2, 4, 5])
    objectives = np.arange(15.0).reshape(5, 3)
    cache.store([keys[i] for i in missing], objectives, None)
    assert len(cache) == 5 and cache.missing(keys).size == 0
    obj, genes, has = cache.lookup(keys)
    np.testing.assert_array_equal(obj[[0, 1, 3]], objectives[[0, 1, 1]])
    assert not has.any()
    more = rng.integers(0, 2, (70, 13), dtype=np.uint8)  # forces the arrays to grow
    more_keys = cache.keys(more)
    new = cache.missing(more_keys)
    refined = np.arange(2 * len(new)).reshape(-1, 2)
    cache.store([more_keys[i] for i in new], np.ones((len(new), 3)), refined)
    back = EvaluationCache.from_arrays(cache.to_arrays(), 13, 2, 3)
    for a, b in zip(back.lookup(keys + more_keys), cache.lookup(keys + more_keys), strict=True):
        np.testing.assert_array_equal(a, b)
    assert back.to_arrays()["cache_keys"].shape == (len(cache), 2)
