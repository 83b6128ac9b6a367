"""Robot adapters: console lines, typed errors, and NAOqi over real qi against local doubles."""

from __future__ import annotations

import io
import re
import socket
import sys
import threading
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from types import ModuleType
from typing import Any

import pytest

from mmm_toolkit.control.naoqi_robot import DEFAULT_GESTURES, naoqi_settings
from mmm_toolkit.control.robots import ConsoleRobot, Robot, make_robot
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


# --- The NAOqi adapter: options (no qi needed) ------------------------------------------------


def test_naoqi_options_add_gestures_to_the_defaults() -> None:
    settings = naoqi_settings(
        {"url": "tcp://10.0.0.7:9559", "timeout": "0.5", "gestures": "nod=my/nod, cheer=my/cheer"}
    )
    assert settings.url == "tcp://10.0.0.7:9559"
    assert settings.timeout_s == 0.5
    assert settings.gestures["nod"] == "my/nod"
    assert settings.gestures["cheer"] == "my/cheer"
    assert settings.gestures["wave"] == DEFAULT_GESTURES["wave"]
    assert settings.reward_gesture == "applause"


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"timeout": "soon"}, "timeout='soon'"),
        ({"timeout": "0"}, "timeout='0'"),
        ({"timeout": "nan"}, "timeout='nan'"),
        ({"gestures": "nod"}, "gestures has 'nod'"),
        ({"gestures": "=my/nod"}, "gestures has '=my/nod'"),
        ({"reward": "cheer"}, "reward='cheer' is not a gesture"),
        ({"volume": "3"}, "no option volume"),
    ],
)
def test_bad_naoqi_options_are_robot_errors(options: dict[str, str], message: str) -> None:
    with pytest.raises(RobotError, match=re.escape(message)):
        naoqi_settings(options)


def test_factory_checks_naoqi_options_before_connecting() -> None:
    with pytest.raises(RobotError, match="timeout='-1'"):
        make_robot("naoqi", url="tcp://127.0.0.1:9559", timeout="-1")


def test_naoqi_robot_without_qi_is_a_robot_error(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "qi", None)  # makes `import qi` fail
    with pytest.raises(RobotError, match=r"mmm-toolkit\[naoqi\]"):
        make_robot("naoqi")


# --- The NAOqi adapter over the real qi protocol, against local doubles -----------------------


class RecordingService:
    """ALTextToSpeech or ALAnimationPlayer that records the text said or the animation run."""

    def __init__(self) -> None:
        self.calls: list[str] = []

    def say(self, text: str) -> None:
        self.calls.append(text)

    def run(self, path: str) -> None:
        self.calls.append(path)


class HangingTextToSpeech:
    """ALTextToSpeech whose say never returns until released (at the latest after 10 s)."""

    def __init__(self) -> None:
        self.release = threading.Event()

    def say(self, text: str) -> None:
        self.release.wait(10)


class FailingAnimationPlayer:
    """ALAnimationPlayer whose run raises, as a robot with its motors off does."""

    def run(self, path: str) -> None:
        raise RuntimeError(f"motors are off, cannot run {path}")


@dataclass
class LoopbackRobotServer:
    """A standalone qi session on 127.0.0.1 serving doubles of the robot's services."""

    session: Any
    services: dict[str, object]

    @property
    def url(self) -> str:
        return str(self.session.endpoints()[0])

    def stop(self) -> None:
        for service in self.services.values():
            if isinstance(service, HangingTextToSpeech):
                service.release.set()
        self.session.close()


ServeRobot = Callable[..., LoopbackRobotServer]
OpenRobot = Callable[..., Robot]


@pytest.fixture
def qi() -> ModuleType:
    """The qi package; the test is skipped when the optional extra is not installed."""
    module: ModuleType = pytest.importorskip("qi")
    return module


@pytest.fixture
def serve(qi: ModuleType) -> Iterator[ServeRobot]:
    """Starts loopback servers with the given services; stops every one after the test."""
    servers: list[LoopbackRobotServer] = []

    def start(**services: object) -> LoopbackRobotServer:
        session = qi.Session()
        session.listenStandalone("tcp://127.0.0.1:0")
        for name, service in services.items():
            session.registerService(name, service)
        servers.append(LoopbackRobotServer(session, services))
        return servers[-1]

    yield start
    for server in servers:
        server.stop()


@pytest.fixture
def failures() -> list[str]:
    return []


@pytest.fixture
def open_robot(failures: list[str]) -> Iterator[OpenRobot]:
    """Makes NAOqi adapters that log into ``failures``; closes every one after the test."""
    robots: list[Robot] = []

    def open_(**options: str) -> Robot:
        robots.append(make_robot("naoqi", log=failures.append, **options))
        return robots[-1]

    yield open_
    for robot in robots:
        robot.close()


def test_naoqi_robot_speaks_and_animates_over_qi(
    serve: ServeRobot, open_robot: OpenRobot, failures: list[str]
) -> None:
    speech, animation = RecordingService(), RecordingService()
    server = serve(ALTextToSpeech=speech, ALAnimationPlayer=animation)
    robot = open_robot(url=server.url, gestures="nod=test/nod,cheer=test/cheer", reward="cheer")
    robot.say("Well done!")
    robot.gesture("nod")
    robot.gesture("wave")
    robot.reward()
    assert speech.calls == ["Well done!"]
    assert animation.calls == ["test/nod", DEFAULT_GESTURES["wave"], "test/cheer"]
    assert failures == []


def test_naoqi_service_that_raises_is_logged_and_the_session_goes_on(
    serve: ServeRobot, open_robot: OpenRobot, failures: list[str]
) -> None:
    speech = RecordingService()
    server = serve(ALTextToSpeech=speech, ALAnimationPlayer=FailingAnimationPlayer())
    robot = open_robot(url=server.url)
    robot.reward()
    robot.say("still here")
    assert speech.calls == ["still here"]
    assert len(failures) == 1
    assert failures[0].startswith("naoqi: ALAnimationPlayer.run skipped: ")
    assert f"motors are off, cannot run {DEFAULT_GESTURES['applause']}" in failures[0]


def test_naoqi_service_that_hangs_times_out_and_the_session_goes_on(
    serve: ServeRobot, open_robot: OpenRobot, failures: list[str]
) -> None:
    animation = RecordingService()
    server = serve(ALTextToSpeech=HangingTextToSpeech(), ALAnimationPlayer=animation)
    robot = open_robot(url=server.url, timeout="0.2")
    robot.say("are you there?")
    robot.gesture("nod")
    assert failures == ["naoqi: ALTextToSpeech.say skipped: timed out after 0.2 s"]
    assert animation.calls == [DEFAULT_GESTURES["nod"]]


def test_naoqi_missing_service_and_unknown_gesture_are_logged(
    serve: ServeRobot, open_robot: OpenRobot, failures: list[str]
) -> None:
    server = serve(ALTextToSpeech=RecordingService())
    robot = open_robot(url=server.url)
    robot.gesture("bow")
    robot.gesture("nod")
    assert len(failures) == 2
    assert failures[0].startswith("naoqi: gesture 'bow' skipped: no animation for it")
    assert failures[1].startswith("naoqi: ALAnimationPlayer.run skipped: ")
    assert "ALAnimationPlayer" in failures[1].removeprefix("naoqi: ALAnimationPlayer.run")


def test_naoqi_lost_connection_is_logged_and_the_session_goes_on(
    serve: ServeRobot, open_robot: OpenRobot, failures: list[str]
) -> None:
    speech = RecordingService()
    server = serve(ALTextToSpeech=speech)
    robot = open_robot(url=server.url, timeout="0.5")
    robot.say("one")
    server.stop()
    robot.say("two")
    assert speech.calls == ["one"]
    assert len(failures) == 1
    assert failures[0].startswith("naoqi: ALTextToSpeech.say skipped: ")


def _closed_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


@pytest.mark.usefixtures("qi")
def test_naoqi_closed_port_is_logged_not_raised(open_robot: OpenRobot, failures: list[str]) -> None:
    url = f"tcp://127.0.0.1:{_closed_port()}"
    robot = open_robot(url=url, timeout="0.5")
    robot.say("hello")
    robot.reward()
    assert len(failures) == 3  # the connection at construction, then each action
    assert failures[0].startswith(f"naoqi: cannot reach {url}: ")
    assert failures[1].startswith(f"naoqi: ALTextToSpeech.say skipped: cannot reach {url}: ")
    assert failures[2].startswith(f"naoqi: ALAnimationPlayer.run skipped: cannot reach {url}: ")


@pytest.mark.usefixtures("qi")
def test_naoqi_default_log_is_a_line_on_stderr(capsys: pytest.CaptureFixture[str]) -> None:
    robot = make_robot("naoqi", url=f"tcp://127.0.0.1:{_closed_port()}", timeout="0.5")
    robot.say("hello")
    robot.close()
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 2
    assert all(line.startswith("robot failure: naoqi: ") for line in lines)
