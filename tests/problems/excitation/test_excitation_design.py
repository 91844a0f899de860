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


RAMP = ExcitationLimits(
    duration=4.0, dt=0.1, terms=2, max_angle=0.4, max_yaw=0.2, max_yaw_rate=3.0, yaw_ramp=True
)


def test_the_ramp_is_one_more_gene_at_the_end_mapped_to_zero_to_the_yaw_rate_limit():
    codec = SineCodec(RAMP, bits=4)
    assert (codec.n_sine_genes, codec.n_genes) == (18, 19)
    genes = np.zeros((3, 19), dtype=np.int64)
    genes[:, -1] = [0, 5, 15]
    np.testing.assert_allclose(codec.yaw_rates(genes), [0.0, 3.0 * 5 / 15, 3.0])
    assert codec.excitation(genes[2]).yaw_rate == 3.0
    # the sine genes decode as without the ramp
    plain = SineCodec(LIMITS, bits=4)
    sines = np.random.default_rng(1).integers(0, 16, (4, 18))
    with_ramp = np.column_stack([sines, [0, 3, 9, 15]])
    for ours, theirs in zip(codec.decode(with_ramp), plain.decode(sines), strict=True):
        np.testing.assert_array_equal(ours, theirs)
    np.testing.assert_array_equal(plain.yaw_rates(sines), 0.0)


def test_encode_decode_round_trip_keeps_the_yaw_rate():
    codec = SineCodec(RAMP, bits=12)
    e = SineExcitation(
        np.full((3, 2), 0.1), np.full((3, 2), 0.5), np.zeros((3, 2)), 4.0, 0.1, yaw_rate=1.7
    )
    back = codec.excitation(codec.encode(e))
    assert abs(back.yaw_rate - 1.7) <= 0.5 * 3.0 / 4095
    with pytest.raises(ValueError, match=r"yaw_rate 1.7 rad/s; the codec has no ramp gene"):
        SineCodec(LIMITS).encode(e)


def test_the_yaw_rate_limit_defaults_and_rate_limits_are_per_angle():
    assert ExcitationLimits(max_rate=1.5).max_yaw_rate == 1.5  # the former limit, no ramp
    assert ExcitationLimits(yaw_ramp=True).max_yaw_rate == pytest.approx(200 * math.pi / 180)
    np.testing.assert_array_equal(RAMP.rate_limits, [2.0, 2.0, 3.0])


def test_the_ramp_motion_is_the_sines_plus_r_t():
    e = SineExcitation(np.full((3, 1), 0.1), np.full((3, 1), 0.5), np.zeros((3, 1)), 4.0, 0.1, 2.0)
    q, dq, ddq = e.motion()
    t = np.arange(41) * 0.1
    np.testing.assert_allclose(e.yaw_ramp(), 2.0 * t, atol=1e-15)
    np.testing.assert_allclose(q[:, 2], 0.1 * np.sin(np.pi * t) + 2.0 * t, atol=1e-14)
    np.testing.assert_allclose(dq[:, 2], 0.1 * np.pi * np.cos(np.pi * t) + 2.0, atol=1e-14)
    np.testing.assert_allclose(ddq[:, 2], -0.1 * np.pi**2 * np.sin(np.pi * t), atol=1e-13)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"max_yaw_rate": 0.0}, r"ExcitationLimits.max_yaw_rate must be a positive finite number"),
        ({"max_yaw_rate": "3"}, r"ExcitationLimits.max_yaw_rate must be a positive finite number"),
        ({"yaw_ramp": "yes"}, r"ExcitationLimits.yaw_ramp must be True or False; got 'yes'"),
    ],
)
def test_bad_yaw_limits_name_the_field(kwargs, message):
    with pytest.raises(ValueError, match=message):
        ExcitationLimits(**kwargs)


def test_a_bad_yaw_rate_of_an_excitation_is_named():
    with pytest.raises(ValueError, match=r"SineExcitation.yaw_rate must be a finite number"):
        SineExcitation(np.ones((3, 1)), np.ones((3, 1)), np.zeros((3, 1)), 4.0, 0.1, np.nan)
