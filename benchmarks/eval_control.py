"""The controller against the rule-based robot on simulated participants (run on demand).

    python benchmarks/eval_control.py [--participants 10] [--seed 42] [--horizons 1,3]
        [--draw prior|uniform] [--json]

A cohort of the shipped model (variants simplified + bias_bored) is drawn with
`mmm simulate-cohort` (`--draw`: from the model's priors, the default, or uniform); each
participant then plays session 3 (35 minutes, the model's control section) once per controller
with `mmm control`, the controller using the TRUE model (an oracle fit.json from the
participant's truth.yaml). Per participant and controller: the mean true cost J over the
session's data points, whether the participant quit, the mean true boredom. The participant's
random streams are the same for every controller.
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
import yaml

from mmm_toolkit.api import load_model
from mmm_toolkit.cli.main import main
from mmm_toolkit.control.session import oracle_fit
from mmm_toolkit.participants import read_truth

MODEL = Path(__file__).resolve().parents[1] / "models" / "chess_nao.yaml"
VARIANTS = ["simplified", "bias_bored"]


def _quiet(arguments: list[str]) -> int:
    """`mmm` in this process, its output on stderr (stdout carries the result)."""
    with contextlib.redirect_stdout(sys.stderr):
        return main(arguments)


def _session(folder: Path, fitted: Path, out: Path, *options: str) -> dict[str, Any]:
    arguments = ["control", str(MODEL), "--fitted", str(fitted)]
    arguments += ["--truth", str(folder / "truth.yaml"), "-o", str(out), *options]
    if _quiet(arguments) != 0:
        raise SystemExit(f"mmm control failed for {folder.name}")
    summary = yaml.safe_load((out / "control.yaml").read_text(encoding="utf-8"))["summary"]
    states = pd.read_csv(out / "true_states.csv")
    return {
        "J": summary["mean_true_cost"],
        "quit": summary["ended_by"] == "quit",
        "bored": float(states["emotion.bored"].clip(-1, 1).mean()),
        "episodes": summary["episodes"],
    }


def evaluate(
    participants: int, seed: int, horizons: list[int], work: Path, draw: str = "prior"
) -> dict[str, Any]:
    cohort = work / "cohort"
    variants = [a for v in VARIANTS for a in ("--variant", v)]
    arguments = ["simulate-cohort", str(MODEL), *variants, "--participants", str(participants)]
    arguments += ["--draw", draw]
    assert _quiet([*arguments, "--seed", str(seed), "-o", str(cohort)]) == 0
    model = load_model(MODEL, VARIANTS).compile()
    rows = []
    for folder in sorted(p for p in cohort.iterdir() if p.is_dir()):
        truth = read_truth(folder, model)
        fitted = work / "fit" / folder.name
        fitted.mkdir(parents=True)
        document = oracle_fit(
            model, truth.theta, truth.normalization, VARIANTS, [folder / "sessions.csv"]
        )
        (fitted / "fit.json").write_text(json.dumps(document), encoding="utf-8")
        row: dict[str, Any] = {"participant": folder.name}
        runs = {"rule": ("--controller", "rule", "--seed", str(seed))}
        runs |= {f"mbc_h{h}": ("--controller", "mbc", "--horizon", str(h)) for h in horizons}
        for name, options in runs.items():
            result = _session(folder, fitted, work / name / folder.name, *options)
            row |= {f"{name}_{key}": value for key, value in result.items()}
        rows.append(row)
    return {
        "seed": seed,
        "participants": participants,
        "horizons": horizons,
        "draw": draw,
        "rows": rows,
    }


def summary(result: dict[str, Any]) -> dict[str, Any]:
    frame = pd.DataFrame(result["rows"])
    out: dict[str, Any] = {"rule_quits": int(frame["rule_quit"].sum())}
    for h in result["horizons"]:
        name = f"mbc_h{h}"
        # J may be negative (goals and emotions enter with their sign): differences, not %.
        lower = frame["rule_J"] - frame[f"{name}_J"]
        out[name] = {
            "better_J": int((lower > 0).sum()),
            "mean_J": float(frame[f"{name}_J"].mean()),
            "mean_J_reduction": float(lower.mean()),
            "median_J_reduction": float(np.median(lower)),
            "quits": int(frame[f"{name}_quit"].sum()),
            "better_bored": int((frame[f"{name}_bored"] < frame["rule_bored"]).sum()),
            "mean_bored": float(frame[f"{name}_bored"].mean()),
        }
    out["rule_mean_J"] = float(frame["rule_J"].mean())
    out["rule_mean_bored"] = float(frame["rule_bored"].mean())
    return out


def main_() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--participants", type=int, default=10)
    parser.add_argument("--seed", type=int, default=42)
    parser.add_argument("--horizons", default="1,3")
    parser.add_argument("--draw", choices=("prior", "uniform"), default="prior")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    horizons = [int(h) for h in args.horizons.split(",")]
    with tempfile.TemporaryDirectory() as work:
        result = evaluate(args.participants, args.seed, horizons, Path(work), args.draw)
    result["summary"] = summary(result)
    if args.json:
        print(json.dumps(result, indent=1))
        return
    print(pd.DataFrame(result["rows"]).round(3).to_string(index=False))
    print(json.dumps(result["summary"], indent=1))


if __name__ == "__main__":
    main_()
