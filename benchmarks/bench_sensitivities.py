"""One identification Jacobian by finite differences and by forward sensitivities (on demand).

    python benchmarks/bench_sensitivities.py [--json] [--repeats N]

On one simulated participant of the complete chess model (about 100 data points, the one of
bench_fit.py), one-step cost over every data point, the state parameters free (those of a
fit), at a batch of 100 starts drawn in the bounds: the wall time of one call of
`finite_difference_jacobian` (E + 1 parameter sets per start in one kernel call) and of
`sensitivity_jacobian` (one pass of the tangent kernel), their ratio, and as the same-run
baseline one residual evaluation of the 100 starts. Best of `repeats` rounds after a warm-up.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from bench_fit import MODEL, _participant
from machine import best_seconds, cpu_name, run_from_command_line

from mmm_toolkit.api import load_model
from mmm_toolkit.identify.dataset import load_dataset
from mmm_toolkit.identify.optimize import draw_starts
from mmm_toolkit.identify.residuals import (
    CostSpec,
    FreeParameters,
    Residuals,
    finite_difference_jacobian,
    sensitivity_jacobian,
)
from mmm_toolkit.identify.strategies import estimated_ids

STARTS_SEED = 0
N_STARTS = 100


def run(repeats: int) -> dict[str, object]:
    loaded = load_model(MODEL)
    model = loaded.compile()
    with tempfile.TemporaryDirectory() as tmp:
        dataset = load_dataset(model, loaded.spec, [_participant(Path(tmp))])
    residuals = Residuals(dataset, CostSpec())
    free = FreeParameters.of(model, estimated_ids(model))
    z = draw_starts(free, N_STARTS, STARTS_SEED)
    fd_r, fd_jac = finite_difference_jacobian(residuals, free, z)  # compile and warm up
    sens_r, sens_jac = sensitivity_jacobian(residuals, free, z)
    theta = free.theta(z)
    evaluation = best_seconds(lambda: residuals(theta), repeats)
    fd = best_seconds(lambda: finite_difference_jacobian(residuals, free, z), repeats)
    sens = best_seconds(lambda: sensitivity_jacobian(residuals, free, z), repeats)
    return {
        "cpu": cpu_name(),
        "provisional": "measured on a machine shared with other work",
        "model": "chess_nao (complete)",
        "data_points": dataset.n_points,
        "residuals": residuals.size(),
        "n_parameters": len(free),
        "starts": N_STARTS,
        "starts_seed": STARTS_SEED,
        "residual_eval_s": evaluation,
        "fd_jacobian_s": fd,
        "sensitivity_jacobian_s": sens,
        "fd_over_sensitivity": fd / sens,
        "fd_in_residual_evals": fd / evaluation,
        "sensitivity_in_residual_evals": sens / evaluation,
        "residuals_equal": bool(np.array_equal(fd_r, sens_r)),
        "max_abs_jacobian_difference": float(np.max(np.abs(fd_jac - sens_jac))),
        "repeats": repeats,
    }


def main() -> None:
    run_from_command_line(__doc__ or "", run, repeats=5)


if __name__ == "__main__":
    main()
