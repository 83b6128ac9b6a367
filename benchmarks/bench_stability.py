"""Agreement of `mmm check` with free runs on the shipped chess/Nao model (run on demand).

    python benchmarks/bench_stability.py [--json] [--sets N] [--seed S]

Draws N parameter sets uniformly within the bounds of models/chess_nao.yaml, half of them
diverging within 40 steps of free runs over the inputs of typical sessions (the simulated
participants' screen: a bystander through the training protocol), and counts how often the
verdict agrees with the free runs, beside the paper's check on W. Seconds per analysed set
are measured with and without the Lyapunov certificate (provisional: the machine is shared).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from machine import cpu_name

from mmm_toolkit.api import load_model
from mmm_toolkit.contexts.chess.simulation import default_protocol, environment
from mmm_toolkit.control.agreement import agreement
from mmm_toolkit.participants import typical_sessions
from mmm_toolkit.simulate import participant_maxima

MODEL = Path(__file__).resolve().parents[1] / "models" / "chess_nao.yaml"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--sets", type=int, default=24, help="parameter sets (half diverging)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the draw")
    args = parser.parse_args()
    loaded = load_model(MODEL)
    model = loaded.compile()
    inputs = typical_sessions(model, default_protocol(), environment(), args.seed)
    normalization = participant_maxima(model, inputs)
    start = time.perf_counter()
    result = agreement(loaded.spec, model, inputs, normalization, count=args.sets, seed=args.seed)
    seconds = time.perf_counter() - start
    start = time.perf_counter()
    agreement(
        loaded.spec, model, inputs, normalization, count=args.sets, seed=args.seed, certify=False
    )
    uncertified = time.perf_counter() - start
    results = {
        **result.as_dict(),
        "seconds_per_set": seconds / args.sets,
        "seconds_per_set_without_certificate": uncertified / args.sets,
        "cpu": cpu_name(),
    }
    if args.json:
        print(json.dumps(results))
        return
    for key, value in results.items():
        print(f"{key}: {value}")


if __name__ == "__main__":
    main()
