"""How the cost of each command grows with the work (run on demand, not in the test suite).

    python benchmarks/bench_scaling.py [--json] [--quick] [--top 6] [--chains 10 100 1000]
        [--only validate_params simulate single_run decide data_check cohort]

Every command runs in this process through `mmm_toolkit.cli.main.main` (start-up excluded,
numba's compilation done in a warm-up), on generated inputs of growing size:

- validate, params: a generated model of n chains input -> rpk -> pk -> belief -> goal ->
  intention -> action (7n variables), n = 10 .. 1,000;
- simulate: the shipped model over 1e3 .. 1e6 steps of random inputs, CSV and Parquet output;
  its phases (reading, input conversion, kernel, decisions, writing) are timed apart;
- data check: a tidy file of 1e3 .. 1e6 rows (a simulated cohort's sessions, repeated);
- simulate-cohort: 1 .. 8 participants;
- decide() alone on the generated model (n intentions, 7n variables) over 100 steps.

Growth exponents are the slopes of log(time) against log(size) (1 = linear). Times are also
given as ratios to a baseline workload (numpy sort of 1e6 floats plus a Python loop of 1e6
additions) timed in the same run, so runs on other machines or under other load compare.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import yaml
from machine import best_seconds, cpu_name

from mmm_toolkit import files
from mmm_toolkit.api import load_model
from mmm_toolkit.cli.main import main as mmm
from mmm_toolkit.compile import CompiledModel, kernels
from mmm_toolkit.files import read_table
from mmm_toolkit.simulate import decide, input_matrix, simulate

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "models" / "chess_nao.yaml"
SEED = 20261216


def _baseline() -> float:
    rng = np.random.default_rng(SEED)
    values = rng.random(1_000_000)

    def work() -> None:
        np.sort(values)
        total = 0
        for i in range(1_000_000):
            total += i

    return best_seconds(work, 5)


def _quiet(argv: Sequence[str]) -> int:
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        return mmm(list(argv))


def _command(argv: Sequence[str], repeats: int) -> float:
    """Best time of `repeats` runs of a command (after a warm-up run when repeats > 1)."""

    def run() -> None:
        code = _quiet(argv)
        if code not in (0, 1):
            raise RuntimeError(f"mmm {' '.join(argv)} exited {code}")

    if repeats > 1:
        run()
    return best_seconds(run, repeats)


def _repeats(size: int, large: int) -> int:
    return 1 if size >= large else 3


def exponent(sizes: Sequence[float], seconds: Sequence[float]) -> float:
    """Slope of log(seconds) against log(size)."""
    slope, _ = np.polyfit(np.log(sizes), np.log(seconds), 1)
    return float(slope)


# --- generated inputs ----------------------------------------------------------------------


def chain_model(n: int) -> str:
    """A model of n independent chains, one intention and one action each."""
    variables: dict[str, Any] = {}
    reasoning: dict[str, Any] = {}
    linkages: dict[str, Any] = {}
    intentions: dict[str, Any] = {}
    actions: dict[str, str] = {}
    for i in range(n):
        name = f"c{i}"
        for kind in ("input", "rpk", "pk"):
            variables[f"{kind}.{name}"] = {"concept": f"{kind} {i}"}
        for kind in ("belief", "goal"):
            variables[f"{kind}.{name}"] = {"concept": f"{kind} {i}", "range": [-1, 1]}
        variables[f"intention.{name}"] = {"concept": f"intends {i}"}
        variables[f"action.{name}"] = {"concept": f"does {i}"}
        reasoning[f"rpk.{name} <- input.{name}"] = {"family": "affine", "slope": {"bounds": [0, 2]}}
        linkages[f"pk.{name} <- rpk.{name}"] = 1
        linkages[f"belief.{name} <- pk.{name}"] = "estimate"
        linkages[f"goal.{name} <- belief.{name}"] = "estimate"
        intentions[f"intention.{name}"] = {"terms": {f"goal.{name}": 1}, "threshold": 0.5}
        actions[f"action.{name}"] = f"intention.{name}"
    document = {
        "mmm": 1,
        "model": {"name": f"chains{n}"},
        "variables": variables,
        "perception": {"reasoning": reasoning},
        "cognition": {
            "self_weights": {"belief": 0.9, "goal": 0.9},
            "default_bounds": {"belief": [-1, 1], "goal": [-1, 1]},
            "linkages": linkages,
        },
        "decision": {"intentions": intentions, "actions": actions},
    }
    return yaml.safe_dump(document, sort_keys=False)


def _random_theta(model: CompiledModel, rng: np.random.Generator) -> dict[str, float]:
    lower, upper = model.bounds()
    free = rng.uniform(lower, upper)
    theta = model.with_estimated(free[None])[0]
    return {pid: float(v) for pid, v in zip(model.parameter_ids, theta, strict=True)}


def _inputs(model: CompiledModel, rng: np.random.Generator, steps: int) -> pd.DataFrame:
    data = rng.random((steps, len(model.inputs.ids))) * 5
    frame = pd.DataFrame(data, columns=list(model.inputs.ids))
    for column, input_id in enumerate(model.inputs.ids):
        if model.inputs.boolean[column]:
            frame[input_id] = data[:, column] < 1.5
    return frame


# --- measurements --------------------------------------------------------------------------


def bench_model_commands(folder: Path, sizes: Sequence[int]) -> dict[str, Any]:
    results: dict[str, Any] = {"size": "chains n (7n variables)", "n": list(sizes)}
    for command in ("validate", "params"):
        seconds = []
        for n in sizes:
            path = folder / f"chains{n}.yaml"
            path.write_text(chain_model(n), encoding="utf-8")
            seconds.append(_command([command, str(path)], _repeats(n, 1000)))
        results[command] = {"seconds": seconds, "exponent": exponent(sizes, seconds)}
    return results


def _simulate_phases(model: CompiledModel, theta: np.ndarray, inputs_csv: Path) -> dict[str, float]:
    """One `mmm simulate` run taken apart (the command does the same in this order)."""
    phases: dict[str, float] = {}
    start = time.perf_counter()
    table = read_table(inputs_csv)
    phases["read_inputs"] = time.perf_counter() - start
    start = time.perf_counter()
    inputs = input_matrix(model, table)
    phases["input_matrix"] = time.perf_counter() - start
    start = time.perf_counter()
    result = simulate(model, theta, inputs)
    phases["simulate"] = time.perf_counter() - start
    start = time.perf_counter()
    frame = result.frame()
    phases["frame"] = time.perf_counter() - start
    # The command's writer; a checkout from before files.write_table wrote CSV through pandas.
    write = getattr(files, "write_table", None)
    with tempfile.TemporaryDirectory() as scratch:
        for suffix in (".csv", ".parquet") if write else (".csv",):
            path = Path(scratch) / f"t{suffix}"
            start = time.perf_counter()
            if write:
                write(frame, path)
            else:
                frame.to_csv(path, index=False, float_format="%.17g")
            phases[f"write{suffix.replace('.', '_')}"] = time.perf_counter() - start
    return phases


def bench_simulate(folder: Path, sizes: Sequence[int], rng: np.random.Generator) -> dict[str, Any]:
    model = load_model(MODEL).compile()
    params = folder / "theta.yaml"
    values = _random_theta(model, rng)
    params.write_text(yaml.safe_dump(values), encoding="utf-8")
    theta = model.parameter_vector(values)
    results: dict[str, Any] = {"size": "steps", "steps": list(sizes)}
    parquet = hasattr(files, "write_table")  # a checkout from before wrote CSV only
    by_output: dict[str, list[float]] = {"csv": [], "parquet": []} if parquet else {"csv": []}
    phases = []
    for steps in sizes:
        inputs = folder / f"inputs{steps}.csv"
        _inputs(model, rng, steps).to_csv(inputs, index=False)
        for suffix, seconds in by_output.items():
            argv = ["simulate", str(MODEL), "--params", str(params), "--inputs", str(inputs)]
            argv += ["-o", str(folder / f"trajectory.{suffix}")]
            seconds.append(_command(argv, _repeats(steps, 100_000)))
        phases.append(_simulate_phases(model, theta, inputs))
    for suffix, seconds in by_output.items():
        results[suffix] = {"seconds": seconds, "exponent": exponent(sizes, seconds)}
    results["phases_seconds"] = phases
    return results


def bench_single_run(sizes: Sequence[int], rng: np.random.Generator) -> dict[str, Any]:
    """kernels.run on one trajectory: as dispatched, and forced onto the parallel kernel."""
    model = load_model(MODEL).compile()
    theta = model.parameter_vector(_random_theta(model, rng))[None]
    results: dict[str, Any] = {"steps": list(sizes), "dispatched": [], "parallel": []}
    for steps in sizes:
        inputs = _inputs(model, rng, steps).to_numpy(dtype=np.float64)
        perceived = inputs[None] / 5
        start = np.broadcast_to(model.initial_x, (1, len(model.slots)))
        resets = np.full((1, steps, len(model.slots)), np.nan)
        mask = np.zeros((1, steps), dtype=bool)

        def call() -> None:
            kernels.run(model, theta, perceived, start, resets, mask)  # noqa: B023

        results["dispatched"].append(best_seconds(call, 5))
        saved = kernels.PARALLEL_WORK, getattr(kernels, "PARALLEL_JOBS", 1)
        kernels.PARALLEL_WORK, kernels.PARALLEL_JOBS = 0, 1
        try:
            results["parallel"].append(best_seconds(call, 5))
        finally:
            kernels.PARALLEL_WORK, kernels.PARALLEL_JOBS = saved
    return results


def bench_decide(folder: Path, sizes: Sequence[int]) -> dict[str, Any]:
    seconds = []
    for n in sizes:
        path = folder / f"decide{n}.yaml"
        path.write_text(chain_model(n), encoding="utf-8")
        model = load_model(path).compile()
        theta = model.nominal[None]
        values = np.random.default_rng(SEED).random((1, 1, 100, len(model.slots)))
        seconds.append(best_seconds(lambda: decide(model, theta, values), 3))  # noqa: B023
    return {
        "size": "chains n",
        "n": list(sizes),
        "seconds": seconds,
        "exponent": exponent(sizes, seconds),
    }


def _tidy(folder: Path, rows: int, source: pd.DataFrame) -> Path:
    copies = -(-rows // len(source))
    parts = []
    for copy in range(copies):
        part = source.copy()
        part["participant"] = part["participant"].astype(str) + f"_{copy}"
        parts.append(part)
    frame = pd.concat(parts, ignore_index=True).iloc[:rows]
    path = folder / f"tidy{rows}.csv"
    frame.to_csv(path, index=False)
    return path


def bench_data_check(folder: Path, sizes: Sequence[int]) -> dict[str, Any]:
    cohort = folder / "cohort_source"
    _quiet(["simulate-cohort", str(MODEL), "--participants", "2", "--seed", "1", "-o", str(cohort)])
    source = pd.concat(
        [pd.read_csv(path) for path in sorted(cohort.glob("sim*/sessions.csv"))], ignore_index=True
    )
    seconds = []
    for rows in sizes:
        path = _tidy(folder, rows, source)
        seconds.append(_command(["data", "check", str(path)], _repeats(rows, 100_000)))
    return {
        "size": "rows",
        "rows": list(sizes),
        "seconds": seconds,
        "exponent": exponent(sizes, seconds),
    }


def bench_cohort(folder: Path, sizes: Sequence[int]) -> dict[str, Any]:
    seconds = []
    for n in sizes:
        argv = ["simulate-cohort", str(MODEL), "--participants", str(n), "--seed", "3"]
        argv += ["-o", str(folder / f"cohort{n}")]
        seconds.append(_command(argv, 1))
    return {
        "size": "participants",
        "participants": list(sizes),
        "seconds": seconds,
        "exponent": exponent(sizes, seconds),
    }


def _ratios(node: Any, baseline: float) -> Any:
    """The same structure with every time (a float) divided by the baseline."""
    if isinstance(node, dict):
        return {k: _ratios(v, baseline) for k, v in node.items() if k != "exponent"}
    if isinstance(node, list):
        return [_ratios(v, baseline) for v in node]
    return node / baseline if isinstance(node, float) else node


BENCHMARKS = ("validate_params", "simulate", "single_run", "decide", "data_check", "cohort")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--quick", action="store_true", help="smaller sizes (a check that it runs)")
    parser.add_argument("--top", type=int, default=6, help="largest steps and rows: 10**TOP")
    parser.add_argument("--chains", type=int, nargs="+", default=[10, 100, 1000])
    parser.add_argument("--only", nargs="+", choices=BENCHMARKS, default=list(BENCHMARKS))
    args = parser.parse_args()
    top = 4 if args.quick else args.top
    steps = [10**k for k in range(3, top + 1)]
    chains = [10, 100] if args.quick else args.chains
    rng = np.random.default_rng(SEED)
    baseline_before = _baseline()
    with tempfile.TemporaryDirectory() as scratch:
        folder = Path(scratch)
        runs: dict[str, Callable[[], dict[str, Any]]] = {
            "validate_params": lambda: bench_model_commands(folder, chains),
            "simulate": lambda: bench_simulate(folder, steps, rng),
            "single_run": lambda: bench_single_run(steps, rng),
            "decide": lambda: bench_decide(folder, chains),
            "data_check": lambda: bench_data_check(folder, steps),
            "cohort": lambda: bench_cohort(folder, [1, 2] if args.quick else [1, 2, 4, 8]),
        }
        results: dict[str, Any] = {name: runs[name]() for name in args.only}
    baseline = min(baseline_before, _baseline())
    results["cpu"] = cpu_name()
    results["seed"] = SEED
    results["baseline_seconds"] = baseline
    results["ratios_to_baseline"] = _ratios(
        {k: v for k, v in results.items() if isinstance(v, dict)}, baseline
    )
    print(json.dumps(results) if args.json else json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
