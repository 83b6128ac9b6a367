"""The PNG figures of an experiment report, drawn from plain tables (see report.py)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from mmm_toolkit.data.sessions import EPISODE_COLUMN
from mmm_toolkit.plots import new_figure, save_png

ARM_COLORS = {
    "mbc": "tab:blue",
    "rule": "tab:orange",
    "true_mbc": "tab:green",
    "best_fixed": "tab:gray",
}


def _color(arm: str) -> str:
    return ARM_COLORS.get(arm, "tab:purple")


def paired_costs(costs: Mapping[str, Sequence[float]], labels: Sequence[str], path: Path) -> Path:
    """Each participant's true cost J per arm, one line per participant across the arms."""
    figure = new_figure(7.0, 4.2)
    axes = figure.subplots()
    arms = list(costs)
    table = np.array([costs[a] for a in arms])
    x = np.arange(len(arms))
    for j in range(table.shape[1]):
        axes.plot(x, table[:, j], color="lightgray", zorder=1)
    for i, arm in enumerate(arms):
        axes.scatter(np.full(table.shape[1], i), table[i], color=_color(arm), zorder=2)
        axes.plot([i - 0.25, i + 0.25], [table[i].mean()] * 2, color="black", linewidth=2)
    axes.set_xticks(x, arms)
    axes.set_ylabel("mean true cost J in session 3")
    axes.set_title(f"{len(labels)} participants; black: the mean")
    return save_png(figure, path)


def variable_means(
    means: Mapping[str, Mapping[str, float]],
    published: Mapping[str, tuple[float, float]],
    path: Path,
) -> Path:
    """The mean of each reported variable per arm (bars), the published MBC and RBC (markers)."""
    variables = list(next(iter(means.values())))
    figure = new_figure(8.0, 4.2)
    axes = figure.subplots()
    width = 0.8 / len(means)
    x = np.arange(len(variables))
    for k, (arm, values) in enumerate(means.items()):
        heights = [values[v] for v in variables]
        axes.bar(x + k * width, heights, width, label=arm, color=_color(arm))
    for v, (mbc, rbc) in published.items():
        if v in variables:
            i = variables.index(v)
            axes.plot(i, mbc, marker="v", color="navy", linestyle="none")
            axes.plot(i + width, rbc, marker="v", color="saddlebrown", linestyle="none")
    axes.axhline(0, color="black", linewidth=0.5)
    axes.set_xticks(x + 0.4 - width / 2, [v.split(".", 1)[1] for v in variables])
    axes.set_ylabel("mean over participants, clipped to [-1, 1]")
    axes.set_title("triangles: the published Table 4, MBC and RBC")
    axes.legend(loc="best", fontsize="small")
    return save_png(figure, path)


def trajectories(
    states: Mapping[str, pd.DataFrame],
    inputs: Mapping[str, pd.DataFrame],
    groups: Sequence[tuple[str, Sequence[str]]],
    controls: Sequence[str],
    title: str,
    path: Path,
) -> Path:
    """Like the paper's Figures 8-10: per arm (column) the true states per group (rows) over
    the session's data points, and the control inputs the robot chose (last row)."""
    arms = list(states)
    rows = len(groups) + 1
    figure = new_figure(5.5 * len(arms), 2.2 * rows)
    grid = figure.subplots(rows, len(arms), sharex="col", squeeze=False)
    for column, arm in enumerate(arms):
        table, chosen = states[arm], inputs[arm]
        step = np.arange(len(table))
        episodes = table[EPISODE_COLUMN].to_numpy()
        starts = np.flatnonzero(np.diff(episodes, prepend=episodes[:1] - 1) != 0)
        for row, (name, variables) in enumerate(groups):
            axes = grid[row, column]
            for variable in variables:
                values = np.clip(table[variable].to_numpy(float), -1, 1)
                axes.plot(step, values, label=variable.split(".", 1)[1])
            axes.set_ylim(-1.05, 1.05)
            axes.set_ylabel(name)
            for s in starts:
                axes.axvline(s, color="lightgray", linewidth=0.5, zorder=0)
            axes.legend(loc="upper right", fontsize="x-small")
        axes = grid[-1, column]
        for control in controls:
            axes.step(step, chosen[control].to_numpy(float), where="post", label=control)
        axes.set_xlabel("time step k (data point)")
        axes.set_ylabel("inputs")
        axes.legend(loc="upper right", fontsize="x-small")
        grid[0, column].set_title(f"{arm}: {title}")
    return save_png(figure, path)
