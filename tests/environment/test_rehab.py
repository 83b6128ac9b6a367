"""The rehabilitation context, declared only in YAML: validate, draw, fit, check, control."""

from __future__ import annotations

import functools
import io
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from mmm_toolkit.api import load_model
from mmm_toolkit.cli.main import main
from mmm_toolkit.environment.distributions import draw
from mmm_toolkit.environment.play import DeclaredPlayer
from mmm_toolkit.environment.spec import Bernoulli, Constant, Exp, Linear, Poisson, Uniform
from mmm_toolkit.environment.terminal import Outcome, controlled_session
from mmm_toolkit.live.console import Console, StreamReader
from mmm_toolkit.participants import EpisodeOutcome, Point, _Bystander
from mmm_toolkit.protocol import DataPoints, Episode, SessionPlan
from mmm_toolkit.spec.loader import load_model_document
from mmm_toolkit.validate import validate_document

REPO = Path(__file__).resolve().parents[2]
MODEL = REPO / "models" / "rehab_coach.yaml"


def test_the_rehab_model_validates_without_warnings() -> None:
    report = validate_document(load_model_document(MODEL))
    assert report.ok and report.problems == ()
    assert report.spec is not None and report.spec.environment is not None


def _problems(tmp_path: Path, old: str, new: str) -> tuple[list[str], list[str]]:
    text = MODEL.read_text(encoding="utf-8")
    assert old in text
    path = tmp_path / "m.yaml"
    path.write_text(text.replace(old, new, 1), encoding="utf-8")
    report = validate_document(load_model_document(path))
    lines = path.read_text(encoding="utf-8").splitlines()
    return [p.as_text() for p in report.problems], lines


def test_an_input_the_environment_misses_is_located_with_its_fix(tmp_path: Path) -> None:
    problems, lines = _problems(
        tmp_path, "      input.reported_pain:\n", "      input.reported_pains:\n"
    )
    unknown = [p for p in problems if "environment.unknown-input" in p]
    missing = [p for p in problems if "environment.missing-input" in p]
    assert len(unknown) == 1 and len(missing) == 1
    line = lines.index("      input.reported_pains:") + 1
    assert f"m.yaml:{line}:7:" in unknown[0] and "did you mean 'input.reported_pain'" in unknown[0]
    assert "add input.reported_pain with its distribution" in missing[0]


def test_an_expression_may_not_name_a_drawn_input(tmp_path: Path) -> None:
    problems, _ = _problems(
        tmp_path, "      sigma: 0.3\n", "      sigma: {exp: {input.pauses: 1}}\n"
    )
    assert any("environment.expression-input" in p and "'input.pauses'" in p for p in problems)


def test_a_rule_level_outside_the_candidates_is_an_error(tmp_path: Path) -> None:
    problems, _ = _problems(tmp_path, "[4, 2, 0, 1, 3]", "[4, 2, 0, 1, 9]")
    assert any("environment.rule-level" in p and "use one of 0, 1, 2, 3, 4" in p for p in problems)


def test_an_unknown_distribution_is_a_schema_error(tmp_path: Path) -> None:
    problems, _ = _problems(tmp_path, "distribution: poisson", "distribution: gamma")
    assert any("unknown distribution 'gamma'" in p and "'poisson'" in p for p in problems)


def test_draws_are_the_quantiles_of_the_declared_distributions() -> None:
    x = {"input.level": 2.0, "emotion.e": -0.5}
    assert Exp(exp={"intercept": 1.0, "input.level": 0.5}).value(x) == pytest.approx(np.exp(2.0))
    assert Linear(linear={"intercept": 1.0, "emotion.e": 2.0}).value(x) == pytest.approx(0.0)
    assert draw(Constant(distribution="constant", value=3.5), 0.9, x) == 3.5
    assert draw(Uniform(distribution="uniform", low=2, high=6), 0.25, x) == pytest.approx(3.0)
    bernoulli = Bernoulli(distribution="bernoulli", p=0.3)
    assert [draw(bernoulli, u, x) for u in (0.69, 0.71)] == [0.0, 1.0]
    # Poisson(1): P(0) = 0.368, P(<= 1) = 0.736, P(<= 2) = 0.920.
    poisson = Poisson(distribution="poisson", mean=1.0)
    assert [draw(poisson, u, x) for u in (0.3, 0.5, 0.8, 0.95)] == [0.0, 1.0, 2.0, 3.0]


@functools.cache
def _player() -> DeclaredPlayer:
    spec = load_model(MODEL).spec
    assert spec.environment is not None
    return DeclaredPlayer(spec, spec.environment)


def _episode(level: int, seed: int, state: dict[str, float]) -> tuple[list[Point], EpisodeOutcome]:
    player = _player()
    plan = SessionPlan(1, (), DataPoints())
    respondent = _Bystander(state)  # states that never change, never acting
    episode = Episode(0, 0, level, rewarded=True)
    outcome = player.play_episode(plan, episode, respondent, np.random.default_rng(seed))
    return respondent.points, outcome


def test_more_intensity_means_fewer_repetitions_and_more_pain() -> None:
    """Per stretch: repetitions ~ Poisson(exp(2.2 - 0.3 * level)), pain ~ N(1 + 1.2 level, 1)."""
    low = [_episode(0, seed, {})[0] for seed in range(200)]
    high = [_episode(4, seed, {})[0] for seed in range(200)]
    for a, b in zip(low, high, strict=True):  # one uniform per draw: monotone seed by seed
        assert b[1].inputs["input.repetitions"] <= a[1].inputs["input.repetitions"]
    mean_low = np.mean([p[1].inputs["input.repetitions"] for p in low])
    mean_high = np.mean([p[1].inputs["input.repetitions"] for p in high])
    assert mean_low == pytest.approx(2 * np.exp(2.2), rel=0.05)
    assert mean_high / mean_low == pytest.approx(np.exp(-1.2), rel=0.1)
    pain = np.mean([p[0].inputs["input.reported_pain"] for p in high])
    assert pain == pytest.approx(5.8, abs=0.2)


def test_an_episode_accumulates_repetitions_and_rewards_its_end() -> None:
    points, outcome = _episode(2, 7, {"emotion.discouraged": 0.5})
    mid, end = points
    assert (mid.kind, end.kind) == ("mid", "end") and 0 < mid.time < end.time
    assert end.inputs["input.repetitions"] >= mid.inputs["input.repetitions"]
    assert end.inputs["input.set_seconds"] == pytest.approx(end.time)
    assert mid.inputs["input.encouragement_given"] == 0.0
    assert end.inputs["input.encouragement_given"] == 1.0 and outcome.rewarded
    assert all(p.inputs["input.exercise_intensity"] == 2.0 for p in points)
    assert 0 <= mid.inputs["input.reported_pain"] <= 10


def test_the_same_seed_draws_the_same_episode() -> None:
    state = {"belief.exercise_difficulty": 0.3}
    assert _episode(3, 11, state) == _episode(3, 11, state)
    assert _episode(3, 11, state)[0] != _episode(3, 12, state)[0]


@pytest.fixture(scope="module")
def cohort(tmp_path_factory: pytest.TempPathFactory) -> Path:
    output = tmp_path_factory.mktemp("rehab")
    arguments = ["simulate-cohort", str(MODEL), "--participants", "2", "--seed", "4"]
    assert main([*arguments, "-o", str(output / "cohort")]) == 0
    return output


def test_a_cohort_draws_without_a_plug_in(cohort: Path) -> None:
    document = yaml.safe_load((cohort / "cohort" / "cohort.yaml").read_text(encoding="utf-8"))
    assert document["protocol"] == "rehab_training" and document["seed"] == 4
    sessions = pd.read_csv(cohort / "cohort" / "sim001" / "sessions.csv")
    assert set(sessions["session"]) == {1, 2}
    points = sessions[sessions["kind"].isin(["mid", "end"])]
    assert set(points["input.exercise_intensity"]) <= {0, 1, 2, 3, 4}
    ends = sessions[sessions["kind"] == "end"]
    assert (ends["input.encouragement_given"] * ends["input.set_stopped"]).sum() == 0
    mids = sessions[sessions["kind"] == "mid"]
    assert mids["input.encouragement_given"].sum() == 0


@pytest.fixture(scope="module")
def fitted(cohort: Path) -> Path:
    data = cohort / "cohort" / "sim001" / "sessions.csv"
    out = cohort / "fit"
    arguments = ["fit", str(MODEL), str(data), "--starts", "2", "--no-simplify", "--quiet"]
    assert main([*arguments, "-o", str(out)]) == 0
    return out


def test_a_reduced_fit_runs_and_check_gives_a_verdict(
    fitted: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    document = json.loads((fitted / "fit.json").read_text(encoding="utf-8"))
    assert "parameters_in_input_model" in document
    capsys.readouterr()
    code = main(["check", str(MODEL), "--params", str(fitted / "parameters.yaml")])
    assert code in (0, 1)
    assert "verdict: " in capsys.readouterr().out


@pytest.mark.parametrize("controller", ["mbc", "rule"])
def test_a_controlled_session_runs(cohort: Path, fitted: Path, controller: str) -> None:
    truth = cohort / "cohort" / "sim001" / "truth.yaml"
    out = cohort / f"control_{controller}"
    arguments = ["control", str(MODEL), "--fitted", str(fitted), "--truth", str(truth)]
    assert main([*arguments, "--controller", controller, "-o", str(out)]) == 0
    document = yaml.safe_load((out / "control.yaml").read_text(encoding="utf-8"))
    assert document["session_file"] == "the model's environment.session"
    summary = document["summary"]
    assert summary["episodes"] >= 1 and np.isfinite(summary["mean_true_cost"])
    sessions = pd.read_csv(out / "sessions.csv")
    assert set(sessions["session"]) == {3}


def test_a_live_session_writes_what_the_person_typed(fitted: Path, tmp_path: Path) -> None:
    from mmm_toolkit.control.session import PolicySettings, make_policy, read_fit

    loaded = load_model(MODEL)
    spec = loaded.spec
    assert spec.environment is not None
    session = spec.environment.session
    policy, _ = make_policy(
        loaded, read_fit(fitted), PolicySettings("rule"), session, spec.environment.protocol
    )
    answers = ["5"] * 5
    typed = ["8", "1", "3", *answers, "n", "15", "2", "x", "4", *answers, "quit", *answers]
    out = io.StringIO()
    console = Console(StreamReader(io.StringIO("\n".join(typed) + "\n")), out)
    ticks = iter(range(1000))
    outcome, rows = controlled_session(
        spec, spec.environment.protocol, policy, participant="p1", session=3,
        out=tmp_path / "s.csv", seed=0, console=console, clock=lambda: float(next(ticks)),
    )  # fmt: skip
    assert (outcome, rows) == (Outcome.QUIT, 3)
    table = pd.read_csv(tmp_path / "s.csv")
    assert list(table["kind"]) == ["mid", "end", "quit"]
    assert list(table["input.repetitions"][:2]) == [8, 15]
    assert list(table["input.reported_pain"][:2]) == [3, 4]
    assert list(table["input.exercise_intensity"][:2]) == [4, 4]  # the rule robot's first level
    assert table["emotion.bored:raw"].tolist() == [5, 5, 5]
    assert "Please type a number" in out.getvalue()
    assert "robot: Next set (1)" in out.getvalue()
