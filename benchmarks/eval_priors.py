"""Simulated cohorts under the uniform and the prior draw (run on demand).

    python benchmarks/eval_priors.py [--participants 10] [--seed 1] [--json]

Draws one cohort of the shipped model (variants simplified + bias_bored) per draw with
`mmm simulate-cohort --draw uniform|prior` and reports per cohort, over the participants'
training sessions (true states): mean and standard deviation of boredom and frustration,
sessions ended by a quit, the share of the drawn weights whose sign is their prior mean's,
and what the controller has to gain: at every end of a puzzle, the range over the control
candidates (difficulty x reward) of the true model's one-puzzle prediction of boredom,
frustration and the cost J from the true state.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from mmm_toolkit.api import load_model
from mmm_toolkit.cli.main import main
from mmm_toolkit.control.prediction import Lookahead
from mmm_toolkit.control.problem import ControlProblem
from mmm_toolkit.participants import GroundTruth, read_truth
from mmm_toolkit.priors import ModelPriors
from mmm_toolkit.simulate import ModelState, simulate

MODEL = Path(__file__).resolve().parents[1] / "models" / "chess_nao.yaml"
VARIANTS = ["simplified", "bias_bored"]
STATES = ("emotion.bored", "emotion.frustrated")


def _cohort(draw: str, participants: int, seed: int, out: Path) -> None:
    variants = [a for v in VARIANTS for a in ("--variant", v)]
    arguments = ["simulate-cohort", str(MODEL), *variants, "--participants", str(participants)]
    arguments += ["--seed", str(seed), "--draw", draw, "-o", str(out)]
    with contextlib.redirect_stdout(sys.stderr):
        if main(arguments) != 0:
            raise SystemExit(f"simulate-cohort --draw {draw} failed")


def _candidate_ranges(
    truth: GroundTruth,
    lookahead: Lookahead,
    problem: ControlProblem,
    sessions: pd.DataFrame,
    true_states: pd.DataFrame,
) -> dict[str, float]:
    """Mean over the puzzles' end points of the range over candidates of each prediction."""
    model = truth.model
    inputs_of = sessions[["session", "index", *model.inputs.ids]]
    ends = true_states[true_states["kind"] == "end"].merge(inputs_of, on=["session", "index"])
    sequences = problem.allowed(True)[:, None]
    ranges: dict[str, list[float]] = {name: [] for name in (*STATES, "J")}
    for _, row in ends.iterrows():
        x = row[list(model.slots)].to_numpy(float)
        state = ModelState.start(model, truth.normalization, x)
        finished = {i: float(row[i]) for i in model.inputs.ids}
        inputs, scored = lookahead.inputs(sequences, finished)
        values = simulate(model, truth.theta, inputs, from_state=state).values[0][:, scored]
        cost = problem.cost(values, np.ones(1))
        ranges["J"].append(float(np.ptp(cost)))
        for name in STATES:
            ranges[name].append(float(np.ptp(values[:, 0, model.slot(name)])))
    return {name: float(np.mean(v)) if v else float("nan") for name, v in ranges.items()}


def _signs(truth: GroundTruth) -> float:
    """Share of the parameters with a prior whose drawn value has the prior mean's sign."""
    priors = ModelPriors.of(truth.model)
    means = np.array([p.first for p in priors.priors])
    drawn = truth.theta[priors.index]
    keep = means != 0
    return float(np.mean(np.sign(drawn[keep]) == np.sign(means[keep])))


def describe(folder: Path) -> dict[str, Any]:
    loaded = load_model(MODEL, VARIANTS)
    model = loaded.compile()
    problem = ControlProblem.from_spec(loaded.spec, model)
    rows = []
    for participant in sorted(p for p in folder.iterdir() if p.is_dir()):
        truth = read_truth(participant, model)
        sessions = pd.read_csv(participant / "sessions.csv")
        true_states = pd.read_csv(participant / "true_states.csv")
        lookahead = Lookahead.fit(loaded.spec, problem, sessions)
        row: dict[str, Any] = {"participant": participant.name, "prior_signs": _signs(truth)}
        for name in STATES:
            values = true_states[name].clip(-1, 1)
            row[f"{name}_mean"], row[f"{name}_std"] = float(values.mean()), float(values.std())
        row["quits"] = int((sessions["kind"] == "quit").sum())
        ranges = _candidate_ranges(truth, lookahead, problem, sessions, true_states)
        row |= {f"range_{name}": value for name, value in ranges.items()}
        rows.append(row)
    frame = pd.DataFrame(rows)
    numeric = frame.drop(columns="participant")
    return {"rows": rows, "mean": {k: float(v) for k, v in numeric.mean().items()}}


def main_() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--participants", type=int, default=10)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    result: dict[str, Any] = {"seed": args.seed, "participants": args.participants}
    with tempfile.TemporaryDirectory() as work:
        for draw in ("uniform", "prior"):
            folder = Path(work) / draw
            _cohort(draw, args.participants, args.seed, folder)
            result[draw] = describe(folder)
    if args.json:
        print(json.dumps(result, indent=1))
        return
    means = pd.DataFrame({draw: result[draw]["mean"] for draw in ("uniform", "prior")})
    print(means.round(4).to_string())


if __name__ == "__main__":
    main_()
