"""Speed of the model-based controller on the chess/Nao model (run on demand, not a test).

    python benchmarks/bench_control.py [--json]

decision_us: one decision over the 12 candidates, horizon 1 (one batched simulation of 12
runs x 3 steps, scoring, constraints, choice). horizon3_ms: one decision over the 1,728
sequences of horizon 3 (one batched simulation of 1,728 runs x 9 steps). baseline_step_us:
one model step of a 200-step free run through `simulate` in the same process, so that the
ratios (decision_in_steps, horizon3_in_steps) compare machines and loads; cpu names the CPU.
The person: a parameter set by the draw rule (seed below), the state after a reset, a
training table on three levels.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pandas as pd
from bench_simulate import _best_of
from machine import cpu_name

from mmm_toolkit.api import load_model
from mmm_toolkit.control.controller import Controller, Search
from mmm_toolkit.control.prediction import Lookahead
from mmm_toolkit.control.problem import ControlProblem
from mmm_toolkit.participants import DrawRule, draw_candidates
from mmm_toolkit.simulate import ModelState, simulate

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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()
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
    free = rng.random((200, len(model.inputs.ids))) * 3
    step_us = _best_of(lambda: simulate(model, theta, free), 5, 100) / 200 * 1e6
    decision_us = _best_of(lambda: one.plan([state], FINISHED, True), 5, 200) * 1e6
    horizon3_ms = _best_of(lambda: three.plan([state], FINISHED, True), 5, 5) * 1e3
    results = {
        "model": "chess_nao, variants simplified + bias_bored",
        "seed": SEED,
        "cpu": cpu_name(),
        "baseline_step_us": step_us,
        "decision_us": decision_us,
        "horizon3_ms": horizon3_ms,
        "decision_in_steps": decision_us / step_us,
        "horizon3_in_steps": horizon3_ms * 1e3 / step_us,
    }
    if args.json:
        print(json.dumps(results))
        return
    for key, value in results.items():
        print(f"{key:20} {value:.3f}" if isinstance(value, float) else f"{key:20} {value}")


if __name__ == "__main__":
    main()
