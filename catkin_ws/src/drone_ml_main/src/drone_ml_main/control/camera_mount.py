"""The control node's frontal camera mount (its pose in the vehicle's base frame): read from tf2's /tf_static, as
the simulator and Gazebo publish it, or the thesis's table 2.1 values ((0.1, 0, 0) m, 55 deg down)."""
from __future__ import annotations

import time

import rospy
import tf2_ros

from drone_ml_main import protocol
from drone_ml_main.perception.projection import TABLE_2_1_MOUNT, CameraMount

FRONTAL_OPTICAL_FRAME = "depth_camera_frontal_optical_frame"  # the simulator's; Gazebo's is its plugin's frameName


def camera_mount(source: str, frame: str, timeout_s: float, base_frame: str = protocol.BASE_FRAME) -> CameraMount:
    """The frontal camera's mount: from tf2 (``base_frame`` <- ``frame`` on /tf_static, waiting up to
    ``timeout_s`` wall s; a clear error when it is not there) or the thesis's table 2.1 values (``source`` =
    table_2_1)."""
    if source == "table_2_1":
        return TABLE_2_1_MOUNT
    if source != "tf":
        raise ValueError(f"~camera_mount must be 'tf' or 'table_2_1', got {source!r}")
    buffer = tf2_ros.Buffer()
    listener = tf2_ros.TransformListener(buffer)
    # a wall-clock wait: under /use_sim_time the clock stands still while the simulator waits, paused, for this
    # node to come up (a tf2 timeout counts ROS time and would never end); /tf_static is latched meanwhile
    deadline = time.monotonic() + timeout_s
    try:
        while True:
            try:
                stamped = buffer.lookup_transform(base_frame, frame, rospy.Time(0))
                break
            except (tf2_ros.LookupException, tf2_ros.ConnectivityException, tf2_ros.ExtrapolationException) as exc:
                if time.monotonic() >= deadline or rospy.is_shutdown():
                    raise ValueError(f"no transform {base_frame} <- {frame} on /tf_static within {timeout_s:.0f} s "
                                     f"({exc}); set ~camera_frame to the frontal camera's optical frame, or "
                                     f"~camera_mount:=table_2_1") from exc
                time.sleep(0.05)
    finally:
        # the mount is static: listening on to /tf (the vehicle's pose at 50 Hz and every frame) would cost the
        # simulator a publish and this node a deserialisation per message for nothing
        listener.unregister()
    mount = CameraMount.from_transform(stamped.transform)
    rospy.loginfo(f"actuate_RL_choice: frontal camera mount from tf: {frame} at {mount.translation} m")
    return mount
