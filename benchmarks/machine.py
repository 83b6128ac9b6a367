"""What every benchmark records about the machine it ran on."""

from __future__ import annotations

import argparse
import json
import platform
import time
from collections.abc import Callable
from pathlib import Path


def cpu_name() -> str:
    """The CPU's model name (from /proc/cpuinfo where there is one)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.partition(":")[2].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def run_from_command_line(doc: str, run: Callable[[int], dict[str, object]], repeats: int) -> None:
    """`--json` and `--repeats N` for a benchmark whose `run(repeats)` returns its figures."""
    parser = argparse.ArgumentParser(description=doc.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--repeats", type=int, default=repeats)
    args = parser.parse_args()
    result = run(args.repeats)
    if args.json:
        print(json.dumps(result, indent=2))
        return
    for key, value in result.items():
        print(f"{key:30s} {value:.4g}" if isinstance(value, float) else f"{key:30s} {value}")


def best_seconds(
    function: Callable[[], object], repeats: int, number: int = 1, warm_up: bool = False
) -> float:
    """Best mean seconds per call over `repeats` rounds of `number` calls, after one call
    that is not timed when `warm_up` (compilation, caches)."""
    if warm_up:
        function()
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(number):
            function()
        best = min(best, (time.perf_counter() - start) / number)
    return best
