"""Figures of an identification run: the paper's Figs. 6-10 and convergence curves.

* ``partitions.png``: the identified fuzzy partitions of every entry's inputs, over the
  coordinate's training range (the paper's Figs. 6-9);
* ``torque_error.png``: the torque identification error of each coordinate over time (Fig. 10);
* ``inertia_entries.png``: every inertia-matrix entry along the trajectory, identified (and true,
  when the truth is known);
* ``inertia_error.png`` (truth known): ``|D_ij - J_ij|`` over the (phi, theta) grid of the data's
  support, as a percentage of ``max |J|``, with the training samples;
* ``convergence.png``: the best value of the first objective per generation (min over islands):
  the training MSE for the paper's method, the selection-part MSE for the generalising one.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from experiments._results import atomic_write_figure

__all__ = ["write_figures"]

_NAMES = ("phi", "theta", "psi")


def write_figures(model, data, history, out: Path, params=None, objective="mse") -> list[Path]:
    """Write the figures for ``model`` identified on ``data`` (a data-set DataFrame).

    ``params`` are the true physical parameters (None: unknown, no truth is drawn);
    ``objective`` the GA objective whose convergence is drawn.
    """
    from matplotlib.figure import Figure

    from problems.quadrotor.physics import dataset_arrays, inertia_matrix

    out = Path(out)
    paths = []
    t, q, dq, ddq, tau = dataset_arrays(data)

    # partitions (Figs. 6-9)
    parts = [(e.name, i) for e in model.entries for i in e.inputs]
    ncol = 3
    nrow = max(1, -(-len(parts) // ncol))
    fig = Figure(figsize=(4 * ncol, 2.6 * nrow))
    x = np.linspace(0.0, 1.0, 401)
    for k, ((name, coord), b) in enumerate(zip(parts, model.breakpoints, strict=True)):
        ax = fig.add_subplot(nrow, ncol, k + 1)
        lo, hi = model.ranges[coord]
        mu, _ = model.family.partition(x, b)  # the model's own family (Zadeh or B-spline)
        ax.plot(lo + x * (hi - lo), mu)
        ax.set_title(f"{name}: {model.family.spec} partition of {_NAMES[coord]}")
        ax.set_xlabel(f"{_NAMES[coord]} (rad)")
        ax.set_ylim(-0.05, 1.05)
    fig.tight_layout()
    paths.append(atomic_write_figure(fig, out / "partitions.png"))

    # torque identification error (Fig. 10)
    err = model.torque(q, dq, ddq) - tau
    fig = Figure(figsize=(7, 4))
    ax = fig.add_subplot(1, 1, 1)
    for j, name in enumerate(_NAMES):
        ax.plot(t, err[:, j], label=f"tau_{name}")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("identified - measured torque (Nm)")
    ax.set_title(f"torque identification error (max |e| = {np.abs(err).max():.2e} Nm)")
    ax.legend()
    fig.tight_layout()
    paths.append(atomic_write_figure(fig, out / "torque_error.png"))

    # inertia entries against the truth
    J = model.inertia_matrix(q)
    J_true = inertia_matrix(q, params) if params is not None else None
    fig = Figure(figsize=(10, 6))
    for k, (r, s) in enumerate([(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)]):
        ax = fig.add_subplot(2, 3, k + 1)
        if J_true is not None:
            ax.plot(t, J_true[:, r, s], "k-", label="true")
        ax.plot(t, J[:, r, s], "--", label="identified")
        ax.set_title(f"D{r + 1}{s + 1}")
        ax.set_xlabel("t (s)")
        if k == 0:
            ax.legend()
    fig.tight_layout()
    paths.append(atomic_write_figure(fig, out / "inertia_entries.png"))

    if params is not None:
        paths.append(_inertia_error_figure(model, data, params, q, out))

    # convergence
    column = f"best_{objective}"
    if history is not None and column in history:
        per_gen = history.groupby("generation")[column].min()
        fig = Figure(figsize=(6, 4))
        ax = fig.add_subplot(1, 1, 1)
        ax.semilogy(per_gen.index, per_gen.to_numpy(), "-o", ms=3)
        if objective == "mse":
            ax.axhline(5e-7, color="grey", ls=":", label="paper: MSE ~ 5e-7")
            ax.legend()
        ax.set_xlabel("generation")
        ax.set_ylabel(f"best {objective} of the population (Nm^2)")
        fig.tight_layout()
        paths.append(atomic_write_figure(fig, out / "convergence.png"))
    return paths


def _inertia_error_figure(model, data, params, q, out: Path) -> Path:
    """``|D - J| / max |J|`` per entry over the (phi, theta) grid of the data's support."""
    from matplotlib.figure import Figure

    from problems.quadrotor.assessment import ENTRY_INDICES, inertia_grid
    from problems.quadrotor.physics import inertia_matrix

    grid = inertia_grid(data)
    D = model.inertia_matrix(grid.q)
    J = inertia_matrix(grid.q, params)
    scale = float(np.max(np.abs(J)))
    fig = Figure(figsize=(12, 7))
    for k, (name, (r, s)) in enumerate(ENTRY_INDICES.items()):
        ax = fig.add_subplot(2, 3, k + 1)
        err = np.full(grid.on_support.shape, np.nan)
        err[grid.on_support] = 100.0 * np.abs(D[:, r, s] - J[:, r, s]) / scale
        mesh = ax.pcolormesh(grid.phi, grid.theta, err.T, shading="nearest", cmap="viridis")
        ax.plot(q[:, 0], q[:, 1], ",", color="white", alpha=0.5)
        fig.colorbar(mesh, ax=ax, label="% of max |J|")
        ax.set_title(f"{name}: max {np.nanmax(err):.2f} %")
        ax.set_xlabel("phi (rad)")
        ax.set_ylabel("theta (rad)")
    fig.tight_layout()
    return atomic_write_figure(fig, out / "inertia_error.png")
