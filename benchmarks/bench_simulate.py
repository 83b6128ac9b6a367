"""Speed and memory of the compiled chess/Nao model (run on demand, not in the test suite).

    python benchmarks/bench_simulate.py [--json]

free_run_us_per_step: one 200-step trajectory through `simulate` (perception, kernel, decision).
cost_eval_us_per_set: teacher-forced one-step cost over 100 data points, per parameter set, for
batches of 1, 32 and 256 sets. peak_mib: traced peak of a 4,096-set x 200-step free run.
"""

from __future__ import annotations

import argparse
import json
import resource
import tracemalloc
from pathlib import Path

import numpy as np
from machine import best_seconds

from mmm_toolkit.api import load_model
from mmm_toolkit.compile import CompiledModel
from mmm_toolkit.simulate import prediction_errors, simulate, teacher_forced

MODEL = Path(__file__).resolve().parents[1] / "models" / "chess_nao.yaml"
SEED = 20261213


def _random_inputs(model: CompiledModel, rng: np.random.Generator, steps: int) -> np.ndarray:
    inputs = rng.random((steps, len(model.inputs.ids))) * 5
    inputs[:, model.inputs.boolean] = rng.random((steps, int(model.inputs.boolean.sum()))) < 0.3
    return inputs


def _random_sets(model: CompiledModel, rng: np.random.Generator, count: int) -> np.ndarray:
    lower, upper = model.bounds()
    low, high = model.to_search_scale(lower), model.to_search_scale(upper)
    free = model.from_search_scale(rng.uniform(low, high, size=(count, len(lower))))
    return model.with_estimated(free)


def _measured(model: CompiledModel, rng: np.random.Generator, points: int) -> np.ndarray:
    measured = np.full((points, len(model.slots)), np.nan)
    measured[:, model.state_slots] = rng.integers(0, 11, (points, len(model.state_slots))) / 5 - 1
    return measured


def free_run_us_per_step(model: CompiledModel, rng: np.random.Generator) -> float:
    inputs = _random_inputs(model, rng, 200)
    theta = _random_sets(model, rng, 1)[0]
    return best_seconds(lambda: simulate(model, theta, inputs), 5, 200, warm_up=True) / 200 * 1e6


def cost_eval_us_per_set(
    model: CompiledModel, rng: np.random.Generator, batch: int, points: int = 100
) -> float:
    inputs = _random_inputs(model, rng, points + 1)
    measured = _measured(model, rng, points + 1)
    theta = _random_sets(model, rng, batch)

    def cost() -> np.ndarray:
        return prediction_errors(model, teacher_forced(model, theta, inputs, measured), measured)

    number = max(1, 2000 // batch)
    return best_seconds(cost, 5, number, warm_up=True) / batch * 1e6


def peak_mib(model: CompiledModel, rng: np.random.Generator, batch: int = 4096) -> float:
    inputs = _random_inputs(model, rng, 200)
    theta = _random_sets(model, rng, batch)
    simulate(model, theta[:2], inputs)
    tracemalloc.start()
    simulate(model, theta, inputs)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak / 2**20


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()
    model = load_model(MODEL).compile()
    simplified = load_model(MODEL, ["simplified", "bias_bored"]).compile()
    rng = np.random.default_rng(SEED)
    results = {
        "model": "chess_nao (complete, 35 parameters)",
        "seed": SEED,
        "free_run_us_per_step": free_run_us_per_step(model, rng),
        "cost_eval_us_per_set": {str(b): cost_eval_us_per_set(model, rng, b) for b in (1, 32, 256)},
        "peak_mib": peak_mib(model, rng),
        "peak_mib_by_batch_200_steps": {str(b): peak_mib(model, rng, b) for b in (256, 1024)},
        # The authors' setting: 63 training points; their code needs 4.7 ms (simplified
        # model) and 9.9 ms (complete) per evaluation of one parameter set.
        "authors_setting_us_per_set": {
            "complete_63_points": {
                str(b): cost_eval_us_per_set(model, rng, b, 63) for b in (1, 256)
            },
            "simplified_63_points": {
                str(b): cost_eval_us_per_set(simplified, rng, b, 63) for b in (1, 256)
            },
        },
        "max_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }
    if args.json:
        print(json.dumps(results))
        return
    print(f"model                          {results['model']}")
    print(f"free run, us per step          {results['free_run_us_per_step']:.2f}")
    for batch, value in results["cost_eval_us_per_set"].items():  # type: ignore[attr-defined]
        print(f"cost eval (100 pts), batch {batch:>3}  {value:.2f} us per set")
    print(f"peak traced MiB (4096 x 200)   {results['peak_mib']:.1f}")
    for batch, value in results["peak_mib_by_batch_200_steps"].items():  # type: ignore[attr-defined]
        print(f"peak traced MiB ({batch:>4} x 200)   {value:.1f}")
    for name, by_batch in results["authors_setting_us_per_set"].items():  # type: ignore[attr-defined]
        for batch, value in by_batch.items():
            print(f"{name}, batch {batch:>3}  {value:.2f} us per set")
    print(f"max RSS MiB (whole process)    {results['max_rss_mib']:.1f}")


if __name__ == "__main__":
    main()
