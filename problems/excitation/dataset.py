"""The data set of an excitation: the same table ``experiments.simulate`` writes.

One function, used by ``experiments.design_excitation`` (the designed flight) and by
``experiments.simulate --excitation-params`` (the same flight from the saved parameters), so
both write the same rows and the same ``attrs["simulation"]`` (trajectory ``"excitation"``
with the amplitudes, frequencies and phases, and a nonzero yaw rate, as its options).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from problems.excitation.design import SineExcitation
from problems.quadrotor.physics import QuadrotorParams, simulate_dataset

__all__ = ["excitation_dataset"]


def excitation_dataset(
    excitation: SineExcitation,
    params: QuadrotorParams | None = None,
    noise: float = 0.0,
    seed: int | np.random.SeedSequence | np.random.Generator | None = None,
    dt: float | None = None,
    duration: float | None = None,
) -> pd.DataFrame:
    """Simulate ``excitation`` (:func:`problems.quadrotor.physics.data.simulate_dataset`).

    Args:
        excitation: the sum of sines; its ``dt`` and ``duration`` unless overridden.
        params: the rigid body (default: the paper's).
        noise, seed: torque measurement noise and its seed, as in ``simulate_dataset``.
        dt, duration: override the excitation's sampling and length.
    """
    return simulate_dataset(
        "excitation",
        dt=excitation.dt if dt is None else dt,
        duration=excitation.duration if duration is None else duration,
        params=params,
        noise=noise,
        seed=seed,
        amplitudes=excitation.amplitudes.tolist(),
        frequencies=excitation.frequencies.tolist(),
        phases=excitation.phases.tolist(),
        # only a ramp is recorded, so data sets without one keep their former attrs
        **({"yaw_rate": excitation.yaw_rate} if excitation.yaw_rate else {}),
    )
