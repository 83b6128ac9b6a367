"""The compiled control problem: candidate order, cost, constraint tiers, the choice."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mmm_toolkit.api import LoadedModel, validate_file
from mmm_toolkit.control.problem import ControlProblem, choose

SHIPPED_MODEL = Path(__file__).resolve().parents[2] / "models" / "chess_nao.yaml"


def test_candidates_first_input_slowest(chess: LoadedModel) -> None:
    problem = ControlProblem.from_spec(chess.spec, chess.compile())
    assert problem.candidate_ids == ("input.puzzle_difficulty", "input.reward_given")
    assert problem.candidates.tolist() == [[d, r] for d in range(6) for r in (0, 1)]
    assert problem.allowed(False).tolist() == [0, 2, 4, 6, 8, 10]
    assert problem.allowed(True).tolist() == list(range(12))


def test_cost_clips_then_takes_abs(chess: LoadedModel) -> None:
    model = chess.compile()
    problem = ControlProblem.from_spec(chess.spec, model)
    x = np.zeros((1, len(model.slots)))
    value = {
        "emotion.frustrated": 1.7,  # clipped to 1
        "emotion.bored": -0.25,
        "goal.quit_game": -3.0,  # clipped to -1
        "goal.skip_puzzle": 0.5,
        "belief.game_difficulty": -0.6,  # |.|
    }
    for variable_id, v in value.items():
        x[0, model.slot(variable_id)] = v
    assert problem.cost(x, np.ones(1)) == 1 - 0.25 - 1 + 0.5 + 0.6
    two = np.stack([x[0], x[0]])
    assert problem.cost(two, np.array([1.0, 0.5])) == 1.5 * (1 - 0.25 - 1 + 0.5 + 0.6)


def test_status_tiers(chess: LoadedModel) -> None:
    model = chess.compile()
    problem = ControlProblem.from_spec(chess.spec, model)
    actions = np.zeros((3, 1, len(model.decision.action_ids)), dtype=bool)
    actions[1, 0, model.decision.action_ids.index("action.quit_game")] = True
    assert problem.status(actions).tolist() == [0, 2, 0]


def test_the_complete_model_relaxes_soft_constraints_first() -> None:
    # statuses: 0 meets all, 1 only the hard ones, 2 breaks a hard one
    cost = np.array([0.1, -1.0, 0.3, 0.3, -2.0])
    assert choose(cost, np.array([1, 1, 0, 0, 2]))[0] == 2  # tie 0.3: the first
    assert choose(cost, np.array([1, 1, 2, 2, 2]))[0] == 1
    index, reason = choose(cost, np.array([2, 2, 2, 2, 2]))
    assert index == 4 and "hard" in reason


def test_validation_names_bad_control_ids(tmp_path: Path) -> None:
    text = SHIPPED_MODEL.read_text(encoding="utf-8")
    text = text.replace("difficulty: input.puzzle_difficulty", "difficulty: input.n_hints")
    text = text.replace("hidden: {belief.nao_offering_rewards: -1}", "hidden: {input.n_hints: 1}")
    text = text.replace("values: {input.n_hints: 0,", "values: {input.hints: 0,")
    path = tmp_path / "model.yaml"
    path.write_text(text, encoding="utf-8")
    report = validate_file(path)
    messages = [p.message for p in report.problems if p.check == "control"]
    assert any("'input.n_hints' is not one of the control candidates" in m for m in messages)
    assert any("'input.hints' is not a declared input" in m for m in messages)
    assert any("'input.n_hints' is not a declared state" in m for m in messages)
