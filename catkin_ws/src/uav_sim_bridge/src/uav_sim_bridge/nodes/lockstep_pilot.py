"""A scripted offboard pilot that answers every frontal frame (scripts/lockstep_pilot.py).

It exercises lockstep: the simulator holds at each frontal frame until a setpoint stamped with that frame's time
arrives, so everything this pilot does in a frame callback (service calls included) happens at exactly that sim
time. Run twice with the same seed it must produce the same trajectory, however loaded the machine is. Each
trajectory row is [frame t, x, y, z, qx, qy, qz, qw (the pose in ``world``), t of the model state]: the last is
the sim time the simulator answered get_model_state at, the frame's own under lockstep, the next frame's when
pipelined.

ROS params (private): ~out (str, required: JSON file for the trajectory), ~duration (s sim, 12.0),
~record_from (s sim, 0.5), ~start_delay (s wall, 0.0: how long to wait before unpausing, so that a recorder
started beside it has connected to every topic on a loaded machine). Uses (relative, resolved in the node's
namespace) depth_camera_frontal/rgb/image_raw, mavros/setpoint_raw/local, mavros/set_mode, mavros/cmd/arming; and
Gazebo's global /gazebo/get_model_state, /gazebo/unpause_physics.
"""
from __future__ import annotations

import json
import os
import time
from typing import List

import rospy
from gazebo_msgs.srv import GetModelState
from mavros_msgs.msg import PositionTarget
from mavros_msgs.srv import CommandBool, SetMode
from sensor_msgs.msg import Image
from std_srvs.srv import Empty

from uav_sim_bridge.ros_messages import MASK_POSITION_YAW, MASK_VELOCITY_YAW_RATE


def scripted_setpoint(t: float) -> PositionTarget:
    """The flight as a function of sim time: climb, body-frame velocity with a turn, then a position step."""
    sp = PositionTarget()
    if t < 6.0:
        sp.coordinate_frame, sp.type_mask = PositionTarget.FRAME_LOCAL_NED, MASK_POSITION_YAW
        sp.position.z = 0.0 if t < 1.0 else 2.5
    elif t < 10.0:
        sp.coordinate_frame, sp.type_mask = PositionTarget.FRAME_BODY_NED, MASK_VELOCITY_YAW_RATE
        sp.velocity.x, sp.velocity.y, sp.yaw_rate = 1.0, 0.3, 0.2
    else:
        sp.coordinate_frame, sp.type_mask = PositionTarget.FRAME_LOCAL_NED, MASK_POSITION_YAW
        sp.position.x, sp.position.y, sp.position.z = 3.0, 1.0, 3.0
    return sp


class LockstepPilot:
    def __init__(self) -> None:
        self.out = str(rospy.get_param("~out"))
        self.duration = float(rospy.get_param("~duration", 12.0))
        self.record_from = float(rospy.get_param("~record_from", 0.5))
        self.start_delay = float(rospy.get_param("~start_delay", 0.0))
        for srv in ("mavros/set_mode", "mavros/cmd/arming", "/gazebo/get_model_state", "/gazebo/unpause_physics"):
            rospy.wait_for_service(srv, timeout=60.0)
        self.set_mode = rospy.ServiceProxy("mavros/set_mode", SetMode, persistent=True)
        self.arming = rospy.ServiceProxy("mavros/cmd/arming", CommandBool, persistent=True)
        self.get_state = rospy.ServiceProxy("/gazebo/get_model_state", GetModelState, persistent=True)
        self.pub = rospy.Publisher("mavros/setpoint_raw/local", PositionTarget, queue_size=20, tcp_nodelay=True)
        self.trajectory: List[List[float]] = []
        self.engaged = False
        self.done = False
        self.sub = rospy.Subscriber("depth_camera_frontal/rgb/image_raw", Image, self.on_frame, queue_size=50,
                                    tcp_nodelay=True)

    def start(self) -> None:
        """First setpoint at t = 0, then let physics run (the bridge was started paused)."""
        while self.pub.get_num_connections() == 0 or self.sub.get_num_connections() == 0:
            if rospy.is_shutdown():
                return
            time.sleep(0.05)  # wall clock: sim time is paused
        time.sleep(max(0.0, self.start_delay))  # wall clock: the simulation is paused until the unpause below
        sp = scripted_setpoint(0.0)
        self.pub.publish(sp)
        rospy.ServiceProxy("/gazebo/unpause_physics", Empty)()

    def on_frame(self, img: Image) -> None:
        if self.done:
            return
        t = img.header.stamp.to_sec()
        if t >= self.record_from:
            s = self.get_state(model_name="iris", relative_entity_name="world")
            p, q = s.pose.position, s.pose.orientation
            self.trajectory.append([round(t, 6), p.x, p.y, p.z, q.x, q.y, q.z, q.w, s.header.stamp.to_sec()])
        if t >= 1.0 and not self.engaged:
            self.engaged = self.set_mode(base_mode=0, custom_mode="OFFBOARD").mode_sent and self.arming(True).success
        sp = scripted_setpoint(t)
        sp.header.stamp = img.header.stamp
        self.pub.publish(sp)
        if t >= self.duration:
            self.done = True
            tmp = self.out + ".tmp"
            with open(tmp, "w") as f:
                json.dump({"engaged": self.engaged, "trajectory": self.trajectory}, f)
            os.replace(tmp, self.out)
            rospy.signal_shutdown("lockstep pilot finished")


def main() -> None:
    """Entry point of scripts/lockstep_pilot.py."""
    rospy.init_node("lockstep_pilot")
    pilot = LockstepPilot()
    pilot.start()
    rospy.spin()
