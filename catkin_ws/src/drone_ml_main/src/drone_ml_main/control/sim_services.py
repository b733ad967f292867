"""SimulatorServices: the thesis's Gazebo client (thesis 2.4): model poses and the physics clock.

Gazebo's services, which uav_sim_bridge's simulator serves too (a real drone has none of them, so only the
simulation nodes build this client; the mavros side is :class:`drone_ml_main.control.commander.Commander`).

Parameters (drone_ml_main.params: private ~name, then global name, then config/Iris_param.yaml):
    ~service_timeout (float, s, default 5.0): wait for a service / for its answer before giving up.
    ~start_point (float[3], m, default [0, 0, 2.5]): local ENU position used by setModelStateDrone.
    ~start_yaw (float, deg, default 0): yaw used by setModelStateDrone.
Names (drone_ml_main.names, private): ~model_name (default iris: the vehicle's model in these services).

Services called (global names, whatever the node's namespace; each waits at most service_timeout for the service
and for the answer, returns True/False or None and logs why on failure). Gazebo's poses are in its world frame
(reference frame "world", m, orientation a quaternion); this client speaks the vehicle's ~map_frame (the FCU's local
ENU frame) and converts with the world -> ~map_frame transform the simulator puts on /tf_static (REP-105; zero for
one vehicle spawned at the world origin, the spawn offset for ``uav<i>/map``):
    /gazebo/set_model_state (gazebo_msgs/SetModelState): setModelStateDrone (model ~model_name at start_point,
        heading start_yaw, at rest), setModelPosition (a target cube at map x, y, upright).
    /gazebo/get_model_state (gazebo_msgs/GetModelState): modelPosition, :func:`model_position` (true position, m).
    /gazebo/pause_physics, /gazebo/unpause_physics (std_srvs/Empty): pausePhysics, unpausePhysics.
Subscribed once: /tf_static (tf2_msgs/TFMessage), until world -> ~map_frame is in it or service_timeout (wall) has
passed; without it (Gazebo + PX4 SITL publish none) the map is taken to be the world, said once in a warning.
"""
from __future__ import annotations

import threading
import time
from typing import Optional, Sequence, Tuple

import rospy
from gazebo_msgs.msg import ModelState
from gazebo_msgs.srv import GetModelState, GetModelStateRequest, SetModelState, SetModelStateRequest
from geometry_msgs.msg import Pose, Twist
from std_srvs.srv import Empty, EmptyRequest
from tf2_msgs.msg import TFMessage

from drone_ml_main import params, protocol
from drone_ml_main.control.service_call import call_service, call_with_timeout
from drone_ml_main.names import VehicleNames
from uav_common import frames

MODEL_REFERENCE_FRAME = "world"  # the reference frame of model poses in Gazebo's services (REP-105's world)
TF_STATIC = "/tf_static"
GAZEBO_SET_MODEL_STATE = "/gazebo/set_model_state"
GAZEBO_GET_MODEL_STATE = "/gazebo/get_model_state"
GAZEBO_PAUSE_PHYSICS = "/gazebo/pause_physics"
GAZEBO_UNPAUSE_PHYSICS = "/gazebo/unpause_physics"


def start_model_state(start_point: Sequence[float], start_yaw_rad: float,
                      model_name: str = protocol.MODEL_NAME) -> ModelState:
    """Gazebo ModelState putting the UAV at rest at start_point (m, world ENU) with heading start_yaw_rad."""
    state = ModelState()
    state.model_name = model_name
    state.reference_frame = MODEL_REFERENCE_FRAME
    state.pose = Pose()
    state.pose.position.x, state.pose.position.y, state.pose.position.z = (float(v) for v in start_point)
    qx, qy, qz, qw = frames.quat_from_euler(0.0, 0.0, start_yaw_rad)
    state.pose.orientation.x, state.pose.orientation.y = qx, qy
    state.pose.orientation.z, state.pose.orientation.w = qz, qw
    state.twist = Twist()
    return state


def map_origin(map_frame: str, wait_s: float) -> Tuple[Optional[frames.Vec3], str]:
    """Where ``map_frame``'s origin is in the world, from the world -> map_frame transform on /tf_static (the
    simulator's; its axes are parallel to the world's), waiting at most ``wait_s`` of wall time (the simulation may
    be paused); (None, why) when no such transform came.
    """
    found: list = []
    arrived = threading.Event()

    def look(msg: TFMessage) -> None:
        for t in msg.transforms:
            if t.header.frame_id.lstrip("/") == "world" and t.child_frame_id.lstrip("/") == map_frame.lstrip("/"):
                found.append((t.transform.translation.x, t.transform.translation.y, t.transform.translation.z))
                arrived.set()

    sub = rospy.Subscriber(TF_STATIC, TFMessage, look, queue_size=10)
    deadline = time.monotonic() + wait_s
    while not arrived.wait(0.05) and time.monotonic() < deadline and not rospy.is_shutdown():
        pass
    sub.unregister()
    if found:
        return found[0], f"world -> {map_frame} on {TF_STATIC}"
    return None, f"no world -> {map_frame} transform on {TF_STATIC} within {wait_s:g} s"


def map_origin_or_world(map_frame: str, wait_s: float, who: str) -> frames.Vec3:
    """:func:`map_origin`, or the world's own origin where no world -> ``map_frame`` came (Gazebo + PX4 SITL
    publish none): then world poses are taken as ``map_frame`` coordinates, and a warning of ``who`` says so."""
    origin, how = map_origin(map_frame, wait_s)
    if origin is None:
        rospy.logwarn(f"{who}: {how}: world poses are taken as {map_frame} coordinates")
        return (0.0, 0.0, 0.0)
    return origin


def model_position(name: str, timeout: float, origin: Sequence[float] = (0.0, 0.0, 0.0)
                   ) -> Optional[Tuple[float, float, float]]:
    """The true position (m) of model ``name`` from Gazebo's / the simulator's get_model_state, in the local frame
    whose origin is ``origin`` in the world (:func:`map_origin`; default the world itself), or None when the model
    or the service is not there or does not answer within ``timeout`` s (for figures and summaries only: a real
    drone has no such service)."""
    request = GetModelStateRequest(model_name=name, relative_entity_name=MODEL_REFERENCE_FRAME)
    try:
        answer = call_with_timeout(lambda: rospy.ServiceProxy(GAZEBO_GET_MODEL_STATE, GetModelState)(request),
                                   timeout)
    except (TimeoutError, rospy.ServiceException, rospy.ROSException) as exc:
        rospy.logwarn_throttle(30.0, f"model position of {name}: {exc}")
        return None
    if not answer.success:
        return None
    p = answer.pose.position
    return frames.local_from_world((p.x, p.y, p.z), origin)


class SimulatorServices:
    """Gazebo / simulator client of the thesis: move models, read their true position, pause the physics (see the
    module doc for the services and their frames)."""

    def __init__(self, names: Optional[VehicleNames] = None, service_timeout: Optional[float] = None) -> None:
        """:param names: the vehicle's model name (default: the node's ~model_name; only ``model_name`` is used).
        :param service_timeout: s per service wait and per call (default ~service_timeout)."""
        names = names if names is not None else VehicleNames.from_ros()
        self.model_name, self.map_frame = names.model_name, names.map_frame
        self._origin: Optional[frames.Vec3] = None  # ~map_frame's origin in the world, looked up on first use
        self._timeout = float(service_timeout) if service_timeout is not None else params.get_float(
            "service_timeout")
        if not self._timeout > 0.0:
            raise ValueError(f"service_timeout must be > 0 s, got {self._timeout}")
        self._start_point = params.get_vec3("start_point")
        self._start_yaw = params.get_rad("start_yaw")

    @property
    def service_timeout(self) -> float:
        """Seconds every service wait / call may take."""
        return self._timeout

    @property
    def origin(self) -> frames.Vec3:
        """~map_frame's origin in the world (m; :func:`map_origin`, once); the world's own when none is published."""
        if self._origin is None:
            self._origin = map_origin_or_world(self.map_frame, self._timeout, "simulator services")
        return self._origin

    def setModelStateDrone(self) -> bool:
        """Put the vehicle's model (~model_name) at rest at start_point with start_yaw (map frame). Sensors need a
        moment to settle before the next take-off."""
        start = frames.world_from_local(self._start_point, self.origin)
        request = SetModelStateRequest(model_state=start_model_state(start, self._start_yaw, self.model_name))
        return call_service("reset model state", GAZEBO_SET_MODEL_STATE, SetModelState, request, self._timeout,
                            "success")

    def setModelPosition(self, name: str, x: float, y: float) -> bool:
        """Move model ``name`` (a target cube) to map (x, y) (m), upright; the simulator rests it on the ground."""
        state = ModelState(model_name=name, reference_frame=MODEL_REFERENCE_FRAME)
        state.pose.position.x, state.pose.position.y = frames.world_from_local((float(x), float(y), 0.0),
                                                                               self.origin)[:2]
        state.pose.orientation.w = 1.0
        return call_service(f"move {name}", GAZEBO_SET_MODEL_STATE, SetModelState,
                            SetModelStateRequest(model_state=state), self._timeout, "success")

    def modelPosition(self, name: Optional[str] = None) -> Optional[Tuple[float, float, float]]:
        """The true ~map_frame position (m) of model ``name`` (default: the vehicle's, ~model_name; see
        :func:`model_position`), within service_timeout."""
        return model_position(self.model_name if name is None else name, self._timeout, self.origin)

    def pausePhysics(self) -> bool:
        """Stop the simulation clock and the integration of the dynamics."""
        return call_service("pause physics", GAZEBO_PAUSE_PHYSICS, Empty, EmptyRequest(), self._timeout)

    def unpausePhysics(self) -> bool:
        """Resume the simulation after pausePhysics."""
        return call_service("unpause physics", GAZEBO_UNPAUSE_PHYSICS, Empty, EmptyRequest(), self._timeout)
