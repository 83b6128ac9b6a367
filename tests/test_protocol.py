"""The study protocol as data: episode plans, rewards, and located errors of protocol files."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from mmm_toolkit.errors import InputUnreadableError
from mmm_toolkit.protocol import (
    AfterGroups,
    Protocol,
    ProtocolError,
    difficulty_sequence,
    expand_session,
    load_protocol,
    reward_flags,
)

PROTOCOL = """\
protocol: 1
name: test_protocol
group_size: 3
max_episodes: 30
rewards: {per_group: 1}
data_points: {timer_seconds: 200}
events:
  quit: {action: action.stop, at: [mid, end, timer]}
questionnaires:
  end: {states: measured, actions: [action.ask]}
  help: {states: [goal.help]}
sessions:
  - session: 1
    groups: [0, 2, 4, 4, 2, 0]
  - session: 2
    groups: [5, 3, 1, 1, 3, 5]
    max_episodes: 7
    after_groups: stop
"""


def _line(text: str, needle: str) -> int:
    return text[: text.index(needle)].count("\n") + 1


@pytest.fixture
def protocol(tmp_path: Path) -> Protocol:
    path = tmp_path / "protocol.yaml"
    path.write_text(PROTOCOL, encoding="utf-8")
    return load_protocol(path)


def _errors(tmp_path: Path, text: str) -> list[tuple[int, str]]:
    path = tmp_path / "bad.yaml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ProtocolError) as caught:
        load_protocol(path)
    assert all(p.location.file == str(path) for p in caught.value.problems)
    return [(p.location.line, p.message) for p in caught.value.problems]


# --- episode plans ---------------------------------------------------------------------------


def test_difficulties_come_in_groups_and_repeat_after_the_groups_run_out() -> None:
    sequence = difficulty_sequence([0, 2, 4, 4, 2, 0], 3, 30, AfterGroups.REPEAT)
    first = [0, 0, 0, 2, 2, 2, 4, 4, 4, 4, 4, 4, 2, 2, 2, 0, 0, 0]
    assert sequence[:18] == first
    assert sequence[18:] == first[:12]
    assert len(sequence) == 30


def test_max_episodes_and_stop() -> None:
    assert difficulty_sequence([5, 3], 3, 4, AfterGroups.REPEAT) == [5, 5, 5, 3]
    assert difficulty_sequence([5, 3], 3, 30, AfterGroups.STOP) == [5, 5, 5, 3, 3, 3]


def test_expanding_a_session(protocol: Protocol) -> None:
    plan = expand_session(protocol, 1, np.random.default_rng(0))
    assert plan.session == 1
    assert [e.index for e in plan.episodes] == list(range(30))
    assert [e.group for e in plan.episodes] == [i // 3 for i in range(30)]
    assert [e.difficulty for e in plan.episodes[:6]] == [0, 0, 0, 2, 2, 2]
    assert plan.data_points.timer_seconds == 200
    assert plan.data_points.mid and plan.data_points.end


def test_session_overrides(protocol: Protocol) -> None:
    plan = expand_session(protocol, 2, np.random.default_rng(0))
    assert [e.difficulty for e in plan.episodes] == [5, 5, 5, 3, 3, 3, 1]
    # The last group is cut short by max_episodes; its reward falls on its only episode.
    assert plan.episodes[-1].rewarded


def test_one_reward_per_group(protocol: Protocol) -> None:
    for seed in range(20):
        plan = expand_session(protocol, 1, np.random.default_rng(seed))
        per_group = Counter(e.group for e in plan.episodes if e.rewarded)
        assert per_group == dict.fromkeys(range(10), 1)


def test_reward_positions_are_uniform_within_the_group() -> None:
    rng = np.random.default_rng(1)
    positions = Counter(
        flags.index(True) for flags in (reward_flags(3, 3, 1, rng) for _ in range(3000))
    )
    assert set(positions) == {0, 1, 2}
    assert all(abs(count / 3000 - 1 / 3) < 0.04 for count in positions.values())


def test_rewards_per_group_are_distinct_and_may_be_none() -> None:
    rng = np.random.default_rng(2)
    assert sum(reward_flags(9, 3, 2, rng)) == 6
    assert sum(reward_flags(9, 3, 0, rng)) == 0
    assert reward_flags(4, 3, 3, rng) == [True] * 4


def test_plans_are_deterministic_per_seed(protocol: Protocol) -> None:
    def rewarded(seed: int) -> list[bool]:
        plan = expand_session(protocol, 1, np.random.default_rng(seed))
        return [e.rewarded for e in plan.episodes]

    assert rewarded(7) == rewarded(7)
    assert rewarded(7) != rewarded(8)


def test_unknown_session(protocol: Protocol) -> None:
    with pytest.raises(KeyError, match="no session 3"):
        expand_session(protocol, 3, np.random.default_rng(0))


def test_questionnaire_defaults(protocol: Protocol) -> None:
    assert protocol.questionnaire("mid").states == "measured"
    assert protocol.questionnaire("end").actions == ["action.ask"]
    assert protocol.questionnaire("help").states == ["goal.help"]
    assert protocol.questionnaire("quit").states == "measured"
    assert protocol.events.quit is not None and protocol.events.skip is None


# --- located errors --------------------------------------------------------------------------


def test_schema_errors_are_located(tmp_path: Path) -> None:
    text = PROTOCOL.replace("group_size: 3", "group_size: 0")
    text = text.replace("rewards: {per_group: 1}", "rewards: {per_group: 1, extra: 2}")
    text = text.replace("at: [mid, end, timer]", "at: [mid, middle]")
    text = text.replace("groups: [0, 2, 4, 4, 2, 0]", "groups: [0, -2]")
    errors = _errors(tmp_path, text)
    expected = {
        _line(text, "group_size: 0"): "group_size",
        _line(text, "extra: 2"): "rewards.extra: unknown field",
        _line(text, "middle"): "events.quit.at.1",
        _line(text, "[0, -2]"): "sessions.0.groups.1",
    }
    for line, start in expected.items():
        assert any(found == line and message.startswith(start) for found, message in errors), (
            line,
            start,
            errors,
        )
    assert len(errors) == 4


def test_a_bad_action_id_and_a_missing_field(tmp_path: Path) -> None:
    text = PROTOCOL.replace("action.stop", "stop").replace("max_episodes: 30\n", "")
    errors = _errors(tmp_path, text)
    assert (_line(text, "{action: stop"), "events.quit.action: String should match pattern") in [
        (line, message[: len("events.quit.action: String should match pattern")])
        for line, message in errors
    ]
    assert any(message == "max_episodes: missing required field" for _, message in errors)


def test_rules_across_fields_are_located(tmp_path: Path) -> None:
    text = PROTOCOL.replace("per_group: 1", "per_group: 4").replace("session: 2", "session: 1")
    text += "name: again\n"
    errors = _errors(tmp_path, text)
    assert (_line(text, "name: again"), "name: key given twice") in errors
    assert any(
        line == _line(text, "per_group: 4") and "4 rewards per group" in message
        for line, message in errors
    )
    repeated = text.index("- session: 1", text.index("- session: 1") + 1)
    assert (
        text[:repeated].count("\n") + 1,
        "sessions.1.session: session 1 is listed more than once",
    ) in errors
    # A shared setting that breaks the rule in two sessions is one problem.
    assert sum("rewards per group" in message for _, message in errors) == 1


def test_error_message_lists_every_problem(tmp_path: Path) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(PROTOCOL.replace("group_size: 3", "group_size: x"), encoding="utf-8")
    with pytest.raises(ProtocolError, match=rf"{path}:\d+:\d+: error \[protocol.schema\]"):
        load_protocol(path)


def test_unreadable_files(tmp_path: Path) -> None:
    with pytest.raises(InputUnreadableError, match="no such file"):
        load_protocol(tmp_path / "missing.yaml")
    (tmp_path / "list.yaml").write_text("- 1\n- 2\n", encoding="utf-8")
    with pytest.raises(InputUnreadableError, match="not a mapping"):
        load_protocol(tmp_path / "list.yaml")
