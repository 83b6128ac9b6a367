"""End to end: the study workbooks imported, then simulated with the true parameters.

demo01's ground truth gives the parameters and the true state after every data point; a free
run of each session through the imported inputs must reproduce it. This ties the importer,
the tidy format, the normalization and the compiled model together.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from mmm_toolkit.api import load_model
from mmm_toolkit.contexts.chess.study_import import import_study, study_normalization
from mmm_toolkit.data.sessions import data_points
from mmm_toolkit.simulate import input_matrix, simulate, state_vector

REPO = Path(__file__).resolve().parents[2]
STUDY = REPO.parent / "shared" / "data" / "study_format"


@pytest.fixture(scope="module")
def truth() -> dict[str, Any]:
    path = STUDY / "truth_demo01.json"
    if not path.is_file():
        pytest.skip(f"{path} is not there (shared/ beside the checkout)")
    data: dict[str, Any] = json.loads(path.read_text())
    return data


def test_imported_sessions_reproduce_the_true_states(truth: dict[str, Any]) -> None:
    assert truth["config"] == "SIMPLEST_W_BIAS"
    model = load_model(REPO / "models" / "chess_nao.yaml", ["simplified", "bias_bored"]).compile()
    theta = model.parameter_vector({**truth["parameters"], **truth["decision_thresholds"]})
    tidy = import_study(STUDY, "demo01")
    normalization = study_normalization(tidy)
    assert normalization == pytest.approx(truth["normalization"])
    points = data_points(tidy)
    records = iter(truth["trajectory"])
    compared = 0
    for session in truth["sessions"]:
        rows = points[points["session"] == session["session"]]
        result = simulate(
            model,
            theta,
            input_matrix(model, rows),
            initial=state_vector(model, session["initial_state"]),
            normalization=normalization,
        )
        frame = result.frame()
        for step in range(len(rows)):
            record = next(records)
            for variable_id, value in record["state"].items():
                assert frame[variable_id].iloc[step] == pytest.approx(value, abs=1e-9)
                compared += 1
            for name, active in record["intentions_active"].items():
                assert bool(frame[f"intention.{name}"].iloc[step]) is active
    assert next(records, None) is None
    assert compared == 60 * 6
    assert np.isfinite(result.values).all()
