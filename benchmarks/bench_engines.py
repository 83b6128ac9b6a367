"""Serial against a local process pool on one multi-start stage (run on demand, not in tests).

    python benchmarks/bench_engines.py [--json] [--data sessions.csv] [--starts 100] [--workers 2]

The stage: `--starts` Latin-hypercube starts (seed 0) of every state parameter of the
simplified chess model (variants simplified + bias_bored), Levenberg-Marquardt in lockstep on
the training points (the authors' split, seed 0) of one participant: the tidy file given with
--data, else one simulated by `mmm simulate-cohort --seed 3` (which takes minutes).

serial_wall_s: the stage in this process (kernels compiled before timing). processes_cold_wall_s:
the stage on a new pool of `--workers` processes (start-up and the workers' kernel loading
included); processes_wall_s: the same stage again on the warm pool. speedup: serial_wall_s /
processes_wall_s. identical: whether both engines gave the same results bit for bit.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from machine import cpu_name

from mmm_toolkit.api import load_model
from mmm_toolkit.cli.main import main as mmm
from mmm_toolkit.identify.dataset import load_dataset
from mmm_toolkit.identify.engines import make_stage_runner
from mmm_toolkit.identify.optimize import StartResults, draw_starts
from mmm_toolkit.identify.residuals import CostSpec, FreeParameters, Residuals
from mmm_toolkit.identify.split import split_dataset
from mmm_toolkit.identify.strategies import Budget, StageRunner, estimated_ids

MODEL = Path(__file__).resolve().parents[1] / "models" / "chess_nao.yaml"
VARIANTS = ["simplified", "bias_bored"]
COHORT_SEED, SPLIT_SEED, START_SEED = 3, 0, 0


def simulated_participant(folder: Path) -> Path:
    argv = ["simulate-cohort", str(MODEL), "--participants", "1", "--seed", str(COHORT_SEED)]
    argv += [f"--variant={v}" for v in VARIANTS] + ["-o", str(folder)]
    if mmm(argv) != 0:
        raise SystemExit("simulate-cohort failed")
    return folder / "sim001" / "sessions.csv"


def stage(data: Path, count: int) -> tuple[Residuals, FreeParameters, np.ndarray]:
    loaded = load_model(MODEL, VARIANTS)
    model = loaded.compile()
    dataset = load_dataset(model, loaded.spec, [data])
    split = split_dataset(dataset, seed=SPLIT_SEED)
    residuals = Residuals(dataset, CostSpec(), {"train": split.train, "test": split.test})
    free = FreeParameters.of(model, estimated_ids(model))
    return residuals, free, draw_starts(free, count, START_SEED)


def timed(run: StageRunner, problem: tuple[Residuals, FreeParameters, np.ndarray]) -> Any:
    started = time.perf_counter()
    results = run("joint", *problem)
    return time.perf_counter() - started, results


def same(a: StartResults, b: StartResults) -> bool:
    names = ("start", "z", "cost", "iterations", "evaluations")
    return all(np.array_equal(getattr(a, n), getattr(b, n)) for n in names)


def measure(data: Path, count: int, workers: int, cohort_seed: int | None) -> dict[str, Any]:
    problem = stage(data, count)
    residuals, free, starts = problem
    for batch in (1, 4096):  # compile (or load) both kernels before timing
        residuals.sse(free.theta(np.repeat(starts[:1], batch, axis=0)), "train")
    budget = Budget()
    with make_stage_runner(budget) as run:
        serial_s, serial = timed(run, problem)
    with make_stage_runner(budget, engine="processes", workers=workers) as run:
        cold_s, _ = timed(run, problem)
        warm_s, pooled = timed(run, problem)
    return {
        "model": f"chess_nao ({' + '.join(VARIANTS)}, {len(free)} state parameters)",
        "data": str(data),
        "data_points": residuals.dataset.n_points,
        "train_entries": residuals.size("train"),
        "starts": count,
        "seeds": {"cohort": cohort_seed, "split": SPLIT_SEED, "starts": START_SEED},
        "optimizer": budget.optimizer,
        "workers": workers,
        "serial_wall_s": serial_s,
        "processes_cold_wall_s": cold_s,
        "processes_wall_s": warm_s,
        "speedup": serial_s / warm_s,
        "identical": same(serial, pooled),
        "best_cost": float(serial.cost.min()),
        "cpu": cpu_name(),
        "note": "provisional: a shared 2-core machine",
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--data", type=Path, help="tidy sessions file of one participant")
    parser.add_argument("--starts", type=int, default=100)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        data = args.data or simulated_participant(Path(folder))
        cohort_seed = None if args.data else COHORT_SEED
        results = measure(data, args.starts, args.workers, cohort_seed)
    if args.json:
        print(json.dumps(results))
        return
    for key, value in results.items():
        print(f"{key:24} {value:.3f}" if isinstance(value, float) else f"{key:24} {value}")


if __name__ == "__main__":
    main()
