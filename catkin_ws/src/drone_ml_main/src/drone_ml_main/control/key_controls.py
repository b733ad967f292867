"""Key controls of thesis 2.5 (tables 2.2 and 2.3): command parsing, press semantics, point-follow completion.

Pure logic, no ROS. A key command is the text published on /key_control: a single key name ('e', 'r', 'o',
'h', 'k', 'x', 'q', 'w', 's', 'a', 'd', 'Up', 'Down', 'Left', 'Right') or "g x y z" (point follow, local ENU
metres).

A point follow target further than MAX_GOTO_DISTANCE from the local origin is refused (KeyCommandError): no
field of the thesis is kilometres wide, so such a point is a typo or a unit slip ('g 1e9 0 0').

Velocities are in the thesis's command frame (2.1.4): centred on the UAV, x-y plane level, turning with the
heading; axes FLU (x forward, y left, z up), so 'd' (strafe right, "strafe velocity > 0" in table 2.2) is
-y. Yaw rate is positive counter-clockwise seen from above ('Left').
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Dict, NamedTuple, Optional, Sequence, Tuple

from drone_ml_main import params


Vec3 = Tuple[float, float, float]


class KeyCommandError(ValueError):
    """A /key_control text that is not a valid key command."""


class CommanderAction(enum.Enum):
    """Client method a key implies (table 2.2); the value is the method name: a Commander's, but RESET_POSE's, which
    is SimulatorServices' (drone_ml_main.control.sim_services)."""

    ARM = "setArm"
    AUTO_RTL = "setAutoRTLMode"
    OFFBOARD = "setOffboardMode"
    HOLD = "setHoldMode"
    RESET_POSE = "setModelStateDrone"
    GOTO = "setControlPosMode"


class Axis(enum.Enum):
    """Velocity axes of the command frame."""

    X = "x"        # forward (+) / backward (-)
    Y = "y"        # left (+) / right (-)
    Z = "z"        # up (+) / down (-)
    YAW = "yaw"    # counter-clockwise (+) / clockwise (-)


# Directional key -> (axis, sign in the FLU command frame).
DIRECTIONAL_KEYS: Dict[str, Tuple[Axis, int]] = {
    "w": (Axis.X, +1),
    "s": (Axis.X, -1),
    "a": (Axis.Y, +1),
    "d": (Axis.Y, -1),
    "Up": (Axis.Z, +1),
    "Down": (Axis.Z, -1),
    "Left": (Axis.YAW, +1),
    "Right": (Axis.YAW, -1),
}

# Table 2.2, in its order: key -> description.
KEY_DESCRIPTIONS: Dict[str, str] = {
    "e": "set the UAV to ARMED",
    "r": "set the UAV to AUTO.RTL",
    "g": "OFFBOARD, fly to the point x y z (local frame, m), then AUTO.LOITER",
    "o": "set OFFBOARD mode",
    "h": "stop the UAV and set AUTO.LOITER",
    "k": "move the UAV to the start point (wait for sensor recalibration before take-off)",
    "x": "OFFBOARD, switch between normal and fast speeds",
    "q": "stop the UAV completely (OFFBOARD)",
    "w": "OFFBOARD, forward velocity > 0",
    "s": "OFFBOARD, forward velocity < 0",
    "d": "OFFBOARD, strafe right",
    "a": "OFFBOARD, strafe left",
    "Down": "OFFBOARD, vertical velocity < 0",
    "Up": "OFFBOARD, vertical velocity > 0",
    "Right": "OFFBOARD, yaw rate < 0 (clockwise)",
    "Left": "OFFBOARD, yaw rate > 0 (counter-clockwise)",
}

SINGLE_KEYS: Tuple[str, ...] = tuple(k for k in KEY_DESCRIPTIONS if k != "g")
GOTO_KEY = "g"

#: m, the furthest point follow target from the local origin. The simulated PX4 refuses position setpoints
#: beyond the same norm (uav_sim_bridge/fcu/setpoints.py MAX_POSITION_NORM, and fcu/mission.py for mission
#: items); it is repeated here because drone_ml_main must not import the simulator (it also flies real PX4).
MAX_GOTO_DISTANCE: float = 10000.0


@dataclass(frozen=True)
class KeyCommand:
    """A parsed key command; ``point`` (local ENU, m) is set only for 'g'."""

    key: str
    point: Optional[Vec3] = None

    def to_text(self) -> str:
        """The /key_control text of this command (inverse of parse_key_command)."""
        if self.point is None:
            return self.key
        return " ".join([self.key] + [repr(float(v)) for v in self.point])


class VelocityCommand(NamedTuple):
    """Velocity setpoint in the command frame: m/s (FLU) and yaw rate rad/s (CCW > 0)."""

    vx: float
    vy: float
    vz: float
    yaw_rate: float


ZERO_VELOCITY = VelocityCommand(0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class KeyResult:
    """What a key press asks for.

    ``velocity``: the new velocity setpoint, or None to leave the streamed setpoint alone.
    ``actions``: Commander methods to call, in order (OFFBOARD only matters when not already in it).
    ``goto``: the point to fly to for 'g'.
    """

    velocity: Optional[VelocityCommand]
    actions: Tuple[CommanderAction, ...] = ()
    goto: Optional[Vec3] = None


def _shown(text: object, limit: int = 60) -> str:
    """repr(text) cut to ``limit`` characters: a refusal is logged, and a megabyte message must not be."""
    shown = repr(text)
    return shown if len(shown) <= limit else shown[:limit - 3] + "..."


def _parse_float(token: str, text: str) -> float:
    value: Optional[float]
    try:
        value = float(token)
    except ValueError:
        value = None
    if value is None or not math.isfinite(value):
        what = "a number" if value is None else "a finite number"
        raise KeyCommandError(f"bad point follow command {_shown(text)}: {_shown(token, 30)} is not {what}")
    return value


def check_goto_point(point: Sequence[float]) -> Vec3:
    """The point follow target as a float triple; KeyCommandError when it is not three finite numbers within
    MAX_GOTO_DISTANCE (m) of the local origin.

    :param point: x, y, z in the local ENU frame, m.
    """
    try:
        x, y, z = (float(v) for v in point)
    except (TypeError, ValueError):
        raise KeyCommandError(f"a point follow target is x, y and z in m, got {_shown(point)}") from None
    if not all(math.isfinite(v) for v in (x, y, z)):
        raise KeyCommandError(f"point follow target ({x:g}, {y:g}, {z:g}) is not finite")
    distance = math.sqrt(x * x + y * y + z * z)
    if distance > MAX_GOTO_DISTANCE:
        raise KeyCommandError(f"point follow target ({x:g}, {y:g}, {z:g}) is {distance:g} m from the local origin, "
                              f"beyond the {MAX_GOTO_DISTANCE:g} m any setpoint may be (local ENU metres?)")
    return (x, y, z)


def parse_key_command(text: str) -> KeyCommand:
    """Parse a /key_control text; KeyCommandError with the reason when it is not a valid command."""
    if not isinstance(text, str):
        raise KeyCommandError(f"key command must be a string, got {type(text).__name__}")
    tokens = text.split()
    if not tokens:
        raise KeyCommandError("empty key command")
    key = tokens[0]
    if key == GOTO_KEY:
        if len(tokens) != 4:
            raise KeyCommandError(f"bad point follow command {_shown(text)}: expected 'g x y z' with three numbers")
        point = tuple(_parse_float(t, text) for t in tokens[1:])
        return KeyCommand(GOTO_KEY, check_goto_point(point))
    if key not in SINGLE_KEYS:
        raise KeyCommandError(f"unknown key {_shown(key, 30)}; valid keys: {', '.join(KEY_DESCRIPTIONS)}")
    if len(tokens) != 1:
        raise KeyCommandError(f"key {key!r} takes no arguments, got {_shown(text)}")
    return KeyCommand(key)


def _press(current: int, direction: int) -> int:
    """Press semantics of table 2.2: start moving, keep moving, stop on the opposite key, then reverse."""
    if current == 0:
        return direction
    if current == direction:
        return current
    return 0


class KeyControlState:
    """Per-axis motion state of the key controls and the normal/fast speed mode.

    Speeds: m/s for the linear axes, rad/s for yaw (see :meth:`from_params` for the thesis values).
    """

    def __init__(self, linvel: float, angvel: float, linvel_fast: float, angvel_fast: float) -> None:
        for name, value in (("linvel", linvel), ("angvel", angvel),
                            ("linvel_fast", linvel_fast), ("angvel_fast", angvel_fast)):
            if not math.isfinite(value) or value <= 0.0:
                raise ValueError(f"{name} must be a finite value > 0, got {value!r}")
        self._speeds = {False: (linvel, angvel), True: (linvel_fast, angvel_fast)}
        self._fast = False
        self._directions: Dict[Axis, int] = {axis: 0 for axis in Axis}
        self._goto: Optional[Vec3] = None

    @classmethod
    def from_params(cls) -> "KeyControlState":
        """Speeds from table 2.3: linvel_const, angvel_const, linvel_const_s, angvel_const_s."""
        return cls(params.get_float("linvel_const"), params.get_rad("angvel_const"),
                   params.get_float("linvel_const_s"), params.get_rad("angvel_const_s"))

    @property
    def fast(self) -> bool:
        """True in "Fast mode"."""
        return self._fast

    @property
    def speeds(self) -> Tuple[float, float]:
        """(linear m/s, yaw rad/s) of the current speed mode."""
        return self._speeds[self._fast]

    @property
    def goto_target(self) -> Optional[Vec3]:
        """The point being followed after 'g', None in velocity mode."""
        return self._goto

    def direction(self, axis: Axis) -> int:
        """-1, 0 or +1 on an axis."""
        return self._directions[axis]

    def velocity_command(self) -> VelocityCommand:
        """The velocity setpoint of the current axis state and speed mode."""
        lin, ang = self.speeds
        d = self._directions
        return VelocityCommand(d[Axis.X] * lin, d[Axis.Y] * lin, d[Axis.Z] * lin, d[Axis.YAW] * ang)

    def stop(self) -> None:
        """Stop every axis and leave point follow."""
        self._directions = {axis: 0 for axis in Axis}
        self._goto = None

    def finish_goto(self) -> None:
        """Leave point follow (the point was reached)."""
        self._goto = None

    def apply(self, command: KeyCommand) -> KeyResult:
        """Update the state for one key press and say what the node must do."""
        key = command.key
        if key in DIRECTIONAL_KEYS:
            axis, sign = DIRECTIONAL_KEYS[key]
            self._goto = None
            self._directions[axis] = _press(self._directions[axis], sign)
            return KeyResult(self.velocity_command(), (CommanderAction.OFFBOARD,))
        if key == GOTO_KEY:
            if command.point is None:
                raise KeyCommandError("'g' needs a point: 'g x y z'")
            point = check_goto_point(command.point)  # a KeyCommand may be built without parse_key_command
            self.stop()
            self._goto = point
            return KeyResult(None, (CommanderAction.GOTO,), point)
        if key == "x":
            self._fast = not self._fast
            return KeyResult(self.velocity_command(), (CommanderAction.OFFBOARD,))
        if key == "q":
            self.stop()
            return KeyResult(ZERO_VELOCITY)
        if key == "e":
            return KeyResult(None, (CommanderAction.ARM,))
        if key == "o":
            return KeyResult(None, (CommanderAction.OFFBOARD,))
        # 'h', 'r', 'k' leave OFFBOARD or move the UAV: clear the motion so a later OFFBOARD switch does not
        # resume an old velocity.
        if key == "h":
            self.stop()
            return KeyResult(ZERO_VELOCITY, (CommanderAction.HOLD,))
        if key == "r":
            self.stop()
            return KeyResult(ZERO_VELOCITY, (CommanderAction.AUTO_RTL,))
        if key == "k":
            self.stop()
            return KeyResult(ZERO_VELOCITY, (CommanderAction.RESET_POSE,))
        raise KeyCommandError(f"unknown key {key!r}; valid keys: {', '.join(KEY_DESCRIPTIONS)}")


def point_reached(position: Sequence[float], velocity: Sequence[float], target: Sequence[float],
                  pos_toll: float, vel_toll: float) -> bool:
    """Point follow done: inside the pos_toll box (m) on all three axes and speed (m/s) below vel_toll."""
    if len(position) != 3 or len(velocity) != 3 or len(target) != 3:
        raise ValueError("position, velocity and target must have three components")
    in_box = all(abs(p - t) <= pos_toll for p, t in zip(position, target))
    speed = math.sqrt(sum(v * v for v in velocity))
    return in_box and speed < vel_toll
