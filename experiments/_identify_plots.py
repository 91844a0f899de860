"""Figures of an identification run: the paper's Figs. 6-10 and convergence curves.

* ``partitions.png``: the identified fuzzy partitions of every entry's inputs, over the
  coordinate's training range (the paper's Figs. 6-9);
* ``torque_error.png``: the torque identification error of each coordinate over time (Fig. 10);
* ``inertia_entries.png``: every inertia-matrix entry along the trajectory, identified and true;
* ``convergence.png``: the best MSE of the population per generation (min over islands).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from experiments._results import atomic_write_figure

__all__ = ["write_figures"]

_NAMES = ("phi", "theta", "psi")


def write_figures(model, data, history, out: Path, params=None) -> list[Path]:
    """Write the figures for ``model`` identified on ``data`` (a data-set DataFrame)."""
    from matplotlib.figure import Figure

    from problems.quadrotor.data import dataset_arrays
    from problems.quadrotor.fuzzy import partition
    from problems.quadrotor.model import inertia_matrix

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
        mu, _ = partition(x, b)
        ax.plot(lo + x * (hi - lo), mu)
        ax.set_title(f"{name}: partition of {_NAMES[coord]}")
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
    J_true = inertia_matrix(q, params) if params is not None else inertia_matrix(q)
    fig = Figure(figsize=(10, 6))
    for k, (r, s) in enumerate([(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)]):
        ax = fig.add_subplot(2, 3, k + 1)
        ax.plot(t, J_true[:, r, s], "k-", label="true")
        ax.plot(t, J[:, r, s], "--", label="identified")
        ax.set_title(f"D{r + 1}{s + 1}")
        ax.set_xlabel("t (s)")
        if k == 0:
            ax.legend()
    fig.tight_layout()
    paths.append(atomic_write_figure(fig, out / "inertia_entries.png"))

    # convergence
    if history is not None and "best_mse" in history:
        per_gen = history.groupby("generation")["best_mse"].min()
        fig = Figure(figsize=(6, 4))
        ax = fig.add_subplot(1, 1, 1)
        ax.semilogy(per_gen.index, per_gen.to_numpy(), "-o", ms=3)
        ax.axhline(5e-7, color="grey", ls=":", label="paper: MSE ~ 5e-7")
        ax.set_xlabel("generation")
        ax.set_ylabel("best MSE of the population (Nm^2)")
        ax.legend()
        fig.tight_layout()
        paths.append(atomic_write_figure(fig, out / "convergence.png"))
    return paths
