"""Offboard setpoints as PX4 takes them: position/velocity/acceleration/yaw targets and attitude/rate/thrust targets.

Two kinds, both validated once here (NaN/inf, ranges, PX4's type_mask rules) so that the flight controller only ever
sees finite, checked values:

* :class:`Setpoint`: mavros setpoint_raw/local (PositionTarget) and MAVLink SET_POSITION_TARGET_LOCAL_NED semantics.
* :class:`AttitudeSetpoint`: mavros setpoint_raw/attitude (AttitudeTarget), setpoint_attitude/{attitude,thrust} and
  MAVLink SET_ATTITUDE_TARGET semantics.

Frames: map ENU and base_link FLU (REP-103), as mavros presents them; MAVLink's NED/FRD is converted by the caller
(uav_sim_bridge.mavlink) through :mod:`uav_common.frames`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum
from typing import List, Optional, Sequence, Tuple

from uav_common.frames import Quat, wrap_pi

from .bounds import MAX_ACCELERATION_NORM, MAX_POSITION_NORM, MAX_VELOCITY_NORM, MAX_YAW_RATE

OptVec3 = Tuple[Optional[float], Optional[float], Optional[float]]


class SetpointFrame(IntEnum):
    """The coordinate frames PX4 v1.16 takes in SET_POSITION_TARGET_LOCAL_NED (mavros presents them in ENU / FLU).

    LOCAL (MAV_FRAME_LOCAL_NED): absolute map ENU. BODY (MAV_FRAME_BODY_NED): the thesis's yaw-rotated frame; PX4
    rotates a velocity by the heading (level, FLU axes turning with it) and an acceleration by the full attitude,
    and drops a position. As in PX4 the frame is resolved once, when the setpoint is received. The offset frames
    (LOCAL_OFFSET_NED 7, BODY_OFFSET_NED 9) and the others are refused, as PX4 refuses them.
    """

    LOCAL = 1
    BODY = 8


PX4_TARGET_MSG = "SET_POSITION_TARGET_LOCAL_NED"  # the name PX4's refusals carry (mavros sends this message)
PX4_GLOBAL_MSG = "SET_POSITION_TARGET_GLOBAL_INT"


class SetpointError(ValueError):
    """A setpoint that is refused: by PX4's rules (``px4_text`` is then the STATUSTEXT PX4 sends, trailing tab
    included) or by this simulator's own checks of values (non-finite, out of range; ``px4_text`` None)."""

    def __init__(self, message: str, px4_text: Optional[str] = None) -> None:
        super().__init__(message)
        self.px4_text = px4_text


@dataclass(frozen=True)
class Setpoint:
    """Offboard setpoint (mavros setpoint_raw/local semantics).

    position / velocity / acceleration: 3-tuples, None = ignored; inside a tuple a single axis may be
    None, but x and y go together (PX4 controls the horizontal plane as one). With a position the
    velocity and acceleration are feedforward; velocity without position is velocity control;
    acceleration alone is acceleration control. Axes with nothing hold their position.
    yaw: heading, rad ENU (always absolute, also in BODY frames); yaw_rate: rad/s, positive = counter-
    clockwise seen from above. Neither given: hold the heading.
    """

    position: Optional[OptVec3] = None
    velocity: Optional[OptVec3] = None
    acceleration: Optional[OptVec3] = None
    yaw: Optional[float] = None
    yaw_rate: Optional[float] = None
    frame: SetpointFrame = SetpointFrame.LOCAL


# mavros_msgs/PositionTarget type_mask bits.
IGNORE_PX, IGNORE_PY, IGNORE_PZ = 1, 2, 4
IGNORE_VX, IGNORE_VY, IGNORE_VZ = 8, 16, 32
IGNORE_AFX, IGNORE_AFY, IGNORE_AFZ = 64, 128, 256
FORCE = 512
IGNORE_YAW, IGNORE_YAW_RATE = 1024, 2048



def _check_vec(name: str, vec: Optional[Sequence[Optional[float]]], limit: float) -> Optional[OptVec3]:
    """Normalised optional 3-vector; raises SetpointError on a malformed or out-of-range one."""
    if vec is None:
        return None
    if len(vec) != 3:
        raise SetpointError(f"{name} must have 3 components, got {len(vec)}")
    comps: List[Optional[float]] = []
    for axis, c in zip("xyz", vec):
        if c is None:
            comps.append(None)
            continue
        try:
            f = float(c)
        except (TypeError, ValueError):
            raise SetpointError(f"{name}.{axis} is not a number: {c!r}") from None
        if not math.isfinite(f):
            raise SetpointError(f"{name}.{axis} is {f} (NaN/inf rejected)")
        comps.append(f)
    if (comps[0] is None) != (comps[1] is None):
        raise SetpointError(f"{name}: x and y must be given (or ignored) together")
    if all(c is None for c in comps):
        return None
    norm = math.sqrt(sum(c * c for c in comps if c is not None))
    if norm > limit:
        raise SetpointError(f"|{name}| = {norm:.1f} exceeds the limit {limit:g}")
    return (comps[0], comps[1], comps[2])


def _unsupported_frame(frame, msg: str = PX4_TARGET_MSG) -> SetpointError:
    return SetpointError(f"coordinate frame {frame} unsupported (PX4 takes MAV_FRAME_LOCAL_NED 1 and "
                         "MAV_FRAME_BODY_NED 8)", f"{msg} coordinate frame {frame} unsupported\t")


def validate_setpoint(sp: Setpoint, msg: str = PX4_TARGET_MSG) -> Setpoint:
    """Checked and normalised copy of a setpoint (floats, known frame); raises SetpointError. As PX4: a BODY
    position is dropped, and a setpoint with no position, velocity or acceleration left is invalid."""
    try:
        frame = SetpointFrame(int(sp.frame))
    except (TypeError, ValueError):
        raise _unsupported_frame(sp.frame, msg) from None
    pos = None if frame is SetpointFrame.BODY else _check_vec("position", sp.position, MAX_POSITION_NORM)
    vel = _check_vec("velocity", sp.velocity, MAX_VELOCITY_NORM)
    acc = _check_vec("acceleration", sp.acceleration, MAX_ACCELERATION_NORM)
    yaw: Optional[float] = None
    if sp.yaw is not None:
        yaw = float(sp.yaw)
        if not math.isfinite(yaw):
            raise SetpointError(f"yaw is {yaw} (NaN/inf rejected)")
        yaw = wrap_pi(yaw)
    yaw_rate: Optional[float] = None
    if sp.yaw_rate is not None:
        yaw_rate = float(sp.yaw_rate)
        if not math.isfinite(yaw_rate):
            raise SetpointError(f"yaw_rate is {yaw_rate} (NaN/inf rejected)")
        if abs(yaw_rate) > MAX_YAW_RATE:
            raise SetpointError(f"|yaw_rate| = {abs(yaw_rate):.1f} rad/s exceeds the limit {MAX_YAW_RATE:g}")
    if pos is None and vel is None and acc is None:
        raise SetpointError("no position, velocity or acceleration left (a yaw alone, a BODY_NED position or an "
                            "all-ignoring mask is no setpoint for PX4)", f"{msg} invalid\t")
    return Setpoint(pos, vel, acc, yaw, yaw_rate, frame)


def setpoint_from_position_target(type_mask: int, coordinate_frame: int, position: Sequence[float],
                                  velocity: Sequence[float], acceleration: Sequence[float],
                                  yaw: float, yaw_rate: float, msg: str = PX4_TARGET_MSG) -> Setpoint:
    """Setpoint from PositionTarget fields (already ENU/FLU; yaw an ENU heading) by PX4 v1.16's rules
    (mavlink_receiver.cpp handle_message_set_position_target_local_ned):

    * frames LOCAL_NED (1) and BODY_NED (8) only ("coordinate frame N unsupported");
    * BODY_NED: the position is dropped, a velocity or an acceleration is taken whole or not at all (one ignored
      axis ignores the vector);
    * FORCE (512) is refused only with an acceleration in use ("force not supported"), otherwise ignored;
    * nothing left of position, velocity and acceleration: "invalid".

    Raises SetpointError (with PX4's STATUSTEXT in ``px4_text`` for those), also for non-finite or out-of-range
    values. Ignored fields are not inspected (they may hold anything).
    """
    mask = int(type_mask)
    frame = int(coordinate_frame)
    if frame not in (SetpointFrame.LOCAL, SetpointFrame.BODY):
        raise _unsupported_frame(frame, msg)
    body = frame == SetpointFrame.BODY

    def pick(vec: Sequence[float], bits: Tuple[int, int, int]) -> Optional[OptVec3]:
        if body and mask & (bits[0] | bits[1] | bits[2]):
            return None  # PX4 takes a body-frame vector whole
        out = tuple(None if mask & b else vec[i] for i, b in enumerate(bits))
        return None if all(c is None for c in out) else out  # type: ignore[return-value]

    acc = pick(acceleration, (IGNORE_AFX, IGNORE_AFY, IGNORE_AFZ))
    if acc is not None and mask & FORCE:
        raise SetpointError("type_mask FORCE (512) with an acceleration: force setpoints are not supported",
                            f"{msg} force not supported\t")
    sp = Setpoint(
        position=None if body else pick(position, (IGNORE_PX, IGNORE_PY, IGNORE_PZ)),
        velocity=pick(velocity, (IGNORE_VX, IGNORE_VY, IGNORE_VZ)),
        acceleration=acc,
        yaw=None if mask & IGNORE_YAW else yaw,
        yaw_rate=None if mask & IGNORE_YAW_RATE else yaw_rate,
        frame=SetpointFrame(frame),
    )
    return validate_setpoint(sp, msg)


# mavros_msgs/AttitudeTarget and MAVLink SET_ATTITUDE_TARGET type_mask bits.
ATT_IGNORE_ROLL_RATE, ATT_IGNORE_PITCH_RATE, ATT_IGNORE_YAW_RATE = 1, 2, 4
ATT_THRUST_BODY_SET = 32  # MAVLink only: thrust_body (FRD, normalised) instead of the scalar thrust
ATT_IGNORE_THRUST = 64
ATT_IGNORE_ATTITUDE = 128

MAX_BODY_RATE = 35.0  # rad/s (2000 deg/s, above PX4's largest MC_*RATE_MAX)


@dataclass(frozen=True)
class AttitudeSetpoint:
    """Attitude or body-rate target with a collective thrust (PX4's offboard attitude / rate control).

    orientation: quaternion (x, y, z, w) base_link FLU -> map ENU, None = rate control. body_rates: (roll, pitch,
    yaw) rad/s in base_link FLU; with an orientation only the yaw rate is used, as a feed-forward. thrust:
    normalised collective thrust 0..1; MPC_THR_HOVER balances the weight.
    """

    orientation: Optional[Quat]
    body_rates: Tuple[float, float, float]
    thrust: float


def attitude_setpoint_from_target(type_mask: int, orientation: Sequence[float], body_rate: Sequence[float],
                                  thrust: float) -> AttitudeSetpoint:
    """AttitudeSetpoint from AttitudeTarget fields (ENU/FLU) with PX4's type_mask rules; SetpointError if bad.

    PX4 (mavlink_receiver): attitude is controlled unless IGNORE_ATTITUDE; body rates are controlled when neither
    the roll nor the pitch rate is ignored; an ignored yaw rate is 0; an ignored thrust is zero thrust. A setpoint
    that ignores both attitude and rates is no setpoint. Ignored fields are not inspected.
    """
    mask = int(type_mask)
    use_att = not mask & ATT_IGNORE_ATTITUDE
    use_rates = not mask & ATT_IGNORE_ROLL_RATE and not mask & ATT_IGNORE_PITCH_RATE
    if not use_att and not use_rates:
        raise SetpointError("type_mask ignores both the attitude and the body rates")
    q: Optional[Quat] = None
    if use_att:
        comps = [float(c) for c in orientation]
        if not all(math.isfinite(c) for c in comps):
            raise SetpointError(f"orientation contains NaN or inf: {tuple(comps)}")
        norm = math.sqrt(sum(c * c for c in comps))
        if norm < 1e-6:
            raise SetpointError("orientation is a zero quaternion")
        q = (comps[0] / norm, comps[1] / norm, comps[2] / norm, comps[3] / norm)
    rates: List[float] = []
    for axis, bit, value in zip("xyz", (ATT_IGNORE_ROLL_RATE, ATT_IGNORE_PITCH_RATE, ATT_IGNORE_YAW_RATE), body_rate):
        r = 0.0 if mask & bit else float(value)
        if not math.isfinite(r) or abs(r) > MAX_BODY_RATE:
            raise SetpointError(f"body_rate.{axis} = {r} (must be finite and within {MAX_BODY_RATE:g} rad/s)")
        rates.append(r)
    thr = 0.0 if mask & ATT_IGNORE_THRUST else float(thrust)
    if not math.isfinite(thr) or not 0.0 <= thr <= 1.0:
        raise SetpointError(f"thrust = {thr} (normalised thrust must be within 0..1)")
    return AttitudeSetpoint(q, (rates[0], rates[1], rates[2]), thr)


def setpoint_from_global_target(type_mask: int, coordinate_frame: int, latitude: float, longitude: float,
                                altitude: float, velocity: Sequence[float], acceleration: Sequence[float],
                                yaw: float, yaw_rate: float, to_local) -> Setpoint:
    """Setpoint from mavros_msgs/GlobalPositionTarget fields (ENU velocity / acceleration, ENU yaw, as mavros
    presents them); to_local(frame, lat, lon, alt) -> map ENU point. The mask bits are PositionTarget's (x/y =
    latitude/longitude). Raises SetpointError as setpoint_from_position_target does, and for an unknown frame."""
    mask = int(type_mask)
    position = (0.0, 0.0, 0.0)
    if not mask & (IGNORE_PX | IGNORE_PY | IGNORE_PZ):
        values = (float(latitude), float(longitude), float(altitude))
        if not all(math.isfinite(v) for v in values):
            raise SetpointError(f"global position contains NaN or inf: {values}")
        try:
            position = to_local(int(coordinate_frame), *values)
        except ValueError as exc:  # PX4 checks the frame only when a position is given, as here
            raise SetpointError(str(exc), f"{PX4_GLOBAL_MSG} invalid coordinate frame {int(coordinate_frame)}\t") \
                from None
    elif (mask & (IGNORE_PX | IGNORE_PY | IGNORE_PZ)) != (IGNORE_PX | IGNORE_PY | IGNORE_PZ):
        raise SetpointError("a global position setpoint must give latitude, longitude and altitude together")
    try:
        return setpoint_from_position_target(mask, SetpointFrame.LOCAL.value, position, velocity, acceleration, yaw,
                                             yaw_rate, PX4_GLOBAL_MSG)
    except SetpointError as exc:
        if exc.px4_text and exc.px4_text.endswith("invalid\t"):
            exc.px4_text = None  # PX4 drops an empty global setpoint without a word
        raise
