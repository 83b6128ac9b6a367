"""Structural identifiability on known truth: toy models with hand-derived redundancies, the
shipped model's three, and the CLI's output and exit codes."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from mmm_toolkit.api import LoadedModel, load_model
from mmm_toolkit.cli.main import main
from mmm_toolkit.compile.model import FloatArray
from mmm_toolkit.identify.identifiability import (
    Identifiability,
    RankProbe,
    analyse,
    make_probe,
    resolve_redundancies,
)
from mmm_toolkit.identify.symmetry import GroupNull, Symmetry, describe
from mmm_toolkit.identify.synthetic import OPEN_RANGE_WIDTH, synthetic_dataset, synthetic_table
from mmm_toolkit.spec.model import ModelSpec

REPO = Path(__file__).resolve().parents[2]
MODEL = REPO / "models" / "chess_nao.yaml"

HEADER = """\
mmm: 1
model: {name: toy}
variables:
  input.u: {concept: u, normalize: participant_max, type: integer, range: [0, null]}
  input.flag: {concept: flag, type: boolean}
  rpk.u: {concept: reasoned u}
  pk.u: {concept: perceived u}
  belief.u: {concept: believed u, measured: true, range: [-1, 1], question: {text: "u?"}}
  belief.h: {concept: hidden, teacher_forcing: {input: input.flag, if_true: 1, if_false: -1}}
  goal.g: {concept: a goal, measured: true, range: [-1, 1], question: {text: "g?"}}
  constant.a: {concept: a trait, value: 1}
  constant.b: {concept: another trait, value: 2}
  constant.c: {concept: a third trait, value: 1}
  intention.g: {concept: intends g}
  action.g: {concept: does g}
perception:
  reasoning:
    rpk.u <- input.u: {family: affine, slope: {bounds: [0, 2]}}
decision:
  intentions:
    intention.g: {terms: {goal.g: 1}, threshold: {bounds: [-2, 2], initial: 0.5}}
  actions: {action.g: intention.g}
cognition:
  iterations_per_step: 1
  self_weights: {goal: 0.5}
  linkages:
    belief.u <- pk.u: 1
    goal.g <- belief.u: {bounds: [-1, 1]}
    goal.g <- belief.h: {bounds: [-1, 1]}
    belief.h <- pk.u: 0
"""

PK_FIXED = "    pk.u <- rpk.u: 1\n"
PK_ESTIMATED = "    pk.u <- rpk.u: {bounds: [0, 1]}\n"
A = "goal.g <- constant.a"
B = "goal.g <- constant.b"
C = "goal.g <- constant.c"
SLOPE = "rpk.u <- input.u : slope"
PK = "pk.u <- rpk.u"


def _toy(tmp_path: Path, *linkages: str, pk: str = PK_FIXED, tail: str = "") -> Path:
    path = tmp_path / "toy.yaml"
    extra = "".join(f"    {key}: {{bounds: [-1, 1]}}\n" for key in linkages)
    path.write_text(HEADER + pk + extra + tail)
    return path


def _check(path: Path | LoadedModel, seed: int = 0) -> tuple[RankProbe, Identifiability]:
    loaded = path if isinstance(path, LoadedModel) else load_model(path)
    probe = make_probe(loaded, seed)
    return probe, analyse(probe, loaded.spec, seed)


def _spec(tmp_path: Path) -> ModelSpec:
    return load_model(tmp_path / "toy.yaml").spec


def _fixed_rank(probe: RankProbe, fixes: dict[str, float]) -> int:
    return probe.generic_rank(probe.fixed(fixes))


# --- synthetic data -------------------------------------------------------------------------


def test_synthetic_inputs_follow_the_declared_types_and_ranges(tmp_path: Path) -> None:
    loaded = load_model(_toy(tmp_path))
    model = loaded.compile()
    table = synthetic_table(model, loaded.spec, seed=3)
    u, flag = table["input.u"], table["input.flag"]
    assert (u == np.round(u)).all() and u.min() >= 0 and u.max() <= OPEN_RANGE_WIDTH
    assert u.nunique() > 5  # drawn over the open range, not a constant
    assert set(flag) == {0.0, 1.0}
    answers = table[["belief.u", "goal.g"]].to_numpy()
    assert answers.min() >= -1 and answers.max() <= 1
    assert table.equals(synthetic_table(model, loaded.spec, seed=3))
    assert not table.equals(synthetic_table(model, loaded.spec, seed=4))


def test_synthetic_dataset_resets_hidden_states_by_their_rule(tmp_path: Path) -> None:
    loaded = load_model(_toy(tmp_path))
    model = loaded.compile()
    data = synthetic_dataset(model, loaded.spec, seed=1)
    flag = data.raw_inputs[:, model.inputs.ids.index("input.flag")]
    hidden = data.reset[:, model.slot("belief.h")]
    assert hidden.tolist() == np.where(flag == 1, 1.0, -1.0).tolist()
    assert len(data.session_start) - 1 > 1  # several sessions: windows never cross one


# --- toy models with known truth ---------------------------------------------------------------


def test_a_model_without_redundancy_has_full_rank(tmp_path: Path) -> None:
    probe, result = _check(_toy(tmp_path, A))
    # slope, goal <- belief.u, goal <- belief.h, goal <- constant.a; the threshold left out
    assert result.n_parameters == 4 and result.rank == 4
    assert result.excluded == ("intention.g : threshold",)
    assert result.redundancies == ()
    assert resolve_redundancies(probe, result, _spec(tmp_path)) == []


@pytest.mark.parametrize(
    "cost", ["", "identification: {horizon: 3, horizon_weights: [1, 0.5, 0.25]}\n"]
)
def test_two_constants_feeding_one_goal_determine_their_weighted_sum(
    tmp_path: Path, cost: str
) -> None:
    # goal gets a * 1 + b * 2: only a + 2 b is determined (constant.b's value is 2), for the
    # one-step cost and for a declared n-step cost alike.
    probe, result = _check(_toy(tmp_path, A, B, tail=cost))
    assert probe.residuals.cost.horizon == (3 if cost else 1)
    assert (result.n_parameters, result.rank) == (5, 4)
    (group,) = result.redundancies
    assert group.parameters == (A, B)
    assert group.symmetry is Symmetry.LINEAR
    assert group.combinations == (f"{A} + 2 * {B}",)
    fixes = resolve_redundancies(probe, result, _spec(tmp_path))
    assert [(f.parameter, f.value) for f in fixes] == [(A, 0.0)]
    assert _fixed_rank(probe, {A: 0.0}) == 4


def test_three_constants_leave_two_null_directions(tmp_path: Path) -> None:
    probe, result = _check(_toy(tmp_path, A, B, C))
    assert (result.n_parameters, result.rank) == (6, 4)
    (group,) = result.redundancies
    assert set(group.parameters) == {A, B, C} and group.null_dimension == 2
    assert group.combinations == (f"{A} + 2 * {B} + {C}",)
    fixes = resolve_redundancies(probe, result, _spec(tmp_path))
    assert [(f.parameter, f.value) for f in fixes] == [(A, 0.0), (B, 0.0)]
    assert _fixed_rank(probe, {A: 0.0, B: 0.0}) == 4


def test_a_perception_weight_and_a_slope_determine_their_product(tmp_path: Path) -> None:
    # belief.u = w * slope * u: only the product is determined; w = 0 would kill perception.
    probe, result = _check(_toy(tmp_path, A, pk=PK_ESTIMATED))
    assert (result.n_parameters, result.rank) == (5, 4)
    (group,) = result.redundancies
    assert group.parameters == (PK, SLOPE)
    assert group.symmetry is Symmetry.SCALING
    assert group.combinations == (f"{PK} * {SLOPE}",)
    (fix,) = resolve_redundancies(probe, result, _spec(tmp_path))
    assert (fix.parameter, fix.value) == (PK, 1.0)
    assert "at 0 it loses rank" in fix.reason
    assert _fixed_rank(probe, {PK: 0.0}) == 3


def test_a_weight_into_an_unread_hidden_state_has_no_effect(tmp_path: Path) -> None:
    path = _toy(tmp_path, A)
    text = path.read_text().replace("goal.g <- belief.h: {bounds: [-1, 1]}", "")
    path.write_text(text.replace("belief.h <- pk.u: 0", "belief.h <- pk.u: {bounds: [-1, 1]}"))
    # belief.h is reset at every point and read by nobody: its weight changes nothing.
    _, result = _check(path)
    (group,) = result.redundancies
    assert group.parameters == ("belief.h <- pk.u",)
    assert group.symmetry is Symmetry.NO_EFFECT and group.combinations == ()


# --- the shipped model -----------------------------------------------------------------------

PK_GROUP = {
    "pk.game_difficulty <- rpk.game_difficulty",
    "rpk.game_difficulty <- input.n_hints : slope",
    "rpk.game_difficulty <- input.n_wrong_attempts : amplitude",
    "rpk.game_difficulty <- input.puzzle_difficulty : slope",
    "rpk.game_difficulty <- input.time_to_solve : amplitude",
    "rpk.game_difficulty <- input.skipped_puzzle : if_true",
    "rpk.game_difficulty <- input.skipped_puzzle : if_false",
}


def _emotion_group(emotion: str, constant: str) -> set[str]:
    source = "belief.nao_offering_rewards"
    return {f"{emotion} <- {constant}", *(f"{emotion} <- {source} [{p}]" for p in ("neg", "pos"))}


EXPECTED_FIXES = {
    "pk.game_difficulty <- rpk.game_difficulty": 1.0,
    "emotion.frustrated <- constant.self_confident": 0.0,
    "emotion.bored <- constant.focused": 0.0,
}


@pytest.mark.parametrize("variants", [(), ("simplified", "bias_bored")], ids=["complete", "sb"])
def test_the_shipped_model_has_three_redundancies(variants: tuple[str, ...]) -> None:
    loaded = load_model(MODEL, variants)
    probe, result = _check(loaded, seed=11)
    assert result.deficiency == 3
    groups = {frozenset(g.parameters): g for g in result.redundancies}
    frustrated = _emotion_group("emotion.frustrated", "constant.self_confident")
    bored = _emotion_group("emotion.bored", "constant.focused")
    assert set(groups) == {frozenset(PK_GROUP), frozenset(frustrated), frozenset(bored)}
    scaling = groups[frozenset(PK_GROUP)]
    assert scaling.symmetry is Symmetry.SCALING
    # The two exponential terms' fixed offsets 1 are scaled too: if_true absorbs them.
    weight = "pk.game_difficulty <- rpk.game_difficulty"
    if_true = "rpk.game_difficulty <- input.skipped_puzzle : if_true"
    assert f"{weight} * ({if_true} + 2)" in scaling.combinations
    assert f"{weight} * rpk.game_difficulty <- input.n_hints : slope" in scaling.combinations
    assert groups[frozenset(frustrated)].combinations == (
        "emotion.frustrated <- constant.self_confident - "
        "emotion.frustrated <- belief.nao_offering_rewards [neg]",
        "emotion.frustrated <- constant.self_confident + "
        "emotion.frustrated <- belief.nao_offering_rewards [pos]",
    )
    fixes = resolve_redundancies(probe, result, loaded.spec)
    assert {f.parameter: f.value for f in fixes} == EXPECTED_FIXES
    assert _fixed_rank(probe, EXPECTED_FIXES) == result.n_parameters - 3


def test_the_fixed_model_predicts_the_same_trajectories() -> None:
    """The fixes are a reparameterization: map any point by hand, the residuals agree."""
    loaded = load_model(MODEL)
    probe = make_probe(loaded, seed=2)
    model = probe.residuals.model
    theta = probe.free.theta(probe.draws[0])[0]
    index = {pid: i for i, pid in enumerate(model.parameter_ids)}
    mapped = theta.copy()
    w = theta[index["pk.game_difficulty <- rpk.game_difficulty"]]
    for pid in PK_GROUP:
        if pid.endswith(("slope", "amplitude")):
            mapped[index[pid]] = w * theta[index[pid]]
        elif pid.endswith(("if_true", "if_false")):
            mapped[index[pid]] = w * (theta[index[pid]] + 2) - 2
    for emotion, constant in [
        ("emotion.frustrated", "constant.self_confident"),
        ("emotion.bored", "constant.focused"),
    ]:
        c = theta[index[f"{emotion} <- {constant}"]]
        mapped[index[f"{emotion} <- belief.nao_offering_rewards [neg]"]] -= c
        mapped[index[f"{emotion} <- belief.nao_offering_rewards [pos]"]] += c
    for pid, value in EXPECTED_FIXES.items():
        mapped[index[pid]] = value
    residuals = probe.residuals(np.stack([theta, mapped]))
    assert residuals[1] == pytest.approx(residuals[0], abs=1e-12)


# --- the command ---------------------------------------------------------------------------


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(["check-identifiability", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_full_rank_exits_0(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(capsys, str(_toy(tmp_path, A)))
    assert code == 0
    assert "4 parameters, generic rank 4" in out
    assert "every parameter is structurally identifiable" in out
    assert "1 decision-making parameter(s)" in out


def test_cli_json_names_the_groups_and_exits_1(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, _ = _run(capsys, str(_toy(tmp_path, A, B)), "--format", "json", "--seed", "5")
    assert code == 1
    document = json.loads(out)
    assert (document["n_parameters"], document["rank"], document["seed"]) == (5, 4, 5)
    assert document["redundancies"] == [
        {
            "parameters": [A, B],
            "null_dimension": 1,
            "symmetry": "linear",
            "combinations": [f"{A} + 2 * {B}"],
        }
    ]
    assert [f["parameter"] for f in document["fixes"]] == [A]
    assert document["excluded"] == ["intention.g : threshold"]


def test_cli_variants_on_the_shipped_model(capsys: pytest.CaptureFixture[str]) -> None:
    args = ["--variant", "simplified", "--variant", "bias_bored", "--format", "json"]
    code, out, _ = _run(capsys, str(MODEL), *args)
    document = json.loads(out)
    assert code == 1 and document["variants"] == ["simplified", "bias_bored"]
    assert document["n_parameters"] - document["rank"] == 3
    assert document["seed"] == 0  # the model file's identification seed


def test_cli_unreadable_or_invalid_exits_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, _, err = _run(capsys, str(tmp_path / "missing.yaml"))
    assert code == 2 and "missing.yaml" in err
    bad = _toy(tmp_path, A)
    bad.write_text(bad.read_text().replace("{bounds: [0, 2]}", "{bounds: [0, 2], scale: log9}"))
    code, _, err = _run(capsys, str(bad))
    assert code == 2 and err.count("\n") == 1
    code, _, err = _run(capsys, str(MODEL), "--variant", "no_such_variant")
    assert code == 2 and "no_such_variant" in err


# --- symmetry matching on given null fields ----------------------------------------------------


def _group(field: Any) -> GroupNull:
    """A two-parameter group whose only null direction at theta is field(theta)."""
    theta = np.random.default_rng(0).uniform(0.2, 1.5, (5, 2))

    def residual(draw: int, directions: FloatArray) -> float:
        null = field(theta[draw]) / np.linalg.norm(field(theta[draw]))
        unit = directions / np.linalg.norm(directions, axis=0)
        return float(np.linalg.norm(unit - null[:, None] * (null @ unit), axis=0).max())

    search = [field(t)[:, None] for t in theta]
    return GroupNull(["a", "b"], search, theta, np.zeros(2, bool), residual, 1e-6)


def test_a_scaling_with_other_powers_determines_a_power_product() -> None:
    # a -> a * s, b -> b * s^-2 leaves a * b^(1/2) unchanged.
    symmetry, texts = describe(_group(lambda t: np.array([t[0], -2 * t[1]])))
    assert symmetry is Symmetry.SCALING and texts == ["a * b^0.5"]


def test_a_symmetry_of_no_known_kind_is_described_locally() -> None:
    # a -> a + s, b -> b * e^s: b * e^-a is determined, neither linear nor a scaling.
    symmetry, texts = describe(_group(lambda t: np.array([1.0, t[1]])))
    assert symmetry is Symmetry.LOCAL
    assert len(texts) == 1 and texts[0].startswith("locally: ")
