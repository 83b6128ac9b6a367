"""The fit pipeline end to end on data simulated from a known truth."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest

from mmm_toolkit.api import load_model
from mmm_toolkit.cli.main import main
from mmm_toolkit.identify.fit import FitOptions, fit_participant
from mmm_toolkit.identify.outputs import FIT_FILE, MODEL_FILE, write_outputs
from mmm_toolkit.simulate import simulate

TOY = """\
mmm: 1
model: {name: toy}
variables:
  input.u: {concept: u, normalize: participant_max}
  input.flag: {concept: flag, type: boolean}
  rpk.u: {concept: reasoned u}
  pk.u: {concept: perceived u}
  belief.u: {concept: believed u, measured: true, question: {text: "u?"}}
  goal.g: {concept: a goal, measured: true, question: {text: "g?"}}
  emotion.e: {concept: an emotion, measured: true, question: {text: "e?"}}
  constant.c: {concept: a trait, value: 1}
perception:
  reasoning:
    rpk.u <- input.u: {family: affine, slope: {bounds: [0, 2]}}
    rpk.u <- input.flag: {family: boolean, if_true: {bounds: [0, 1]}, if_false: 0}
cognition:
  iterations_per_step: 1
  self_weights: {goal: 0.5, emotion: 0.5}
  default_bounds: {goal: [-1, 1], emotion: [-1, 1]}
  linkages:
    pk.u <- rpk.u: 1
    belief.u <- pk.u: 1
    goal.g <- belief.u: estimate
    goal.g <- emotion.e: estimate
    emotion.e <- belief.u: estimate
    emotion.e <- constant.c: estimate
identification: {restarts: 12, perception_restarts: 6, simplify_starts: 4}
"""

TRUTH = {
    "rpk.u <- input.u : slope": 0.7,
    "rpk.u <- input.flag : if_true": 0.2,
    "goal.g <- belief.u": 0.35,
    "goal.g <- emotion.e": 0.0,  # a truly absent linkage: simplification should drop it
    "emotion.e <- belief.u": -0.5,
    "emotion.e <- constant.c": 0.3,
}


def _sessions(model: Any, seed: int = 3) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    rows = []
    theta = model.parameter_vector(TRUTH)
    for session in (1, 2):
        n = 45
        u = rng.uniform(0, 10, n)
        flag = rng.random(n) < 0.3
        inputs = np.zeros((n, len(model.inputs.ids)))
        inputs[:, model.inputs.ids.index("input.u")] = u
        inputs[:, model.inputs.ids.index("input.flag")] = flag
        run = simulate(model, theta, inputs, normalization={"input.u": 10.0})
        values = run.values[0, 0]
        for k in range(n):
            row: dict[str, Any] = {
                "participant": "toy1", "session": session, "index": k, "episode": k,
                "kind": "end", "time": float(k), "input.u": u[k], "input.flag": int(flag[k]),
            }  # fmt: skip
            for variable_id in model.measured_ids:
                noisy = values[k, model.slot(variable_id)] + rng.normal(0, 0.03)
                row[variable_id] = float(np.clip(noisy, -1, 1))
            rows.append(row)
    frame = pd.DataFrame(rows)
    frame.loc[0, "input.u"] = 10.0  # the normalization is the maximum: make it 10
    return frame


@pytest.fixture(scope="module")
def toy_files(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    folder = tmp_path_factory.mktemp("toy")
    model_path = folder / "toy.yaml"
    model_path.write_text(TOY)
    model = load_model(model_path).compile()
    data = _sessions(model)
    # Re-simulate point 0 of session 1 with u = 10 is not needed: answers come from the
    # truth at the drawn u; the row's u changed, so drop its answers.
    data.loc[0, list(model.measured_ids)] = np.nan
    data_path = folder / "toy.csv"
    data.to_csv(data_path, index=False)
    return model_path, data_path


@pytest.fixture(scope="module")
def outcome(toy_files: tuple[Path, Path]) -> Any:
    model_path, data_path = toy_files
    return fit_participant(model_path, [data_path], options=FitOptions(strategy="B"))


def test_the_fit_recovers_the_truth(outcome: Any) -> None:
    first = outcome.first
    values = dict(zip(first.uncertainty.ids, first.uncertainty.value, strict=True))
    for pid, true in TRUTH.items():
        assert values[pid] == pytest.approx(true, abs=0.08), pid
    # The unsimplified fit is close to the truth's own error (noise sd 0.03).
    assert first.mse("train") < 0.03**2 * 1.5


def test_simplification_drops_the_absent_linkage_only(outcome: Any) -> None:
    removed = [s.change.target for s in outcome.simplified.steps if s.accepted]
    assert removed == ["goal.g <- emotion.e"]
    assert outcome.final.uncertainty.identified.all()
    final_ids = set(outcome.final.uncertainty.ids)
    assert final_ids == set(TRUTH) - {"goal.g <- emotion.e"}


def test_input_model_values_predict_what_the_final_model_predicts(outcome: Any) -> None:
    final = outcome.final
    theta = outcome.final_theta()
    values = outcome.values_in_input_model(theta)
    assert values["goal.g <- emotion.e"] == 0.0
    original = outcome.input_model
    inputs = final.dataset.raw_inputs
    norm = final.dataset.normalization
    a = simulate(final.model, theta, inputs, normalization=norm).values
    b = simulate(original, original.parameter_vector(values), inputs, normalization=norm).values
    assert np.array_equal(a, b)


def test_outputs_and_the_final_model_file(outcome: Any, tmp_path: Path) -> None:
    write_outputs(outcome, tmp_path)
    document = json.loads((tmp_path / FIT_FILE).read_text())
    for key in ("model", "variants", "strategy", "seed", "starts", "data", "normalization",
                "split", "cost", "parameters", "parameters_in_input_model", "redundancies",
                "simplification", "wall_s", "toolkit_version", "ensemble"):  # fmt: skip
        assert key in document, key
    train, test = document["split"]["train"], document["split"]["test"]
    assert not {tuple(p) for p in train} & {tuple(p) for p in test}
    assert [1, 0] not in train + test and [2, 0] not in train + test  # first points
    assert document["data"][0]["sha256"] and len(document["data"][0]["sha256"]) == 64
    final = load_model(tmp_path / MODEL_FILE, document["final_variants"]).compile()
    assert set(final.estimated_ids) == set(document["parameters"])


def test_the_command(toy_files: tuple[Path, Path], tmp_path: Path, capsys: Any) -> None:
    model_path, data_path = toy_files
    code = main(["fit", str(model_path), str(data_path), "--strategy", "conventional",
                 "--no-simplify", "--quiet", "-o", str(tmp_path / "out")])  # fmt: skip
    assert code == 0
    document = json.loads((tmp_path / "out" / FIT_FILE).read_text())
    assert document["strategy"] == "conventional" and document["simplification"] == []
    assert main(["validate", str(tmp_path / "out" / MODEL_FILE)]) == 0


def test_a_data_file_that_does_not_fit_is_one_line(
    toy_files: tuple[Path, Path], tmp_path: Path, capsys: Any
) -> None:
    model_path, data_path = toy_files
    broken = pd.read_csv(data_path).drop(columns=["goal.g"])
    broken.to_csv(tmp_path / "broken.csv", index=False)
    code = main(["fit", str(model_path), str(tmp_path / "broken.csv"), "-o", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 1
    assert "broken.csv" in err and "goal.g" in err and len(err.strip().splitlines()) == 1


def test_a_rerun_resumes_from_the_checkpoints(toy_files: tuple[Path, Path], tmp_path: Path) -> None:
    model_path, data_path = toy_files
    command = ["fit", str(model_path), str(data_path), "--quiet", "-o", str(tmp_path)]
    assert main(command) == 0
    first = json.loads((tmp_path / FIT_FILE).read_text())
    chunks = sorted((tmp_path / "checkpoints").rglob("*.npz"))
    assert chunks, "finished starts are checkpointed in the output folder"
    stamps = [p.stat().st_mtime_ns for p in chunks]
    assert main(command) == 0
    second = json.loads((tmp_path / FIT_FILE).read_text())
    assert second["parameters"] == first["parameters"]
    assert [p.stat().st_mtime_ns for p in chunks] == stamps  # reused, not recomputed


@pytest.mark.parametrize("strategy", ["conventional", "A"])
def test_every_strategy_reaches_the_same_fit(
    toy_files: tuple[Path, Path], outcome: Any, strategy: str
) -> None:
    model_path, data_path = toy_files
    other = fit_participant(
        model_path,
        [data_path],
        options=FitOptions(strategy=strategy, simplify=False),  # type: ignore[arg-type]
    )
    assert other.first.mse("train") == pytest.approx(outcome.first.mse("train"), rel=1e-6)
    mine = dict(zip(other.first.uncertainty.ids, other.first.uncertainty.value, strict=True))
    best = dict(zip(outcome.first.uncertainty.ids, outcome.first.uncertainty.value, strict=True))
    assert mine == pytest.approx(best, abs=1e-4)


def test_the_prior_penalty_pulls_towards_the_prior_only_when_asked(
    toy_files: tuple[Path, Path], tmp_path: Path, capsys: Any
) -> None:
    model_path, data_path = toy_files
    with_priors = tmp_path / "toy_priors.yaml"
    # A tight prior far from the truth (0.35): the MAP estimate must move towards it.
    prior = "priors:\n  goal.g <- belief.u: {type: normal, parameters: [-0.2, 0.01]}\n"
    with_priors.write_text(model_path.read_text() + prior)
    key = "goal.g <- belief.u"
    documents = {}
    for name, flag in (("plain", []), ("map", ["--prior-penalty"])):
        command = ["fit", str(with_priors), str(data_path), "--strategy", "conventional"]
        command += ["--no-simplify", "--quiet", "-o", str(tmp_path / name), *flag]
        assert main(command) == 0
        documents[name] = json.loads((tmp_path / name / FIT_FILE).read_text())
    plain, penalized = documents["plain"], documents["map"]
    assert plain["cost"]["prior_penalty"] is False
    assert plain["cost"]["objective_train"]["prior_penalty"] == 0
    assert plain["parameters"][key]["value"] == pytest.approx(TRUTH[key], abs=0.05)
    value = penalized["parameters"][key]["value"]
    assert penalized["cost"]["prior_penalty"] is True
    assert value < 0.0  # most of the way from 0.35 to the prior's -0.2
    objective = penalized["cost"]["objective_train"]
    assert objective["prior_penalty"] == pytest.approx(((value + 0.2) / 0.01) ** 2, rel=1e-6)
    assert objective["sse"] > plain["cost"]["objective_train"]["sse"]
    # Only the MAP fit prints the objective with and without its penalty.
    printed = [line for line in capsys.readouterr().out.splitlines() if "MAP objective" in line]
    assert len(printed) == 1 and f"prior penalty {objective['prior_penalty']:.4g}" in printed[0]
