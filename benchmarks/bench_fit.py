"""Speed of identification on one simulated participant (run on demand, not in the tests).

    python benchmarks/bench_fit.py [--json] [--repeats N]

starts_100_wall_s: 100 starts (Latin hypercube, lockstep Levenberg-Marquardt) of the complete
chess model, conventional strategy, on one participant of about 100 data points.
approach_b_wall_s: the authors' Approach-B budget on the same participant (100 perception
starts, 250 cognition starts, 5 joint runs), no simplification.
cost_eval_us_per_set: the baseline measured in the same run: one one-step training cost over
the participant's data per parameter set, at a batch of 256 sets, so figures can be compared
across machines as ratios (wall / cost evaluation).
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from machine import best_seconds, cpu_name, run_from_command_line

from mmm_toolkit.api import load_model
from mmm_toolkit.cli.main import main as mmm
from mmm_toolkit.identify.dataset import load_dataset
from mmm_toolkit.identify.optimize import draw_starts, minimize
from mmm_toolkit.identify.residuals import CostSpec, FreeParameters, Residuals
from mmm_toolkit.identify.split import split_dataset
from mmm_toolkit.identify.strategies import (
    Budget,
    estimated_ids,
    in_process,
    perception_cost,
    run_strategy,
)

MODEL = Path(__file__).resolve().parents[1] / "models" / "chess_nao.yaml"
SEED = 20261216


def _participant(folder: Path) -> Path:
    """One simulated participant of the complete model with about 100 data points."""
    for seed in range(SEED, SEED + 50):
        out = folder / f"cohort{seed}"
        mmm(["simulate-cohort", str(MODEL), "--participants", "1", "--seed", str(seed),
             "-o", str(out)])  # fmt: skip
        sessions = out / "sim001" / "sessions.csv"
        if sessions.read_text().count("\n") >= 100:
            return sessions
    raise RuntimeError("no simulated participant with 100 rows")


def run(repeats: int) -> dict[str, object]:
    loaded = load_model(MODEL)
    model = loaded.compile()
    with tempfile.TemporaryDirectory() as tmp:
        dataset = load_dataset(model, loaded.spec, [_participant(Path(tmp))])
    split = split_dataset(dataset, seed=0)
    parts = {"train": split.train, "test": split.test}
    residuals = Residuals(dataset, CostSpec(), parts)
    free = FreeParameters.of(model, estimated_ids(model))
    starts = draw_starts(free, 100, 0)
    minimize(residuals, free, starts[:2])  # compile and warm up
    batch = free.theta(draw_starts(free, 256, 1))
    evaluation = best_seconds(lambda: residuals.sse(batch, "train"), repeats * 5) / 256
    hundred = best_seconds(lambda: minimize(residuals, free, starts), repeats)
    budget = Budget()
    approach_b = best_seconds(
        lambda: run_strategy(
            "B",
            dataset,
            residuals,
            lambda: Residuals(dataset, perception_cost(model, CostSpec()), parts),
            budget,
            0,
            in_process(budget),
        ),
        repeats,
    )
    return {
        "cpu": cpu_name(),
        "model": "chess_nao (complete)",
        "n_parameters": len(free),
        "data_points": dataset.n_points,
        "train_residuals": residuals.size("train"),
        "cost_eval_us_per_set": evaluation * 1e6,
        "starts_100_wall_s": hundred,
        "starts_100_in_cost_evals": hundred / evaluation,
        "approach_b_wall_s": approach_b,
        "approach_b_in_cost_evals": approach_b / evaluation,
        "repeats": repeats,
        "numpy": np.__version__,
    }


def main() -> None:
    run_from_command_line(__doc__ or "", run, repeats=3)


if __name__ == "__main__":
    main()
