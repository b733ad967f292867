"""The control node's answer to each camera frame: one setpoint_raw/local setpoint stamped with the frame's time.

The simulator's lockstep waits for that answer before it steps on, so every frame the node holds is answered: the
episode's setpoint when the frame's handling works, a position hold where the vehicle is (logged, counted as
fallbacks.callback_error) when it raises. :class:`FrameResponder` does it: the node builds one with its gate, lock,
commander and episode and hands it every frame. Uses no topic of its own: it publishes through the Commander's
mavros/setpoint_raw/local and reads the pose history the Commander keeps.
"""
from __future__ import annotations

import threading
from typing import Any, Callable, Dict, NamedTuple, Optional, Tuple, Union

import rospy
from mavros_msgs.msg import PositionTarget

from drone_ml_main.control.action_gate import ActionGate
from drone_ml_main.control.commander import (HOLD_XY_VZ_TYPE_MASK, POSITION_YAW_TYPE_MASK, VELOCITY_TYPE_MASK,
                                             Commander)
from drone_ml_main.control.episode import Episode, SetpointCommand, SetpointKind
from uav_common import frames

# mavros setpoint_raw/local (type mask, coordinate frame) of each setpoint the episode asks for
SETPOINT_WIRE: Dict[SetpointKind, Tuple[int, int]] = {
    SetpointKind.POSITION_YAW: (POSITION_YAW_TYPE_MASK, PositionTarget.FRAME_LOCAL_NED),
    SetpointKind.BODY_VELOCITY: (VELOCITY_TYPE_MASK, PositionTarget.FRAME_BODY_NED),
    SetpointKind.HOLD_XY_VZ: (HOLD_XY_VZ_TYPE_MASK, PositionTarget.FRAME_LOCAL_NED),
}


def position_target(stamp: rospy.Time, command: SetpointCommand) -> PositionTarget:
    """The setpoint_raw/local message of one episode setpoint, stamped with the frame it answers."""
    mask, frame = SETPOINT_WIRE[command.kind]
    sp = PositionTarget(coordinate_frame=frame, type_mask=mask, yaw=command.yaw, yaw_rate=command.yaw_rate)
    sp.header.stamp = stamp
    sp.position.x, sp.position.y, sp.position.z = command.position
    sp.velocity.x, sp.velocity.y, sp.velocity.z = command.velocity
    return sp


class VehicleSample(NamedTuple):
    """The vehicle at a frame's stamp: believed position (m, FCU estimate + thesis 6.2.1 noise), attitude
    (quaternion and roll, pitch, yaw rad), the noise (dx, dy, m) and the velocity (m/s, map ENU)."""

    position: Tuple[float, float, float]
    orientation: Tuple[float, float, float, float]
    rpy: Tuple[float, float, float]
    noise: Tuple[float, float]
    velocity: Tuple[float, float, float]


class FrameResponder:
    """Answers each camera frame of the control node with one setpoint stamped with the frame's time."""

    def __init__(self, gate: ActionGate, lock: Union[threading.Lock, threading.RLock], commander: Commander,
                 episode: Episode, pose_wait: float) -> None:
        """:param gate: holds a frame until the policy answered the last status
        :param lock: the node's: one frame at a time
        :param commander: the pose history of the frames' stamps (built with ``history=True``), and the setpoint
            publisher
        :param episode: gives the setpoint of a frame that worked
        :param pose_wait: wall s to wait for the pose of a frame's own stamp
        """
        self.gate = gate
        self.lock = lock
        self.commander = commander
        self.episode = episode
        self.pose_wait = float(pose_wait)
        self.callback_errors = 0  # frames whose handling raised: answered with a hold setpoint (counted, logged)

    def answer_frame(self, stamp: rospy.Time, handle: Callable[[float, VehicleSample], Any],
                     after: Optional[Callable[[Any], None]] = None) -> Any:
        """Hold the frame until the policy answered (lockstep), then, under the node's lock, ``handle(t, vehicle
        state)``, the episode's setpoint answering the frame, and ``after(what handle returned)``; returns that,
        or None (no answer) before the first pose.

        :param stamp: the frame's stamp, the answer's stamp too
        :param handle: the frame's work (perception, the episode step), given its sim time and the vehicle then
        :param after: what to do with ``handle``'s result once the setpoint is out (e.g. publish ~debug)
        """
        t = stamp.to_sec()
        self.gate.wait(t)
        with self.lock:
            state = self.vehicle_at(t)
            if state is None:
                return None
            try:
                out = handle(t, state)
                command = self.episode.setpoint(t, state.rpy[2])
            except Exception as exc:  # a failed frame is still answered (a hold), or the lockstep sim would wait
                self.callback_errors += 1
                rospy.logerr_throttle(2.0, f"actuate_RL_choice: frame t={t:.2f} failed ({type(exc).__name__}: {exc});"
                                           f" holding position ({self.callback_errors} failed frames)")
                hold = SetpointCommand(SetpointKind.POSITION_YAW, position=state.position, yaw=state.rpy[2])
                self.commander.publishSetpoint(position_target(stamp, hold))
                return None
            self.commander.publishSetpoint(position_target(stamp, command))
            if after is not None:
                after(out)
            return out

    def vehicle_at(self, t: float) -> Optional[VehicleSample]:
        """The vehicle of the pose stamped at or just before ``t``, waiting up to ~pose_wait for the frame's own
        stamp; None before the first pose."""
        pose, vel = self.commander.state_at(t, self.pose_wait)
        if pose is None or vel is None:
            return None
        p, o, v = pose.pose.position, pose.pose.orientation, vel.twist.linear
        quat = (o.x, o.y, o.z, o.w)
        return VehicleSample((p.x, p.y, p.z), quat, frames.euler_from_quat(quat),
                             self.commander.noise.at(pose.header.stamp.to_sec()), (v.x, v.y, v.z))
