"""Identification on simulated participants with known truth (run on demand, not in the tests).

    python benchmarks/eval_identification.py [--participants 10] [--seed 1] [--json OUT]
        [--strategies conventional,A,B] [--workers N]

For each participant of a simulated cohort (models/chess_nao.yaml, variants simplified and
bias_bored, the shipped training protocol) and each strategy, with and without the automatic
simplification: the test MSE against the true parameters' test MSE on the same points, the
share of the input model's parameters reported identified (honest verdict and the authors'
Algorithm 1), and for the parameters reported identified their sign and absolute error
against the pseudo-truth: the final model fitted to the noise-free true states (for a
reparameterized or simplified model the truth's own values are not comparable; the
pseudo-truth is the final model closest to the truth on the same inputs).
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path
from typing import Any

import pandas as pd
import yaml

from mmm_toolkit.cli.main import main as mmm
from mmm_toolkit.identify.fit import FitOptions, FitOutcome, fit_participant
from mmm_toolkit.identify.truth_comparison import compare_with_truth, summarize_comparisons

MODEL = Path(__file__).resolve().parents[1] / "models" / "chess_nao.yaml"
VARIANTS = ("simplified", "bias_bored")


def evaluate(outcome: FitOutcome, folder: Path) -> dict[str, Any]:
    truth = yaml.safe_load((folder / "truth.yaml").read_text())
    return compare_with_truth(outcome, truth, pd.read_csv(folder / "true_states.csv"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--participants", type=int, default=10)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--strategies", default="conventional,A,B")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    results: dict[str, Any] = {"seed": args.seed, "variants": list(VARIANTS), "configs": {}}
    with tempfile.TemporaryDirectory() as tmp:
        cohort = Path(tmp) / "cohort"
        variant_args = [a for v in VARIANTS for a in ("--variant", v)]
        mmm(["simulate-cohort", str(MODEL), *variant_args,
             "--participants", str(args.participants), "--seed", str(args.seed),
             "-o", str(cohort)])  # fmt: skip
        folders = sorted(p for p in cohort.iterdir() if p.is_dir())
        for strategy in args.strategies.split(","):
            for simplify in (False, True):
                name = f"{strategy}{'+simplify' if simplify else ''}"
                started = time.perf_counter()
                rows = []
                for folder in folders:
                    options = FitOptions(strategy=strategy, simplify=simplify)
                    outcome = fit_participant(MODEL, [folder / "sessions.csv"], VARIANTS, options)
                    rows.append(evaluate(outcome, folder))
                summary = summarize_comparisons(rows)
                summary["wall_s_total"] = time.perf_counter() - started
                results["configs"][name] = {"summary": summary, "participants": rows}
                print(name, json.dumps(summary), flush=True)
    if args.json:
        args.json.write_text(json.dumps(results, indent=2) + "\n")


if __name__ == "__main__":
    main()
