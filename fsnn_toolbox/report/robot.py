"""Figures of an identified arm: per-joint torque prediction and friction curves."""

from __future__ import annotations

import os
from typing import Any

import numpy as np

__all__ = ["prediction_figure", "friction_figure", "save_figure"]


def pyplot() -> Any:
    """matplotlib.pyplot on the Agg backend (imported on first use)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def prediction_figure(model: Any, pred: Any) -> Any:
    """Logged torque against the FSNN and linear-friction predictions, one panel per joint.

    Parameters
    ----------
    model : fsnn_toolbox.robot.RobotModel
    pred : fsnn_toolbox.robot.RobotPrediction

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = pyplot()
    nj = len(pred.joint_names)
    fig, axes = plt.subplots(nj, 1, figsize=(8.0, 1.6 * nj + 0.6), sharex=True, squeeze=False)
    f = pred.figures()
    # at most 2500 points a line (a report's SVG stays small); the figures use every sample
    k = np.arange(0, pred.log.n_samples, max(1, pred.log.n_samples // 2500))
    t = pred.log.t[k] - pred.log.t[0]
    for j, ax in enumerate(axes[:, 0]):
        ax.plot(t, pred.log.tau[k, j], color="0.55", lw=0.5, label="logged")
        ax.plot(t, pred.tau["linear"][k, j], color="tab:green", lw=0.8,
                label=f"linear {f['linear']['rel_err_percent'][j]:.1f} %")
        ax.plot(t, pred.tau["fsnn"][k, j], color="tab:red", lw=0.8,
                label=f"FSNN {f['fsnn']['rel_err_percent'][j]:.1f} %")
        ax.set_ylabel(f"{pred.joint_names[j]}\nN m", fontsize=7)
        ax.legend(fontsize=6, loc="upper right", ncol=3)
        ax.tick_params(labelsize=7)
    axes[-1, 0].set_xlabel("time from the first kept sample, s", fontsize=8)
    fig.suptitle(f"{model.name}: joint torque of {pred.log.label}", fontsize=9)
    fig.tight_layout()
    return fig


def friction_figure(model: Any, logs: Any) -> Any:
    """Each joint's friction curve (FSNN, linear) against the fit data's torque left over by the
    rigid-body part of the FSNN model (torque - rigid body - payload), per joint.

    Parameters
    ----------
    model : fsnn_toolbox.robot.RobotModel
    logs : sequence of fsnn_toolbox.robot.RobotLog

    Returns
    -------
    matplotlib.figure.Figure
    """
    from ..robot.idim import RunRegressors

    plt = pyplot()
    nj = model.arm.n_joints
    cols = 3
    rows = (nj + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(9.0, 2.6 * rows), squeeze=False)
    fit = model.fits["fsnn"]
    beta = fit.theta[:model.n_base]
    for j in range(nj):
        ax = axes[j // cols, j % cols]
        vs, rs = [], []
        for lg in logs:
            rr = RunRegressors.build(model.arm, lg, armature=model.armature)
            rigid = rr.W[:, :, list(model.base.index)] @ beta + rr.payload
            vs.append(lg.v[:, j])
            rs.append(lg.tau_filtered[:, j] - rigid[:, j])
        v = np.concatenate(vs)
        r = np.concatenate(rs)
        k = np.linspace(0, v.size - 1, min(v.size, 1500)).astype(int)
        ax.plot(v[k], r[k], ".", ms=1.0, color="0.6", label="data")
        grid = np.linspace(v.min(), v.max(), 401)
        ax.plot(grid, model.friction_curve(j, grid, "linear"), color="tab:green", lw=1.0, label="linear")
        ax.plot(grid, model.friction_curve(j, grid, "fsnn"), color="tab:red", lw=1.0, label="FSNN")
        ax.set_title(model.joint_names[j], fontsize=8)
        ax.set_xlabel("velocity, rad/s", fontsize=7)
        ax.set_ylabel("friction, N m", fontsize=7)
        ax.tick_params(labelsize=7)
        if j == 0:
            ax.legend(fontsize=6)
    for j in range(nj, rows * cols):
        axes[j // cols, j % cols].set_visible(False)
    fig.tight_layout()
    return fig


def save_figure(fig: Any, path: str | os.PathLike[str]) -> None:
    """Write a figure atomically (format from the suffix) and close it.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path : path-like
        ``.svg``, ``.png`` or ``.pdf`` (the suffix names the format).
    """
    from .._files import atomic_write

    fmt = os.fspath(path).rsplit(".", 1)[-1].lower()
    with atomic_write(path, "wb") as fh:
        fig.savefig(fh, format=fmt)
    pyplot().close(fig)
