"""The figure of a designed flight against the vehicle's limits (``excitation.png``).

Three panels over time: the angles with the |phi|, |theta| limit (and psi's, without a yaw
ramp), the rates with their limits, and the four rotors' squared speeds at the altitude-hold
thrust in units of the hover value, which must stay >= 0 (and below the speed limit, if any):
what a pilot or a flight controller checks before flying it.
"""

from __future__ import annotations

from pathlib import Path

from experiments._results import atomic_write_figure

__all__ = ["write_excitation_figure"]


def write_excitation_figure(excitation, limits, vehicle, path: Path) -> Path:
    """Draw ``excitation`` (a :class:`~problems.excitation.design.SineExcitation`) against
    ``limits`` (:class:`~problems.excitation.design.ExcitationLimits`) for ``vehicle`` and
    write the PNG to ``path`` atomically."""
    from matplotlib.figure import Figure

    from problems.excitation.flyability import flyability

    t = excitation.times()
    q, dq, ddq = excitation.motion()
    rotors = flyability(q, dq, ddq, vehicle.params, vehicle.mixer, vehicle.max_rotor_speed)
    hover = vehicle.params.mass * vehicle.params.gravity / (4.0 * vehicle.mixer.thrust_factor)
    fig = Figure(figsize=(10, 8), layout="constrained")
    names = ("phi", "theta", "psi")
    ax = fig.add_subplot(3, 1, 1)
    for i, name in enumerate(names):
        ax.plot(t, q[:, i], label=name)
    for sign in (-1, 1):
        ax.axhline(sign * limits.max_angle, color="k", ls="--", lw=0.8)
        if not excitation.yaw_rate:
            ax.axhline(sign * limits.max_yaw, color="tab:green", ls=":", lw=0.8)
    ax.set_ylabel("angle [rad]")
    ax.set_title("angles; dashed: |phi|, |theta| limit, dotted: |psi| limit")
    ax.legend(loc="upper right", ncol=3)
    ax = fig.add_subplot(3, 1, 2)
    for i, name in enumerate(names):
        ax.plot(t, dq[:, i], label=f"d{name}")
    for sign in (-1, 1):
        ax.axhline(sign * limits.max_rate, color="k", ls="--", lw=0.8)
        ax.axhline(sign * limits.max_yaw_rate, color="tab:green", ls=":", lw=0.8)
    ax.set_ylabel("rate [rad/s]")
    ax.set_title("rates; dashed: roll and pitch rate limit, dotted: yaw rate limit")
    ax.legend(loc="upper right", ncol=3)
    ax = fig.add_subplot(3, 1, 3)
    for k in range(4):
        ax.plot(t, rotors.squared_speeds[:, k] / hover, label=f"rotor {k + 1}")
    ax.axhline(0.0, color="r", ls="--", lw=0.8)
    if vehicle.max_rotor_speed is not None:
        ax.axhline(vehicle.max_rotor_speed**2 / hover, color="r", ls="--", lw=0.8)
    ax.set_ylabel("w^2 / hover w^2")
    ax.set_xlabel("t [s]")
    ax.set_title(
        f"rotors at the altitude-hold thrust ({100 * rotors.fraction:.1f} % of samples flyable; "
        "red: the limits)"
    )
    ax.legend(loc="upper right", ncol=4)
    return atomic_write_figure(fig, Path(path))
