"""The quadrotor itself: its dynamics, flights, data sets, flight logs and their derivatives.

The first stage of :mod:`problems.quadrotor`: it imports nothing else of the package.

- :mod:`.model`: the ground truth ``J = W^T I W``, Christoffel symbols, Euler-Lagrange torques,
  body torques, thrust and rotor speeds;
- :mod:`.payloads`: payloads that make ``J(q)`` no rigid body's (a world-levelled gimbal, a
  battery on a sprung rail);
- :mod:`.trajectory`: the paper's crackle profile, rest-to-rest and excitation flights;
- :mod:`.data`: the 13-column data set (simulated, saved, loaded, validated, digested);
- :mod:`.flightlog`: flight logs (angles or quaternions, rates, torques or rotor speeds) to a
  data set and back;
- :mod:`.log_checks`: a flight log's plausibility (size, units, wrapping, gaps, rotor speeds);
- :mod:`.derivatives`: rates and accelerations estimated from noisy angles;
- :mod:`.option_text`: ``KIND[:key=value,...]`` option texts.
"""

from problems.quadrotor.physics.data import (
    COLUMNS,
    PAPER_DT,
    TORQUE_COLUMNS,
    DatasetError,
    data_digest,
    dataset_arrays,
    load_dataset,
    read_table,
    save_dataset,
    simulate_dataset,
    simulation_params,
    validate_dataset,
)
from problems.quadrotor.physics.derivatives import (
    DERIVATIVE_METHODS,
    DerivativeSettings,
    parse_derivatives,
)
from problems.quadrotor.physics.flightlog import (
    LAYOUTS,
    DerivedLog,
    Mixer,
    derive_log,
    is_dataset,
    log_to_dataset,
    to_log_form,
)
from problems.quadrotor.physics.model import (
    QuadrotorParams,
    body_torques,
    euler_lagrange_torques,
    inertia_matrix,
    inverse_dynamics,
    rotor_speeds,
)
from problems.quadrotor.physics.option_text import parse_option_text
from problems.quadrotor.physics.trajectory import (
    TRAJECTORIES,
    ExcitationTrajectory,
    FlatOutputTrajectory,
    excitation_trajectory,
    finite_number,
    make_trajectory,
    positive_number,
    sample_times,
)

__all__ = [
    "PAPER_DT",
    "COLUMNS",
    "DERIVATIVE_METHODS",
    "LAYOUTS",
    "TORQUE_COLUMNS",
    "TRAJECTORIES",
    "DatasetError",
    "DerivativeSettings",
    "DerivedLog",
    "ExcitationTrajectory",
    "FlatOutputTrajectory",
    "Mixer",
    "QuadrotorParams",
    "body_torques",
    "data_digest",
    "dataset_arrays",
    "derive_log",
    "euler_lagrange_torques",
    "excitation_trajectory",
    "finite_number",
    "inertia_matrix",
    "inverse_dynamics",
    "is_dataset",
    "load_dataset",
    "log_to_dataset",
    "make_trajectory",
    "parse_derivatives",
    "parse_option_text",
    "positive_number",
    "read_table",
    "rotor_speeds",
    "sample_times",
    "save_dataset",
    "simulate_dataset",
    "simulation_params",
    "to_log_form",
    "validate_dataset",
]
