"""Robot adapters: the console adapter's lines and the factory's typed errors."""

from __future__ import annotations

import io

import pytest

from mmm_toolkit.control.robots import ConsoleRobot, make_robot
from mmm_toolkit.errors import RobotError


def test_console_robot_writes_one_line_per_action() -> None:
    stream = io.StringIO()
    robot = ConsoleRobot(stream)
    robot.say("Well done!")
    robot.gesture("nod")
    robot.reward()
    robot.close()
    assert stream.getvalue().splitlines() == [
        "robot: Well done!",
        "robot gesture: nod",
        "robot: reward",
    ]


def test_factory_console_robot_writes_to_stdout(capsys: pytest.CaptureFixture[str]) -> None:
    robot = make_robot("console")
    robot.say("Hello")
    robot.close()
    assert capsys.readouterr().out == "robot: Hello\n"


def test_unknown_robot_name_is_a_robot_error() -> None:
    with pytest.raises(RobotError, match="unknown robot 'pepper'"):
        make_robot("pepper")


def test_unknown_console_option_is_a_robot_error() -> None:
    with pytest.raises(RobotError, match="no option volume"):
        make_robot("console", volume="3")
