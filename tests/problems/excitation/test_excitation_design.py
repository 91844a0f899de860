"""The excitation search space: limits, the gene codec, the sum-of-sines motion."""

from __future__ import annotations

import math

import numpy as np
import pytest

from problems.excitation.design import ExcitationLimits, SineCodec, SineExcitation

LIMITS = ExcitationLimits(duration=4.0, dt=0.1, terms=2, max_angle=0.4, max_yaw=0.2)


def test_gene_extremes_map_to_the_range_ends():
    codec = SineCodec(LIMITS, bits=4)
    assert codec.n_genes == 18
    low = codec.excitation(np.zeros(18, dtype=np.int64))
    high = codec.excitation(np.full(18, 15))
    np.testing.assert_array_equal(low.amplitudes, 0.0)
    np.testing.assert_allclose(high.amplitudes, [[0.4, 0.4], [0.4, 0.4], [0.2, 0.2]])
    np.testing.assert_allclose(low.frequencies, 0.1)
    np.testing.assert_allclose(high.frequencies, 1.0)
    np.testing.assert_array_equal(low.phases, 0.0)
    np.testing.assert_allclose(high.phases, 2 * math.pi * 15 / 16)


def test_gene_order_is_angle_then_term_then_amplitude_frequency_phase():
    codec = SineCodec(LIMITS, bits=4)
    genes = np.zeros(18, dtype=np.int64)
    genes[3 * 2 * 1 + 3 * 1 + 1] = 15  # theta, second term, frequency
    e = codec.excitation(genes)
    expected = np.full((3, 2), 0.1)
    expected[1, 1] = 1.0
    np.testing.assert_allclose(e.frequencies, expected)


def test_encode_then_decode_is_within_one_quantisation_step():
    codec = SineCodec(LIMITS, bits=12)
    rng = np.random.default_rng(0)
    e = SineExcitation(
        rng.uniform(0, 0.2, (3, 2)),
        rng.uniform(0.1, 1.0, (3, 2)),
        rng.uniform(0, 6, (3, 2)),
        4.0,
        0.1,
    )
    back = codec.excitation(codec.encode(e))
    step = 1 / 4095
    assert np.max(np.abs(back.amplitudes - e.amplitudes)) <= 0.4 * step
    assert np.max(np.abs(back.frequencies - e.frequencies)) <= 0.9 * step
    assert np.max(np.abs(back.phases - e.phases)) <= 2 * math.pi / 4096


def test_motion_is_the_sum_of_sines_and_its_derivatives():
    a = np.array([[0.1, 0.05], [0.2, 0.0], [0.03, 0.01]])
    f = np.array([[0.3, 0.7], [0.5, 0.2], [0.1, 0.9]])
    p = np.array([[0.0, 1.0], [2.0, 0.5], [0.3, 0.0]])
    e = SineExcitation(a, f, p, 4.0, 0.1)
    t = np.arange(41) * 0.1
    q, dq, ddq = e.motion()
    w = 2 * math.pi * f
    arg = w[None] * t[:, None, None] + p[None]
    np.testing.assert_allclose(q, (a * np.sin(arg)).sum(axis=2), atol=1e-15)
    np.testing.assert_allclose(dq, (a * w * np.cos(arg)).sum(axis=2), atol=1e-14)
    np.testing.assert_allclose(ddq, -(a * w**2 * np.sin(arg)).sum(axis=2), atol=1e-13)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"dt": 0}, r"ExcitationLimits.dt must be a positive finite number; got 0"),
        ({"terms": 9}, r"terms must be an integer in \[1, 8\]; got 9"),
        ({"min_frequency": 2.0}, r"min_frequency \(2 Hz\) must be below max_frequency \(1 Hz\)"),
        ({"max_angle": 1.6}, r"max_angle must be below pi/2"),
        ({"dt": 20.0}, r"dt \(20 s\) must be shorter than the duration \(10 s\)"),
    ],
)
def test_bad_limits_name_the_field(kwargs, message):
    with pytest.raises(ValueError, match=message):
        ExcitationLimits(**kwargs)


def test_codec_refuses_genes_of_the_wrong_shape_or_range():
    codec = SineCodec(LIMITS, bits=4)
    with pytest.raises(ValueError, match=r"shape \(batch, 18\)"):
        codec.decode(np.zeros((2, 17), dtype=np.int64))
    with pytest.raises(ValueError, match=r"integers in \[0, 15\]"):
        codec.decode(np.full((1, 18), 16))
