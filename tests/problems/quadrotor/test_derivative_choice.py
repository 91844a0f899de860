"""The automatic derivative choice, the noise floor, and one model from either form of a log."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from problems.quadrotor.assessment import torque_errors
from problems.quadrotor.derivative_choice import (
    NOISE_FLOOR_FACTOR,
    choose_derivatives,
    noise_summary,
    prepare_log,
)
from problems.quadrotor.fuzzy.genes import uniform_genes
from problems.quadrotor.physics.data import TORQUE_COLUMNS, simulate_dataset
from problems.quadrotor.physics.derivatives import DerivativeSettings
from problems.quadrotor.physics.flightlog import to_log_form
from problems.quadrotor.physics.model import QuadrotorParams
from problems.quadrotor.scoring.generalising import SplitData, evaluate_generalising, refit_model
from problems.quadrotor.scoring.holdout import HoldoutSplit
from problems.quadrotor.solve.regularisation import Regulariser

UNEQUAL = QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9)
TORQUE_NOISE = 0.03  # about 1 % of the torque RMS


@pytest.fixture(scope="module")
def noisy_flight():
    """12 s at 100 Hz with 1 % torque noise, and the exact later window 12.5-16 s."""
    flight = simulate_dataset(
        "excitation", dt=0.01, duration=12.0, params=UNEQUAL, noise=TORQUE_NOISE, seed=5
    )
    exact = simulate_dataset("excitation", dt=0.01, duration=16.0, params=UNEQUAL)
    return flight, exact[exact.t >= 12.5].reset_index(drop=True)


def test_the_choice_avoids_both_too_short_and_too_long_windows(noisy_flight):
    flight, _ = noisy_flight
    log = to_log_form(flight, angle_noise=1e-3, seed=5)
    short, good, long = (DerivativeSettings("savgol", window=w, order=5) for w in (11, 61, 301))
    choice = choose_derivatives(log, max_samples=300, candidates=[short, good, long])
    assert choice.settings == good
    assert choice.chosen_by == "cross-validation"
    scores = choice.scores
    assert scores[good.spec()] < 0.5 * min(scores[short.spec()], scores[long.spec()])


def test_noise_floor_recovers_the_simulated_noise(noisy_flight):
    flight, _ = noisy_flight
    log = to_log_form(flight, angle_noise=1e-3, seed=5)
    setting = DerivativeSettings("savgol", window=61, order=5)
    dataset, choice, noise = prepare_log(log, setting, max_samples=300)
    assert choice.chosen_by == "given" and len(dataset) <= 300
    assert_allclose(noise.angle_std, 1e-3, rtol=0.1)
    assert_allclose(noise.torque_std, TORQUE_NOISE, rtol=0.1)
    tau = dataset[list(TORQUE_COLUMNS)].to_numpy()
    expected = np.sqrt(3 * TORQUE_NOISE**2 / np.mean(np.sum(tau**2, axis=1)))
    assert_allclose(noise.relative_rms, expected, rtol=0.1)


def _model(dataset, genes):
    data = SplitData(
        dataset.t.to_numpy(),
        *(dataset[c].to_numpy() for c in (["phi", "theta", "psi"], ["dphi", "dtheta", "dpsi"])),
        dataset[["ddphi", "ddtheta", "ddpsi"]].to_numpy(),
        dataset[list(TORQUE_COLUMNS)].to_numpy(),
        HoldoutSplit(),
        Regulariser("smooth"),
    )
    ev = evaluate_generalising(genes, data, refine=False)
    return refit_model(genes, data, ev.regularisation)


def test_quaternions_and_rotor_speeds_give_the_same_model(noisy_flight):
    flight, test = noisy_flight
    kw = {"angle_noise": 1e-3, "seed": 5, "params": UNEQUAL}
    euler_log = to_log_form(flight, **kw)
    quat_log = to_log_form(flight, quaternions=True, rotor_speeds=True, **kw)
    assert {"qw", "w1"} <= set(quat_log.columns) and "phi" not in quat_log.columns
    cands = [DerivativeSettings("savgol", window=w, order=5) for w in (31, 61, 121)]
    a = choose_derivatives(euler_log, max_samples=300, candidates=cands)
    b = choose_derivatives(quat_log, max_samples=300, candidates=cands)
    assert a.settings == b.settings
    ds_a, _, _ = prepare_log(euler_log, a.settings, max_samples=300)
    ds_b, _, _ = prepare_log(quat_log, b.settings, max_samples=300)
    assert_allclose(
        ds_b.drop(columns=list(TORQUE_COLUMNS)), ds_a.drop(columns=list(TORQUE_COLUMNS)), atol=1e-9
    )
    # the torques differ only by W(q)^T evaluated at the smoothed instead of the exact attitude
    tau_a, tau_b = ds_a[list(TORQUE_COLUMNS)].to_numpy(), ds_b[list(TORQUE_COLUMNS)].to_numpy()
    assert np.linalg.norm(tau_b - tau_a) < 1e-3 * np.linalg.norm(tau_a)
    rng = np.random.default_rng(0)
    for genes in (uniform_genes(6, 5), rng.integers(1, 65536, 24)):
        model_a, model_b = _model(ds_a, genes), _model(ds_b, genes)
        ea, eb = torque_errors(model_a, test), torque_errors(model_b, test)
        assert abs(ea.relative_rms - eb.relative_rms) < 1e-3
        pred_a = model_a.torque(
            *(
                test[c].to_numpy()
                for c in (
                    ["phi", "theta", "psi"],
                    ["dphi", "dtheta", "dpsi"],
                    ["ddphi", "ddtheta", "ddpsi"],
                )
            )
        )
        pred_b = model_b.torque(
            *(
                test[c].to_numpy()
                for c in (
                    ["phi", "theta", "psi"],
                    ["dphi", "dtheta", "dpsi"],
                    ["ddphi", "ddtheta", "ddpsi"],
                )
            )
        )
        assert np.linalg.norm(pred_b - pred_a) < 2e-3 * np.linalg.norm(pred_a)


def test_the_noise_summary_compares_the_held_out_error_with_the_floor():
    noise = {"angle_std": [1e-3] * 3, "torque_std": [1e-2] * 3, "relative_rms": 0.02}
    at = noise_summary(noise, {"relative_rms": 0.02 * NOISE_FLOOR_FACTOR})
    assert at["reached"] and at["held_out_over_floor"] == pytest.approx(NOISE_FLOOR_FACTOR)
    above = noise_summary(noise, {"relative_rms": 0.03})
    assert not above["reached"] and above["held_out_over_floor"] == pytest.approx(1.5)
    assert above["torque_std"] == noise["torque_std"] and "reached" not in noise  # a copy
    paper = noise_summary(noise, None)  # the paper's method has no held-out error
    assert paper["held_out_over_floor"] is None and not paper["reached"]
    assert (
        noise_summary({**noise, "relative_rms": 0.0}, {"relative_rms": 0.0})["held_out_over_floor"]
        is None
    )
    assert noise_summary(None, {"relative_rms": 0.02}) is None
