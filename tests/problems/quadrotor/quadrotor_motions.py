"""Test motions of the quadrotor tests, importable by name from any test module.

(``from conftest import ...`` would take whichever ``conftest`` module pytest imported first,
which depends on the order of the test paths on the command line.)
"""

import numpy as np

from problems.quadrotor.physics.model import QuadrotorParams, inverse_dynamics

#: unequal principal inertias: every entry of J(q) varies and D23 is non-zero
UNEQUAL = QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9)


def sum_of_sines_motion(n=150, seed=0, params=UNEQUAL):
    """Smooth sum-of-sines attitude over +-0.5 rad with exact torques (well conditioned)."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 6, n)
    amp = rng.uniform(0.15, 0.3, (3, 2))
    w = 2 * np.pi * rng.uniform(0.2, 0.8, (3, 2))
    ph = rng.uniform(0, 2 * np.pi, (3, 2))
    arg = w[None] * t[:, None, None] + ph[None]
    q = (amp * np.sin(arg)).sum(-1)
    dq = (amp * w * np.cos(arg)).sum(-1)
    ddq = (-amp * w**2 * np.sin(arg)).sum(-1)
    return q, dq, ddq, inverse_dynamics(q, dq, ddq, params)
