"""The PNG figures of a fit report, drawn from plain arrays.

Bare matplotlib Figures rendered by the Agg canvas (no pyplot, no global backend switch, no
display). Each function draws one figure into one file; what goes into it is gathered by
:mod:`mmm_toolkit.identify.report`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mmm_toolkit.compile.model import BoolArray, FloatArray, IntArray
from mmm_toolkit.plots import message as _message
from mmm_toolkit.plots import new_figure as _figure
from mmm_toolkit.plots import save_png as _save

TRAIN_COLOR = "tab:blue"
TEST_COLOR = "tab:orange"
KEPT_COLOR = "tab:green"
REJECTED_COLOR = "tab:red"


# --- waterfall of start costs ------------------------------------------------------------------


def waterfall(stages: Sequence[tuple[str, FloatArray]], path: Path) -> Path:
    """Each stage's final start costs sorted ascending on a log axis, the best marked."""
    figure = _figure(7.0, 4.2)
    axes = figure.subplots()
    for name, cost in stages:
        ordered = np.sort(np.asarray(cost, dtype=np.float64))
        rank = np.arange(1, len(ordered) + 1)
        (line,) = axes.plot(rank, ordered, marker=".", label=f"{name} ({len(ordered)} starts)")
        axes.plot(rank[:1], ordered[:1], marker="*", markersize=14, color=line.get_color(),
                  markeredgecolor="black", linestyle="none")  # fmt: skip
    axes.set_yscale("log")
    axes.set_xlabel("start, sorted by final cost")
    axes.set_ylabel("final cost (sum of squared residuals)")
    axes.set_title("Waterfall of start costs (star: best start of each stage)")
    axes.grid(True, which="both", alpha=0.3)
    axes.legend(fontsize=8)
    return _save(figure, path)


# --- parameter estimates -----------------------------------------------------------------------


@dataclass(frozen=True)
class Estimates:
    """The final model's free parameters, each placed within its bounds (0 lower, 1 upper).

    Log-scale parameters are placed on log10, where their standard error is symmetric.
    """

    ids: tuple[str, ...]
    value: FloatArray  # natural scale, for the labels
    bounds: Sequence[tuple[float, float]]  # natural scale, for the labels
    position: FloatArray  # in [0, 1]
    low: FloatArray  # position of value - 2 SE, NaN when SE is infinite
    high: FloatArray
    identified: BoolArray
    algorithm1: BoolArray


def estimates(data: Estimates, path: Path) -> Path:
    """Estimates +- 2 SE; identified filled, others hollow; Algorithm 1's verdict beside."""
    n = len(data.ids)
    figure = _figure(9.0, max(2.5, 0.32 * n + 1.4))
    main, verdict = figure.subplots(
        1, 2, sharey=True, gridspec_kw={"width_ratios": [6, 1], "wspace": 0.05}
    )
    rows = np.arange(n)[::-1]  # the first id at the top
    finite = np.isfinite(data.low)
    low, high = np.clip(data.low, 0.0, 1.0), np.clip(data.high, 0.0, 1.0)
    main.hlines(rows[finite], low[finite], high[finite], color="tab:blue", linewidth=2)
    for filled, label in ((True, "identified"), (False, "not identified")):
        pick = data.identified == filled
        main.plot(data.position[pick], rows[pick], "o", markersize=7, color="tab:blue",
                  markerfacecolor="tab:blue" if filled else "white", label=label,
                  linestyle="none")  # fmt: skip
    for row, position, value, (lower, upper) in zip(
        rows, data.position, data.value, data.bounds, strict=True
    ):
        # Labels near a bound grow inwards so that they stay inside the axes.
        align = "left" if position < 0.15 else "right" if position > 0.85 else "center"
        main.annotate(f"{value:.3g} in [{lower:.3g}, {upper:.3g}]", (position, row),
                      xytext=(0, 6), textcoords="offset points", ha=align,
                      fontsize=7)  # fmt: skip
    main.set_yticks(rows, data.ids, fontsize=8)
    main.set_xlim(-0.03, 1.03)
    main.set_ylim(-0.8, n - 0.2)
    main.set_xticks([0.0, 0.5, 1.0], ["lower bound", "middle", "upper bound"])
    main.set_xlabel("estimate +- 2 SE within the declared bounds (log10 for log-scale ones)")
    main.grid(True, axis="x", alpha=0.3)
    main.legend(fontsize=8, loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=2, frameon=False)
    verdict.plot(np.zeros(n), rows, "s", markersize=8, color="tab:purple",
                 markerfacecolor="none", linestyle="none")  # fmt: skip
    verdict.plot(np.zeros(int(data.algorithm1.sum())), rows[data.algorithm1], "s",
                 markersize=8, color="tab:purple", linestyle="none")  # fmt: skip
    verdict.set_xticks([0.0], ["Algorithm 1\n(filled: identified)"], fontsize=8)
    verdict.set_xlim(-1.0, 1.0)
    verdict.tick_params(axis="y", left=False)
    main.set_title("Parameter estimates of the final model", loc="right")
    return _save(figure, path)


# --- measured vs predicted ---------------------------------------------------------------------


@dataclass(frozen=True)
class OneStep:
    """One-step predictions of one measured variable at its target points."""

    variable: str
    point: IntArray  # data point of each answer, in time order
    session: IntArray  # tidy session of each point
    measured: FloatArray
    predicted: FloatArray
    train: BoolArray
    test: BoolArray


def _grid(count: int, columns: int, width: float, height: float) -> tuple[Any, list[Any]]:
    rows = max(1, -(-count // columns))
    columns = max(1, min(columns, count))
    figure = _figure(width * columns, height * rows)
    axes = np.atleast_1d(figure.subplots(rows, columns, squeeze=False)).ravel().tolist()
    for extra in axes[count:]:
        extra.set_axis_off()
    return figure, axes


def _parts(series: OneStep) -> list[tuple[str, BoolArray, str, str]]:
    return [("train", series.train, TRAIN_COLOR, "o"), ("test", series.test, TEST_COLOR, "^")]


def scatter(data: Sequence[OneStep], path: Path) -> Path:
    """Measured vs one-step predicted per variable, train and test marked, y = x."""
    figure, axes = _grid(len(data), 3, 3.4, 3.3)
    for ax, series in zip(axes, data, strict=False):
        if not len(series.point):
            _message(ax, f"{series.variable}: no answer")
            continue
        values = np.concatenate([series.measured, series.predicted])
        low, high = float(np.nanmin(values)), float(np.nanmax(values))
        pad = 0.05 * (high - low or 1.0)
        ax.plot([low - pad, high + pad], [low - pad, high + pad], color="grey", linewidth=1)
        for name, mask, color, marker in _parts(series):
            ax.plot(series.predicted[mask], series.measured[mask], marker, color=color,
                    markersize=4, alpha=0.7, label=name, linestyle="none",
                    markerfacecolor="none" if name == "test" else color)  # fmt: skip
        ax.set_title(series.variable, fontsize=9)
        ax.set_xlabel("predicted", fontsize=8)
        ax.set_ylabel("measured", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.set_aspect("equal", adjustable="datalim")
        ax.legend(fontsize=7)
    if not data:
        _message(axes[0], "no measured variable")
    figure.suptitle("Measured vs one-step predicted (grey: y = x)")
    figure.tight_layout()
    return _save(figure, path)


def time_series(data: Sequence[OneStep], path: Path) -> Path:
    """Per variable: the answers as dots, the one-step predictions as a line per session."""
    from matplotlib.lines import Line2D

    figure, axes = _grid(len(data), 1, 10.0, 2.4)
    labelled = False
    for ax, series in zip(axes, data, strict=False):
        if not len(series.point):
            _message(ax, f"{series.variable}: no answer")
            continue
        x = np.arange(len(series.point))
        for session in np.unique(series.session):
            inside = series.session == session
            ax.plot(x[inside], series.predicted[inside], color="black", linewidth=1)
            ax.axvline(x[inside][0] - 0.5, color="grey", linewidth=0.6, linestyle=":")
            if not labelled:
                ax.annotate(f"session {session}", (x[inside][0] - 0.5, 1.0), xytext=(3, -3),
                            xycoords=("data", "axes fraction"), textcoords="offset points",
                            va="top", fontsize=7, color="grey")  # fmt: skip
        labelled = True
        for _, mask, color, marker in _parts(series):
            ax.plot(x[mask], series.measured[mask], marker, color=color, markersize=3.5,
                    linestyle="none")  # fmt: skip
        ax.set_ylabel(series.variable, fontsize=8)
        ax.tick_params(labelsize=7)
    if data:
        handles = [Line2D([], [], color="black", linewidth=1, label="one-step prediction")] + [
            Line2D([], [], marker=marker, color=color, linestyle="none", markersize=3.5,
                   label=f"measured ({name})")
            for name, _, color, marker in _parts(data[0])
        ]  # fmt: skip
        figure.legend(handles=handles, fontsize=7, loc="upper right", ncol=3, frameon=False)
        axes[len(data) - 1].set_xlabel(
            "answer, in time order (dotted: a new session; line: one-step prediction)"
        )
    else:
        _message(axes[0], "no measured variable")
    figure.suptitle("Measured and one-step predicted over time", x=0.02, ha="left")
    figure.tight_layout()
    return _save(figure, path)


# --- simplification ----------------------------------------------------------------------------


@dataclass(frozen=True)
class StepPoint:
    """One tried simplification step as drawn."""

    label: str
    accepted: bool
    before: float  # validation MSE before the step, NaN for a structural fix
    after: float


def simplification(steps: Sequence[StepPoint], path: Path) -> Path:
    """Validation MSE before and after each tried step, kept vs rejected."""
    n = len(steps)
    figure = _figure(9.0, max(2.5, 0.34 * n + 1.5))
    axes = figure.subplots()
    if not n:
        _message(axes, "no simplification step was tried")
        return _save(figure, path)
    rows = np.arange(n)[::-1]
    for row, step in zip(rows, steps, strict=True):
        color = KEPT_COLOR if step.accepted else REJECTED_COLOR
        if np.isnan(step.after):
            axes.annotate("structural fix (same predictions)", (0.0, row), xycoords=(
                "axes fraction", "data"), xytext=(4, 0), textcoords="offset points",
                va="center", fontsize=8, color=color)  # fmt: skip
            continue
        axes.plot([step.before, step.after], [row, row], color=color, linewidth=1, alpha=0.6)
        axes.plot(step.before, row, "|", color="grey", markersize=12)
        axes.plot(step.after, row, "o" if step.accepted else "X", color=color, markersize=7)
    axes.set_yticks(rows, [f"{i + 1}. {s.label}" for i, s in enumerate(steps)], fontsize=8)
    axes.set_ylim(-0.8, n - 0.2)
    axes.set_xlabel("validation MSE (grey tick: before the step; marker: after)")
    axes.grid(True, axis="x", alpha=0.3)
    from matplotlib.lines import Line2D

    axes.legend(
        handles=[
            Line2D([], [], marker="o", color=KEPT_COLOR, linestyle="none", label="kept"),
            Line2D([], [], marker="X", color=REJECTED_COLOR, linestyle="none", label="rejected"),
        ],
        fontsize=8,
        loc="lower right",
        bbox_to_anchor=(1.0, 1.0),
        ncol=2,
        frameon=False,
    )
    axes.set_title("Simplification steps", loc="left")
    return _save(figure, path)
