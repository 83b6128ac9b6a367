"""Wall time of the structural identifiability check of the shipped model (run on demand).

    python benchmarks/bench_identifiability.py [--json]

check_s: synthetic data, 5 Jacobians, rank, groups, combinations and the resolution by fixes
(`check_identifiability`), best of 3 after a warm-up, for the complete model and for
`simplified` + `bias_bored`. The baseline is one Jacobian of the same model at the same 5
draws, measured in the same run: check_in_jacobians = check_s / jacobian_s says how many
Jacobian-equivalents the whole check costs, a figure that other load on the machine
disturbs less than the seconds.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from machine import best_seconds, cpu_name

from mmm_toolkit.api import load_model
from mmm_toolkit.identify.identifiability import check_identifiability, make_probe
from mmm_toolkit.identify.residuals import jacobian

MODEL = Path(__file__).resolve().parents[1] / "models" / "chess_nao.yaml"
SEED = 0


def measure(variants: list[str]) -> dict[str, float]:
    loaded = load_model(MODEL, variants)
    probe = make_probe(loaded, SEED)
    check = best_seconds(lambda: check_identifiability(loaded, SEED), 3, warm_up=True)
    one = best_seconds(lambda: jacobian(probe.residuals, probe.free, probe.draws), 3, warm_up=True)
    return {"check_s": check, "jacobian_s": one, "check_in_jacobians": check / one}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()
    results = {
        "cpu": cpu_name(),
        "seed": SEED,
        "complete": measure([]),
        "simplified_bias_bored": measure(["simplified", "bias_bored"]),
    }
    if args.json:
        print(json.dumps(results))
        return
    print(f"cpu  {results['cpu']}")
    for name in ("complete", "simplified_bias_bored"):
        figures = results[name]
        assert isinstance(figures, dict)
        print(
            f"{name:<22} check {figures['check_s']:.3f} s = "
            f"{figures['check_in_jacobians']:.1f} Jacobians of {figures['jacobian_s']:.3f} s"
        )


if __name__ == "__main__":
    main()
