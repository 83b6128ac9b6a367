"""The NAOqi adapter: a NAO or Pepper robot through the ``qi`` package (extra ``naoqi``).

Speech goes to ``ALTextToSpeech.say``, gestures and the reward to ``ALAnimationPlayer.run``
with an animation path per gesture name. Every remote call, the connection included, waits at
most ``timeout`` seconds; a call that fails, hangs or finds the connection lost is logged and
skipped, and the next call connects again if needed.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

from mmm_toolkit.control.robots import Log, check_options
from mmm_toolkit.errors import RobotError

DEFAULT_URL = "tcp://127.0.0.1:9559"
DEFAULT_TIMEOUT_S = 5.0
#: Gesture names -> paths in NAOqi's default animation library ([posture] is filled in by NAOqi).
DEFAULT_GESTURES: Mapping[str, str] = MappingProxyType(
    {
        "nod": "animations/[posture]/Gestures/Yes_1",
        "wave": "animations/[posture]/Gestures/Hey_1",
        "applause": "animations/Stand/Emotions/Positive/Happy_4",
    }
)
DEFAULT_REWARD_GESTURE = "applause"
NAOQI_OPTIONS = ("url", "timeout", "gestures", "reward")


@dataclass(frozen=True)
class NaoqiSettings:
    """Where the robot listens, how long a call may take, and which animation each gesture plays."""

    url: str = DEFAULT_URL
    timeout_s: float = DEFAULT_TIMEOUT_S
    gestures: Mapping[str, str] = field(default_factory=lambda: DEFAULT_GESTURES)
    reward_gesture: str = DEFAULT_REWARD_GESTURE


def naoqi_settings(options: Mapping[str, str]) -> NaoqiSettings:
    """Settings from string options: ``url``, ``timeout`` (seconds), ``gestures``, ``reward``.

    ``gestures`` is a comma-separated list of ``name=animation/path`` pairs added to (or
    replacing entries of) :data:`DEFAULT_GESTURES`; ``reward`` names the gesture of a reward.
    """
    check_options("naoqi", options, NAOQI_OPTIONS)
    gestures = {**DEFAULT_GESTURES, **_parse_gestures(options.get("gestures", ""))}
    reward = options.get("reward", DEFAULT_REWARD_GESTURE)
    if reward not in gestures:
        raise RobotError(
            f"naoqi option reward={reward!r} is not a gesture "
            f"(fix: use one of {', '.join(sorted(gestures))} or add it to gestures)"
        )
    return NaoqiSettings(
        url=options.get("url", DEFAULT_URL),
        timeout_s=_parse_timeout(options.get("timeout", str(DEFAULT_TIMEOUT_S))),
        gestures=MappingProxyType(gestures),
        reward_gesture=reward,
    )


def _parse_timeout(text: str) -> float:
    try:
        seconds = float(text)
    except ValueError:
        seconds = float("nan")
    if not seconds > 0:
        raise RobotError(
            f"naoqi option timeout={text!r} is not a positive number of seconds (fix: e.g. 5)"
        )
    return seconds


def _parse_gestures(text: str) -> dict[str, str]:
    gestures: dict[str, str] = {}
    for item in filter(None, (part.strip() for part in text.split(","))):
        name, _, path = (piece.strip() for piece in item.partition("="))
        if not name or not path:
            raise RobotError(
                f"naoqi option gestures has {item!r} "
                "(fix: name=animation/path pairs separated by commas)"
            )
        gestures[name] = path
    return gestures


def make_naoqi_robot(*, log: Log, **options: str) -> NaoqiRobot:
    """The NAOqi adapter with its string options (see :func:`naoqi_settings`)."""
    return NaoqiRobot(naoqi_settings(options), log)


class _CallFailed(Exception):
    """A remote step that failed, timed out or was cancelled; its message is logged."""


class NaoqiRobot:
    """A robot reached over the qi protocol; connects at construction and again when needed."""

    def __init__(self, settings: NaoqiSettings, log: Log) -> None:
        try:
            import qi
        except ImportError as error:
            raise RobotError(
                "the naoqi robot needs the qi package (fix: pip install 'mmm-toolkit[naoqi]')"
            ) from error
        # qi's own info and warning lines would interleave with the session's terminal; the
        # adapter reports every failure itself.
        qi.logging.setLevel(qi.logging.LogLevel.Error)
        self._qi: Any = qi
        self._settings = settings
        self._log = log
        self._timeout_ms = max(1, round(settings.timeout_s * 1000))
        self._session: Any = None
        self._services: dict[str, Any] = {}
        try:
            self._connected_session()
        # Reaching the robot later is fine: every action tries again.
        except Exception as error:
            self._log(f"naoqi: {_first_line(error)}; trying again at each action")

    def say(self, text: str) -> None:
        self._call("ALTextToSpeech", "say", text)

    def gesture(self, name: str) -> None:
        path = self._settings.gestures.get(name)
        if path is None:
            known = ", ".join(sorted(self._settings.gestures))
            self._log(f"naoqi: gesture {name!r} skipped: no animation for it (known: {known})")
            return
        self._call("ALAnimationPlayer", "run", path)

    def reward(self) -> None:
        self.gesture(self._settings.reward_gesture)

    def close(self) -> None:
        self._services.clear()
        if self._session is not None:
            self._session.close()
            self._session = None

    def _call(self, service_name: str, method: str, *args: str) -> None:
        try:
            service = self._service(service_name)
            self._await(getattr(service, method)(*args, _async=True))
        # The session must go on whatever the robot does, so no failure may escape.
        except Exception as error:
            # A service restarted on the robot needs a fresh proxy.
            self._services.pop(service_name, None)
            self._log(f"naoqi: {service_name}.{method} skipped: {_first_line(error)}")

    def _service(self, name: str) -> Any:
        """The proxy of service ``name`` on the live session, looked up once per connection."""
        session = self._connected_session()
        if name not in self._services:
            self._services[name] = self._await(session.service(name, _async=True))
        return self._services[name]

    def _connected_session(self) -> Any:
        """The live session, or a new one if there is none or it lost its connection."""
        if self._session is not None and self._session.isConnected():
            return self._session
        self.close()
        session = self._qi.Session()
        try:
            self._await(session.connect(self._settings.url, _async=True))
        except Exception as error:
            session.close()
            reason = _first_line(error)
            raise _CallFailed(f"cannot reach {self._settings.url}: {reason}") from error
        self._session = session
        return session

    def _await(self, future: Any) -> Any:
        """The value of a qi future, waiting at most the timeout (then the call is cancelled)."""
        state = future.wait(self._timeout_ms)
        if state == self._qi.FutureState.FinishedWithValue:
            return future.value()
        if state == self._qi.FutureState.Running:
            future.cancel()
            raise _CallFailed(f"timed out after {self._settings.timeout_s:g} s")
        if state == self._qi.FutureState.FinishedWithError:
            raise _CallFailed(_first_line(future.error()))
        raise _CallFailed("cancelled")


def _first_line(error: object) -> str:
    # qi appends the remote traceback to the message; the log keeps the message only.
    return str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
