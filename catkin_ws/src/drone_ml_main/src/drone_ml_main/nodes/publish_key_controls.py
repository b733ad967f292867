"""Node ``publish_key_controls`` (scripts/publish_key_controls.py): keyboard piloting of thesis 2.5.

Turns the key commands of table 2.2 (from start_key_control_panel.py or ``rostopic pub``) into Commander
calls and setpoints ('k', the start pose, into a SimulatorServices call). Directional keys switch to OFFBOARD when
the FCU is not in it; "g x y z" flies to the local point (OFFBOARD, arming when disarmed) and switches to
AUTO.LOITER once point_reached. A malformed command is logged with its reason and ignored.

Parameters (drone_ml_main.params: ~name, then name, then config/Iris_param.yaml):
    ~linvel_const (float, m/s, 0.7), ~angvel_const (float, deg/s, 30): normal speeds.
    ~linvel_const_s (float, m/s, 3.0), ~angvel_const_s (float, deg/s, 90): fast speeds.
    ~pos_toll (float, m, 0.07), ~vel_toll (float, m/s, 0.04): point-follow completion.
    ~publishkey_rate (float, Hz, 20): setpoint stream rate and point-follow check rate.
    plus the Commander parameters (service_timeout, position_noise_sigma, noise_seed) and the SimulatorServices
    ones (start_point, start_yaw).

Subscribed topics:
    key_control (std_msgs/String): a key name or "g x y z" (m, local ENU).
    mavros/state, mavros/local_position/pose, ... (see drone_ml_main.control.commander).

Published topics:
    mavros/setpoint_raw/local (mavros_msgs/PositionTarget): velocity setpoints (FRAME_BODY_NED, yaw-rotated FLU
    frame, m/s, rad/s) or the point-follow position (FRAME_LOCAL_NED, ENU m), at publishkey_rate from the first
    command on.

Services called: mavros/cmd/arming, mavros/set_mode (through Commander), /gazebo/set_model_state (through
SimulatorServices).
"""
from __future__ import annotations

import threading
from typing import Callable, Dict, Optional

import rospy
from std_msgs.msg import String

from drone_ml_main import params, protocol
from drone_ml_main.control.commander import MODE_OFFBOARD, Commander
from drone_ml_main.control.key_controls import (CommanderAction, KeyCommandError, KeyControlState, KeyResult,
                                                parse_key_command, point_reached)
from drone_ml_main.control.sim_services import SimulatorServices


class KeyControlNode:
    """Wiring of KeyControlState to a Commander and a SimulatorServices; every handler is safe against bad input."""

    def __init__(self, commander: Commander, keys: Optional[KeyControlState] = None,
                 pos_toll: Optional[float] = None, vel_toll: Optional[float] = None,
                 rate: Optional[float] = None, sim: Optional[SimulatorServices] = None) -> None:
        """:param commander: the mavros client (modes, arming, setpoints, the pose of the point follow).
        :param sim: the simulator's services for 'k' (default: one for the commander's vehicle and service timeout).
        The other parameters default to their ROS parameters (see the module doc)."""
        self._commander = commander
        self._sim = sim if sim is not None else SimulatorServices(commander.names, commander.service_timeout)
        self._keys = keys if keys is not None else KeyControlState.from_params()
        self._pos_toll = pos_toll if pos_toll is not None else params.get_float("pos_toll")
        self._vel_toll = vel_toll if vel_toll is not None else params.get_float("vel_toll")
        self._rate = rate if rate is not None else params.get_float("publishkey_rate")
        # Key callbacks and the point-follow check run on different rospy threads.
        self._lock = threading.RLock()
        self._subscriber: Optional[rospy.Subscriber] = None
        self._timer: Optional[rospy.Timer] = None
        self._actions: Dict[CommanderAction, Callable[[], bool]] = {
            CommanderAction.ARM: commander.setArm,
            CommanderAction.AUTO_RTL: commander.setAutoRTLMode,
            CommanderAction.HOLD: commander.setHoldMode,
            CommanderAction.RESET_POSE: self._sim.setModelStateDrone,
        }

    @property
    def keys(self) -> KeyControlState:
        """The key-control state (speed mode, axis directions, point-follow target)."""
        return self._keys

    def start(self) -> None:
        """Subscribe to key_control and start the point-follow check at publishkey_rate."""
        self._subscriber = rospy.Subscriber(protocol.KEY_TOPIC, String, self._on_key, queue_size=10)
        self._timer = rospy.Timer(rospy.Duration(1.0 / self._rate), self._check_goto)

    def handle_text(self, text: str) -> bool:
        """Execute one key command; False (and a warning) when it is malformed."""
        try:
            command = parse_key_command(text)
        except KeyCommandError as exc:
            rospy.logwarn("ignoring key command %r: %s", text, exc)
            return False
        with self._lock:
            result = self._keys.apply(command)
            self._execute(result)
        return True

    def _execute(self, result: KeyResult) -> None:
        if result.velocity is not None:
            self._commander.setVelocityCommand(*result.velocity)
        for action in result.actions:
            if action is CommanderAction.OFFBOARD:
                if self._commander.state.mode != MODE_OFFBOARD:
                    self._commander.setOffboardMode()
            elif action is CommanderAction.GOTO and result.goto is not None:
                x, y, z = result.goto
                rospy.loginfo("point follow to (%.2f, %.2f, %.2f) m", x, y, z)
                self._commander.setControlPosMode(x, y, z)
            elif action in self._actions:
                self._actions[action]()

    def _on_key(self, msg: String) -> None:
        try:
            self.handle_text(msg.data)
        except Exception as exc:  # the node must survive anything a command triggers; log and go on
            rospy.logerr("key command %r failed: %s: %s", msg.data, type(exc).__name__, exc)

    def _check_goto(self, _event: Optional[rospy.timer.TimerEvent] = None) -> None:
        with self._lock:
            target = self._keys.goto_target
            if target is None:
                return
            ds = self._commander.drone_state
            position = (ds.position.x, ds.position.y, ds.position.z)
            velocity = (ds.linear_vel.x, ds.linear_vel.y, ds.linear_vel.z)
            if not point_reached(position, velocity, target, self._pos_toll, self._vel_toll):
                return
            self._keys.finish_goto()
            rospy.loginfo("point (%.2f, %.2f, %.2f) m reached, switching to AUTO.LOITER", *target)
            if not self._commander.setHoldMode():
                rospy.logwarn("point reached but AUTO.LOITER was not accepted; the UAV keeps the position setpoint")


def main() -> None:
    """Start the ``publish_key_controls`` node."""
    rospy.init_node("publish_key_controls")
    commander = Commander()
    commander.updateStateAct()
    node = KeyControlNode(commander)
    node.start()
    rospy.loginfo("key controls ready on %s", protocol.KEY_TOPIC)
    rospy.spin()
