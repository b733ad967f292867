"""The names a drone_ml_main node uses, resolved in its own namespace, so that ``<group ns="uav1">`` isolates a mission.

Topics are relative (:mod:`drone_ml_main.protocol`): the cameras, the control node's topics, the simulator's ground
truth and mavros's, which live under ``~mavros_ns`` (default "mavros"). In the root namespace they resolve to the names
of docs/ros-interface.md "Interfaces" (/mavros/state, /depth_camera_frontal/rgb/image_raw, ...), in uav1 to
/uav1/mavros/state, ... Gazebo's services stay global (/gazebo/set_model_state, ...), as in PX4's multi-vehicle Gazebo;
the vehicle is found there by ``~model_name`` (default "iris"). Frames are ``~map_frame`` and ``~base_frame`` (default
"map" and "base_link"; uav1/map and uav1/base_link under a tf_prefix). The defaults are protocol's.

Pure: :class:`VehicleNames` is built from any ``get_param`` (rospy.get_param in a node, a dict's get in a test),
and :func:`resolve` is ROS's own name resolution (rosgraph), without a master.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Iterable

from drone_ml_main import protocol


@dataclass(frozen=True)
class VehicleNames:
    """The names of one vehicle a node talks to.

    :param mavros_ns: mavros's namespace, relative to the node's ("" = the node's namespace itself).
    :param model_name: the vehicle's model name in Gazebo's services. :param map_frame: its local ENU frame.
    :param base_frame: its body frame.
    """

    mavros_ns: str = protocol.MAVROS_NS
    model_name: str = protocol.MODEL_NAME
    map_frame: str = protocol.MAP_FRAME
    base_frame: str = protocol.BASE_FRAME

    def __post_init__(self) -> None:
        if not self.model_name.strip():
            raise ValueError("~model_name must not be empty")
        for param, frame in (("~map_frame", self.map_frame), ("~base_frame", self.base_frame)):
            if not frame or frame.startswith("/"):
                raise ValueError(f"{param} must be a tf2 frame name (not empty, no leading '/'), got {frame!r}")

    @classmethod
    def from_params(cls, get_param: Callable[[str, Any], Any]) -> "VehicleNames":
        """From the node's private ~mavros_ns, ~model_name, ~map_frame and ~base_frame (``get_param(name,
        default)``, e.g. rospy.get_param); ValueError for an empty model or an invalid frame name."""
        return cls(mavros_ns=str(get_param("~mavros_ns", protocol.MAVROS_NS)),
                   model_name=str(get_param("~model_name", protocol.MODEL_NAME)),
                   map_frame=str(get_param("~map_frame", protocol.MAP_FRAME)),
                   base_frame=str(get_param("~base_frame", protocol.BASE_FRAME)))

    @classmethod
    def from_ros(cls) -> "VehicleNames":
        """This node's names once rospy is initialised; the defaults before (a library used without a node)."""
        import rospy

        return cls.from_params(rospy.get_param) if rospy.core.is_initialized() else cls()

    def mavros(self, name: str) -> str:
        """mavros's topic or service ``name`` (state, setpoint_raw/local, cmd/arming, ...) under ~mavros_ns."""
        ns = self.mavros_ns.rstrip("/")
        return f"{ns}/{name}" if ns else name


def resolve(name: str, node: str = "/") -> str:
    """``name`` (relative, private ~name or global) as ROS resolves it for the node whose full name is ``node``
    (e.g. /uav1/actuate_RL_choice, whose namespace is /uav1/): the name a rosbag or ``rostopic list`` shows. The
    default resolves a relative name in the root namespace, where the missions' bags are recorded."""
    from rosgraph import names as ros_names  # here: the bag readers' --help runs without ROS

    return ros_names.resolve_name(name, node, {})


def node_in(ns: str, name: str = "reader") -> str:
    """The full name of a node ``name`` in namespace ``ns`` (mission.launch's ns; "" or "/" is the root)."""
    ns = ns.strip("/")
    return f"/{ns}/{name}" if ns else f"/{name}"


def resolve_in(name: str, ns: str) -> str:
    """``name`` as a node in namespace ``ns`` resolves it ("" = the root): the name a mission flown with
    mission.launch ns:=``ns`` publishes it under, e.g. ``resolve_in(protocol.DEBUG_TOPIC, "m1")`` is
    /m1/actuate_RL_choice/debug."""
    return resolve(name, node_in(ns))


def mission_namespace(topics: Iterable[str]) -> str:
    """The namespace a mission was flown in, from the topic names of its bag (or a master's topic list): where the
    control node's debug stream is ("" for the root). ValueError when there is none, or streams of several
    namespaces (a bag of several missions: say which one)."""
    suffix = "/" + protocol.DEBUG_TOPIC
    found = sorted({t[:-len(suffix)].strip("/") for t in topics if t.endswith(suffix)})
    if not found:
        raise ValueError(f"no {suffix} in any namespace (the control node's debug stream)")
    if len(found) > 1:
        raise ValueError(f"{suffix} in more than one namespace: {', '.join('/' + n for n in found)}")
    return found[0]
