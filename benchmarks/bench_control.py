"""Speed of the model-based controller on the chess/Nao model (run on demand, not a test).

    python benchmarks/bench_control.py [--json] [--repeats N]

decision_us: one decision over the 12 candidates, horizon 1 (one batched kernel call of 12
runs x 3 steps, decision making, scoring, constraints, choice). horizon3_ms: one decision
over the 1,728 sequences of horizon 3 (one batched kernel call per look-ahead decision over
the distinct prefixes: 12, 144 and 1,728 runs of 3 steps; the last one goes to the parallel
kernel); horizon3_serial_ms: the same with every call on the calling thread.
baseline_step_us: the baseline measured in the same run, one step of a plain kernel run (one
run of 1,000 steps, no simulate() around it), so that the ratios decision_in_steps and
horizon3_in_steps compare machines and loads. Each figure is the median over the repeats;
a repeat times the baseline (100 runs) and the decisions in turn, each a mean over 0.1-1 s;
*_range is the lowest and highest repeat; load is the 1-minute load average before and
after. The person: a parameter set by the draw rule (seed below), the state after a reset,
a training table on six levels.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd
from machine import cpu_name, run_from_command_line

from mmm_toolkit.api import load_model
from mmm_toolkit.compile import kernels
from mmm_toolkit.control.controller import Controller, Search
from mmm_toolkit.control.prediction import Lookahead
from mmm_toolkit.control.problem import ControlProblem
from mmm_toolkit.participants import DrawRule, draw_candidates
from mmm_toolkit.simulate import ModelState

MODEL = Path(__file__).resolve().parents[1] / "models" / "chess_nao.yaml"
SEED = 20261216
FINISHED = {
    "input.n_hints": 1.0,
    "input.n_wrong_attempts": 2.0,
    "input.puzzle_difficulty": 3.0,
    "input.time_to_solve": 90.0,
    "input.nao_helping": 1.0,
    "input.nao_offering_rewards": 1.0,
}
BASELINE_STEPS = 1_000


def _training() -> pd.DataFrame:
    rows = [
        {
            "kind": kind,
            "input.puzzle_difficulty": d,
            "input.time_to_solve": (20.0 + 12 * d) * (2 if kind == "end" else 1),
            "input.n_wrong_attempts": 0.4 * d * (2 if kind == "end" else 1),
            "input.n_hints": 1.0 if kind == "end" else 0.0,
        }
        for d in (0, 1, 2, 3, 4, 5)
        for kind in ("mid", "end")
    ]
    return pd.DataFrame(rows)


def _seconds(function: Callable[[], object], number: int) -> float:
    """Mean seconds per call over `number` calls."""
    start = time.perf_counter()
    for _ in range(number):
        function()
    return (time.perf_counter() - start) / number


def _serial(measure: Callable[[], float]) -> float:
    """A measurement with every kernel call on the calling thread (no parallel kernel)."""
    saved = kernels.PARALLEL_WORK
    kernels.PARALLEL_WORK = sys.maxsize
    try:
        return measure()
    finally:
        kernels.PARALLEL_WORK = saved


def _median_and_range(samples: list[float]) -> tuple[float, list[float]]:
    return float(np.median(samples)), [min(samples), max(samples)]


def run(repeats: int) -> dict[str, object]:
    loaded = load_model(MODEL, ["simplified", "bias_bored"])
    model = loaded.compile()
    rng = np.random.default_rng(SEED)
    theta = draw_candidates(model, DrawRule(), rng, 1)[0]
    problem = ControlProblem.from_spec(loaded.spec, model)
    lookahead = Lookahead.fit(loaded.spec, problem, _training())
    normalization = {"input.n_hints": 3, "input.n_wrong_attempts": 8, "input.puzzle_difficulty": 5}
    state = ModelState.start(model, normalization | {"input.time_to_solve": 400})
    state = state.with_values(model, {"belief.game_difficulty": 0.2, "emotion.bored": -0.3})
    one = Controller(problem, lookahead, theta)
    three = Controller(problem, lookahead, theta, Search(horizon=3))
    perceived = rng.random((1, BASELINE_STEPS, len(model.inputs.ids)))
    start = model.initial_x[None, :]

    def baseline() -> object:
        return kernels.free_run(model, theta[None, :], perceived, start)

    def decision() -> object:
        return one.plan([state], FINISHED, True)

    def horizon_3() -> object:
        return three.plan([state], FINISHED, True)

    for call in (baseline, decision, horizon_3):
        call()  # compile and warm up
    load_before = os.getloadavg()[0]
    steps, decisions, horizon3, serial = [], [], [], []
    for _ in range(repeats):
        steps.append(_seconds(baseline, 100) / BASELINE_STEPS * 1e6)
        decisions.append(_seconds(decision, 200) * 1e6)
        horizon3.append(_seconds(horizon_3, 5) * 1e3)
        serial.append(_serial(lambda: _seconds(horizon_3, 5) * 1e3))
    step_us, step_range = _median_and_range(steps)
    decision_us, decision_range = _median_and_range(decisions)
    horizon3_ms, horizon3_range = _median_and_range(horizon3)
    in_steps = np.array(decisions) / np.array(steps)
    h3_in_steps = np.array(horizon3) * 1e3 / np.array(steps)
    return {
        "cpu": cpu_name(),
        "model": "chess_nao, variants simplified + bias_bored",
        "seed": SEED,
        "repeats": repeats,
        "load": [load_before, os.getloadavg()[0]],
        "baseline_step_us": step_us,
        "baseline_step_us_range": step_range,
        "decision_us": decision_us,
        "decision_us_range": decision_range,
        "horizon3_ms": horizon3_ms,
        "horizon3_ms_range": horizon3_range,
        "horizon3_serial_ms": float(np.median(serial)),
        "horizon3_serial_ms_range": [min(serial), max(serial)],
        "decision_in_steps": float(np.median(in_steps)),
        "horizon3_in_steps": float(np.median(h3_in_steps)),
        "numpy": np.__version__,
    }


def main() -> None:
    run_from_command_line(__doc__ or "", run, repeats=7)


if __name__ == "__main__":
    main()
