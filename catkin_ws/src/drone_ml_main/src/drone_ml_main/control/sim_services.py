"""SimulatorServices: the thesis's Gazebo client (thesis 2.4): model poses and the physics clock.

Gazebo's services, which uav_sim_bridge's simulator serves too (a real drone has none of them, so only the
simulation nodes build this client; the mavros side is :class:`drone_ml_main.control.commander.Commander`).

Parameters (drone_ml_main.params: private ~name, then global name, then config/Iris_param.yaml):
    ~service_timeout (float, s, default 5.0): wait for a service / for its answer before giving up.
    ~start_point (float[3], m, default [0, 0, 2.5]): local ENU position used by setModelStateDrone.
    ~start_yaw (float, deg, default 0): yaw used by setModelStateDrone.
Names (drone_ml_main.names, private): ~model_name (default iris: the vehicle's model in these services).

Subscribed / published topics: none.

Services called (global names, whatever the node's namespace; each waits at most service_timeout for the service
and for the answer, returns True/False or None and logs why on failure). Poses are in reference frame "map", the
world's ENU frame (m, orientation a quaternion), not ~map_frame:
    /gazebo/set_model_state (gazebo_msgs/SetModelState): setModelStateDrone (model ~model_name at start_point,
        heading start_yaw, at rest), setModelPosition (a target cube at map x, y, upright).
    /gazebo/get_model_state (gazebo_msgs/GetModelState): modelPosition, :func:`model_position` (true position, m).
    /gazebo/pause_physics, /gazebo/unpause_physics (std_srvs/Empty): pausePhysics, unpausePhysics.
"""
from __future__ import annotations

from typing import Optional, Sequence, Tuple

import rospy
from gazebo_msgs.msg import ModelState
from gazebo_msgs.srv import GetModelState, GetModelStateRequest, SetModelState, SetModelStateRequest
from geometry_msgs.msg import Pose, Twist
from std_srvs.srv import Empty, EmptyRequest

from drone_ml_main import params, protocol
from drone_ml_main.control.service_call import call_service, call_with_timeout
from drone_ml_main.names import VehicleNames
from uav_common import frames

MODEL_REFERENCE_FRAME = "map"  # the reference frame of model poses in Gazebo's services (the world), not ~map_frame
GAZEBO_SET_MODEL_STATE = "/gazebo/set_model_state"
GAZEBO_GET_MODEL_STATE = "/gazebo/get_model_state"
GAZEBO_PAUSE_PHYSICS = "/gazebo/pause_physics"
GAZEBO_UNPAUSE_PHYSICS = "/gazebo/unpause_physics"


def start_model_state(start_point: Sequence[float], start_yaw_rad: float,
                      model_name: str = protocol.MODEL_NAME) -> ModelState:
    """Gazebo ModelState putting the UAV at rest at start_point (m, map ENU) with heading start_yaw_rad."""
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


def model_position(name: str, timeout: float) -> Optional[Tuple[float, float, float]]:
    """The true map position (m) of model ``name`` from Gazebo's / the simulator's get_model_state, or None when
    the model or the service is not there or does not answer within ``timeout`` s (for figures and summaries
    only: a real drone has no such service)."""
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
    return (p.x, p.y, p.z)


class SimulatorServices:
    """Gazebo / simulator client of the thesis: move models, read their true position, pause the physics (see the
    module doc for the services and their frames)."""

    def __init__(self, names: Optional[VehicleNames] = None, service_timeout: Optional[float] = None) -> None:
        """:param names: the vehicle's model name (default: the node's ~model_name; only ``model_name`` is used).
        :param service_timeout: s per service wait and per call (default ~service_timeout)."""
        self.model_name = (names if names is not None else VehicleNames.from_ros()).model_name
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

    def setModelStateDrone(self) -> bool:
        """Put the vehicle's model (~model_name) at rest at start_point with start_yaw (map frame). Sensors need a
        moment to settle before the next take-off."""
        request = SetModelStateRequest(model_state=start_model_state(self._start_point, self._start_yaw,
                                                                     self.model_name))
        return call_service("reset model state", GAZEBO_SET_MODEL_STATE, SetModelState, request, self._timeout,
                            "success")

    def setModelPosition(self, name: str, x: float, y: float) -> bool:
        """Move model ``name`` (a target cube) to map (x, y) (m), upright; the simulator rests it on the ground."""
        state = ModelState(model_name=name, reference_frame=MODEL_REFERENCE_FRAME)
        state.pose.position.x, state.pose.position.y = float(x), float(y)
        state.pose.orientation.w = 1.0
        return call_service(f"move {name}", GAZEBO_SET_MODEL_STATE, SetModelState,
                            SetModelStateRequest(model_state=state), self._timeout, "success")

    def modelPosition(self, name: Optional[str] = None) -> Optional[Tuple[float, float, float]]:
        """The true map position (m) of model ``name`` (default: the vehicle's, ~model_name; see
        :func:`model_position`), within service_timeout."""
        return model_position(self.model_name if name is None else name, self._timeout)

    def pausePhysics(self) -> bool:
        """Stop the simulation clock and the integration of the dynamics."""
        return call_service("pause physics", GAZEBO_PAUSE_PHYSICS, Empty, EmptyRequest(), self._timeout)

    def unpausePhysics(self) -> bool:
        """Resume the simulation after pausePhysics."""
        return call_service("unpause physics", GAZEBO_UNPAUSE_PHYSICS, Empty, EmptyRequest(), self._timeout)
