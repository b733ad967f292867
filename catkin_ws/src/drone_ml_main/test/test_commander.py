"""Commander (mavros), SimulatorServices (Gazebo's services) and the key-control node against a fake rospy: setpoint
masks, every failure path (missing service, raising or hung call, FCU refusal), the OFFBOARD warm-up,
setControlPosMode, the model services and the g -> AUTO.LOITER sequence.

No assertion reads the wall clock: a hung service is one that waits on an event the test holds, and the OFFBOARD
warm-up runs on a virtual clock, so the tests check what happens in which order, not how fast the machine is."""
import math
import threading

import pytest
import rospy
from gazebo_msgs.srv import GetModelStateResponse, SetModelStateResponse
from geometry_msgs.msg import PoseStamped, TwistStamped
from mavros_msgs.msg import PositionTarget, State
from mavros_msgs.srv import CommandBoolResponse, CommandLongResponse, SetModeResponse
from std_msgs.msg import Float64, String

from drone_ml_main.control import commander as cm
from drone_ml_main.control import sim_services as ss
from drone_ml_main.names import VehicleNames
from drone_ml_main.nodes.publish_key_controls import KeyControlNode


class FakePub:
    def __init__(self, *a, **k): self.msgs = []
    def publish(self, m): self.msgs.append(m)


class FakeTimer:
    instances = []
    def __init__(self, period, cb): self.period, self.cb = period, cb; FakeTimer.instances.append(self)
    def shutdown(self): pass


class VirtualClock:
    """Stands in for the commander's ``time`` module: monotonic() only moves when the code under test sleeps."""

    def __init__(self) -> None:
        self.now = 1000.0
        self.slept = 0.0

    def monotonic(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        self.slept += seconds
        self.now += seconds


# Set when the test ends: a "hang" service call blocks on it (the commander must give up long before).
HUNG_CALLS_RELEASE = threading.Event()


@pytest.fixture
def env(monkeypatch):
    monkeypatch.setattr(cm.rospy, "Publisher", FakePub)
    monkeypatch.setattr(cm.rospy, "Timer", FakeTimer)
    calls = []
    behaviour = {}
    holder = [None]  # the Commander, whose mavros/state the fake set_mode answers on
    def wait_for_service(name, timeout=None):
        calls.append(("wait", name, timeout))
        if behaviour.get(name) == "missing":
            raise rospy.ROSException("timeout exceeded while waiting for service %s" % name)
    class Proxy:
        def __init__(self, name, t): self.name, self.t = name, t
        def __call__(self, req):
            calls.append(("call", self.name, req))
            b = behaviour.get(self.name)
            if b == "raise": raise rospy.ServiceException("boom")
            if b == "hang":
                HUNG_CALLS_RELEASE.wait(60.0)
                calls.append(("answered", self.name, req))
            if b == "refuse":
                refused = {"SetMode": SetModeResponse(mode_sent=False)}
                return refused.get(self.t.__name__, CommandBoolResponse(success=False))
            if self.t.__name__ == "SetMode":  # mavros/state follows, unless the FCU refuses the mode
                if b != "fcu_refuse":
                    holder[0]._on_state(State(connected=True, mode=req.custom_mode))
                return SetModeResponse(mode_sent=True)
            if self.t.__name__ == "CommandBool": return CommandBoolResponse(success=True)
            if self.t.__name__ == "CommandLong": return CommandLongResponse(success=True)
            if self.t.__name__ == "SetModelState":
                return SetModelStateResponse(success=b != "gz_refuse", status_message="nope")
            if self.t.__name__ == "GetModelState":  # a known model stands at (4, -5, 0.25)
                answer = GetModelStateResponse(success=req.model_name in ("iris", "target_1"))
                answer.pose.position.x, answer.pose.position.y, answer.pose.position.z = 4.0, -5.0, 0.25
                return answer
            return self.t._response_class()
    monkeypatch.setattr(cm.rospy, "wait_for_service", wait_for_service)
    monkeypatch.setattr(cm.rospy, "ServiceProxy", Proxy)
    monkeypatch.setattr(cm.rospy, "Time", type("T", (), {"now": staticmethod(lambda: __import__("genpy").Time(1, 0))}))
    logs = []
    for lvl in ("loginfo", "logwarn", "logerr"):
        monkeypatch.setattr(cm.rospy, lvl, lambda fmt, *a, lvl=lvl: logs.append((lvl, fmt % a)))
    c = cm.Commander(service_timeout=0.3)
    holder[0] = c
    HUNG_CALLS_RELEASE.clear()
    yield c, calls, behaviour, logs
    HUNG_CALLS_RELEASE.set()  # let the abandoned call threads finish


def test_masks():
    v = cm.velocity_setpoint(1, 2, 3, 0.5)
    assert v.coordinate_frame == PositionTarget.FRAME_BODY_NED and v.type_mask == 1479
    p = cm.position_setpoint(1, 2, 3)
    assert p.coordinate_frame == PositionTarget.FRAME_LOCAL_NED and p.type_mask == 3576
    assert cm.position_setpoint(1, 2, 3, 0.1).type_mask == 2552


def test_modes(env):
    c, calls, behaviour, logs = env
    assert c.setHoldMode()
    req = calls[-1][2]
    assert calls[-1][1] == "mavros/set_mode" and req.custom_mode == "AUTO.LOITER"
    assert c.setAutoRTLMode() and calls[-1][2].custom_mode == "AUTO.RTL"
    assert c.setAutoLandMode() and calls[-1][2].custom_mode == "AUTO.LAND"
    assert c.setArm() and calls[-1][2].value is True
    assert c.setDisarm() and calls[-1][2].value is False
    assert c.setForceDisarm()
    r = calls[-1][2]
    assert (calls[-1][1], r.command, r.param1, r.param2) == ("mavros/cmd/command", 400, 0.0, 21196.0)
    # the mavros client calls mavros's services only: the simulator's are SimulatorServices'
    assert all(x[1].startswith("mavros/") for x in calls)


def test_sim_services(env, monkeypatch):
    _, calls, behaviour, logs = env
    monkeypatch.setattr(ss, "map_origin", lambda frame, wait: ((0.0, 0.0, 0.0), f"world -> {frame}"))
    sim = ss.SimulatorServices(service_timeout=0.3)
    assert sim.setModelStateDrone()
    ms = calls[-1][2].model_state
    assert calls[-1][1] == "/gazebo/set_model_state"
    assert (ms.model_name, ms.reference_frame, ms.pose.position.z, ms.pose.orientation.w) == ("iris", "world", 2.5, 1.0)
    assert sim.setModelPosition("target_2", 1.5, -3.0)
    ms = calls[-1][2].model_state
    assert (ms.model_name, ms.reference_frame) == ("target_2", "world")
    assert (ms.pose.position.x, ms.pose.position.y) == (1.5, -3.0)
    assert ms.pose.orientation.w == 1.0
    assert sim.pausePhysics() and calls[-1][1] == "/gazebo/pause_physics"
    assert sim.unpausePhysics() and calls[-1][1] == "/gazebo/unpause_physics"
    assert sim.modelPosition() == (4.0, -5.0, 0.25) and calls[-1][1] == "/gazebo/get_model_state"
    assert (calls[-1][2].model_name, calls[-1][2].relative_entity_name) == ("iris", "world")
    assert sim.modelPosition("target_1") == (4.0, -5.0, 0.25)
    assert sim.modelPosition("target_9") is None  # not in the world: no position, no exception
    behaviour["/gazebo/set_model_state"] = "gz_refuse"
    assert sim.setModelStateDrone() is False and "(nope)" in logs[-1][1]
    assert sim.setModelPosition("target_0", 0.0, 0.0) is False and logs[-1][1].startswith("move target_0 refused")
    behaviour["/gazebo/unpause_physics"] = "missing"
    assert sim.unpausePhysics() is False and "not available" in logs[-1][1]
    with pytest.raises(ValueError, match="service_timeout"):
        ss.SimulatorServices(service_timeout=0.0)


def test_sim_services_speak_the_vehicle_map_frame_and_gazebo_the_world(env, monkeypatch):
    """uav1's map starts at its spawn point (the simulator's world -> uav1/map): a cube put at map (1.5, -3) goes
    to world (4.5, -5), the vehicle's start point and a model's position come back in map."""
    _, calls, _behaviour, logs = env
    asked = []
    monkeypatch.setattr(ss, "map_origin", lambda frame, wait: (asked.append(frame) or (3.0, -2.0, 0.5), "tf"))
    sim = ss.SimulatorServices(VehicleNames(model_name="iris", map_frame="uav1/map"), service_timeout=0.3)
    assert sim.setModelPosition("target_2", 1.5, -3.0)
    ms = calls[-1][2].model_state
    assert (ms.reference_frame, ms.pose.position.x, ms.pose.position.y) == ("world", 4.5, -5.0)
    assert sim.setModelStateDrone()
    start = calls[-1][2].model_state.pose.position
    assert (start.x, start.y, start.z) == (3.0, -2.0, 3.0)  # start_point (0, 0, 2.5) of the vehicle's map
    assert sim.modelPosition() == (1.0, -3.0, -0.25)  # the model at world (4, -5, 0.25)
    assert asked == ["uav1/map"], "the origin is looked up once, for the vehicle's own map frame"
    monkeypatch.setattr(ss, "map_origin", lambda frame, wait: (None, f"no world -> {frame} transform"))
    lost = ss.SimulatorServices(VehicleNames(model_name="iris", map_frame="map"), service_timeout=0.3)
    assert lost.modelPosition() == (4.0, -5.0, 0.25)
    assert logs[-1][0] == "logwarn" and "no world -> map transform" in logs[-1][1], logs[-1]


def test_map_origin_is_the_world_to_map_transform_of_tf_static(monkeypatch):
    from geometry_msgs.msg import TransformStamped
    from tf2_msgs.msg import TFMessage

    def transform(parent, child, x):
        t = TransformStamped()
        t.header.frame_id, t.child_frame_id, t.transform.translation.x = parent, child, x
        return t

    class LatchedTfStatic:  # what a subscriber of the latched /tf_static gets at once
        def __init__(self, topic, _type, callback, queue_size=None):
            assert topic == "/tf_static"
            callback(TFMessage(transforms=[transform("base_link", "camera", 9.0), transform("world", "uav1/map", 3.0)]))
        def unregister(self):
            pass

    monkeypatch.setattr(ss.rospy, "Subscriber", LatchedTfStatic)
    assert ss.map_origin("uav1/map", 1.0) == ((3.0, 0.0, 0.0), "world -> uav1/map on /tf_static")
    origin, why = ss.map_origin("uav2/map", 0.2)
    assert origin is None and "no world -> uav2/map transform on /tf_static within 0.2 s" == why


def test_failures(env):
    c, calls, behaviour, logs = env
    behaviour["mavros/set_mode"] = "missing"
    assert c.setHoldMode() is False and "not available" in logs[-1][1]
    behaviour["mavros/set_mode"] = "raise"
    assert c.setHoldMode() is False and "raised ServiceException" in logs[-1][1]
    behaviour["mavros/set_mode"] = "refuse"
    assert c.setHoldMode() is False and "mode_sent false" in logs[-1][1]
    behaviour["mavros/set_mode"] = "fcu_refuse"  # sent (mode_sent true), but mavros/state never shows it
    assert c.setAutoRTLMode() is False and "still says ''" in logs[-1][1] and "refused by the FCU" in logs[-1][1]
    behaviour["mavros/cmd/arming"] = "refuse"
    assert c.setArm() is False and "success false" in logs[-1][1]
    behaviour["mavros/set_mode"] = "hang"
    calls.clear()
    assert c.setHoldMode() is False
    # it gave up after service_timeout while the server still had not answered
    assert logs[-1] == ("logerr", "set mode AUTO.LOITER failed: service mavros/set_mode gave no answer within 0.3 s")
    assert [x[0] for x in calls] == ["wait", "call"] and not HUNG_CALLS_RELEASE.is_set()


def test_offboard_prestream(env, monkeypatch):
    c, calls, behaviour, logs = env
    clock = VirtualClock()
    monkeypatch.setattr(cm, "time", clock)
    # the fake timer never fires: prestream waits out the whole service_timeout, then still asks for OFFBOARD
    calls.clear()
    assert c.setOffboardMode()
    assert clock.slept == pytest.approx(c.service_timeout, abs=0.011) and c._stream_count == 0
    assert [(x[0], x[1]) for x in calls] == [("wait", "mavros/set_mode"), ("call", "mavros/set_mode")]
    assert calls[-1][2].custom_mode == "OFFBOARD"
    timer = FakeTimer.instances[-1]
    assert abs(timer.period.to_sec() - 0.05) < 1e-9
    # once the stream has sent OFFBOARD_PRESTREAM_MSGS setpoints the mode is asked for without any wait
    for _ in range(cm.OFFBOARD_PRESTREAM_MSGS + 2): timer.cb(None)
    clock.slept = 0.0
    calls.clear()
    assert c.setOffboardMode()
    assert clock.slept == 0.0 and [x[1] for x in calls if x[0] == "call"] == ["mavros/set_mode"]
    msgs = c._setpoint_pub.msgs
    assert len(msgs) == cm.OFFBOARD_PRESTREAM_MSGS + 2
    assert msgs[-1].coordinate_frame == PositionTarget.FRAME_BODY_NED and msgs[-1].velocity.x == 0


def test_control_pos(env):
    c, calls, behaviour, logs = env
    c.state = State(connected=True, armed=False, mode="AUTO.LOITER")
    FakeTimer.instances.clear()
    c._stream_count = 100
    assert c.setControlPosMode(1, 2, 3)
    names = [x[1] for x in calls if x[0] == "call"]
    assert names == ["mavros/set_mode", "mavros/cmd/arming"]
    m = c._setpoint_pub.msgs[-1]
    assert (m.position.x, m.position.y, m.position.z, m.type_mask) == (1, 2, 3, 3576)
    calls.clear()
    c.state = State(connected=True, armed=True, mode="OFFBOARD")
    assert c.setControlPosYawMode(1, 2, 3, 0.5)
    assert [x for x in calls if x[0] == "call"] == []
    assert c._setpoint_pub.msgs[-1].yaw == pytest.approx(0.5)


def test_state_callbacks(env, monkeypatch):
    c, calls, behaviour, logs = env
    assert not c.wait_for_state(0.05)
    p = PoseStamped(); p.pose.position.x = 1; p.pose.orientation.w = 1
    c._on_pose(p)
    c._on_state(State(connected=True))
    assert c.wait_for_state(0.05)
    tw = TwistStamped(); tw.twist.linear.x = 0.5
    c._on_velocity(tw)
    c._on_rel_alt(Float64(2.0))
    assert c.drone_state.position.x == 1 and c.drone_state.linear_vel.x == 0.5 and c.drone_state.rel_alt.data == 2
    print(cm.format_drone_state(c.drone_state, c.state))


def test_key_node(env):
    c, calls, behaviour, logs = env
    c._stream_count = 100
    c.state = State(connected=True, armed=True, mode="AUTO.LOITER")
    import drone_ml_main.nodes.publish_key_controls as kn
    kl = []
    node = KeyControlNode(c)
    orig = kn.rospy.logwarn
    kn.rospy.logwarn = lambda fmt, *a: kl.append(fmt % a)
    try:
        assert not node.handle_text("g 1 two")
        node._on_key(String("zz"))
        assert "ignoring" in kl[0] and "two" in kl[0]
        calls.clear()
        assert node.handle_text("w")
        m = c._setpoint_pub.msgs[-1]
        assert m.velocity.x == pytest.approx(0.7) and m.coordinate_frame == 8
        assert [x[2].custom_mode for x in calls if x[0] == "call"] == ["OFFBOARD"]
        c.state = State(connected=True, armed=True, mode="OFFBOARD")
        calls.clear()
        node.handle_text("Left")
        assert c._setpoint_pub.msgs[-1].yaw_rate == pytest.approx(math.radians(30))
        assert [x for x in calls if x[0] == "call"] == []
        node.handle_text("g 0 0 2")
        assert c._setpoint_pub.msgs[-1].type_mask == 3576
        node._check_goto()
        assert node.keys.goto_target == (0, 0, 2)
        p = PoseStamped(); p.pose.position.z = 2.03; p.pose.orientation.w = 1
        c._on_pose(p)
        calls.clear()
        node._check_goto()
        assert node.keys.goto_target is None
        assert [x[2].custom_mode for x in calls if x[0] == "call"] == ["AUTO.LOITER"]
        calls.clear()
        node.handle_text("h")
        assert c._setpoint_pub.msgs[-1].velocity.x == 0
        node.handle_text("k")
        assert [x[1] for x in calls if x[0] == "call"] == ["mavros/set_mode", "/gazebo/set_model_state"]
    finally:
        kn.rospy.logwarn = orig


def test_a_vehicle_of_its_own_names(env):
    """In a multi-vehicle world (PX4's uav1 namespace, model iris_1, tf_prefix uav1) the Commander's mavros names
    and setpoint frames and the SimulatorServices' model are the node's ~mavros_ns, ~map_frame / ~base_frame and
    ~model_name; Gazebo's services stay global."""
    _, calls, _, _ = env
    names = VehicleNames(mavros_ns="fcu", model_name="iris_1", map_frame="uav1/map", base_frame="uav1/base_link")
    c = cm.Commander(names, service_timeout=0.3)
    assert c.topic("state") == "fcu/state"
    c._on_state(State(connected=True, mode="AUTO.LOITER"))  # what fcu/state says (this fake answers the env's)
    assert c.setHoldMode() and calls[-1][1] == "fcu/set_mode"
    sim = ss.SimulatorServices(names, service_timeout=0.3)
    assert sim.setModelStateDrone() and calls[-1][1] == "/gazebo/set_model_state"
    assert calls[-1][2].model_state.model_name == "iris_1"
    sim.modelPosition()
    assert calls[-1][1] == "/gazebo/get_model_state" and calls[-1][2].model_name == "iris_1"
    c.setVelocityCommand(1.0, 0.0, 0.0, 0.0)
    assert c._setpoint_pub.msgs[-1].header.frame_id == "uav1/base_link"
    c.setPositionTarget(cm.position_setpoint(1.0, 2.0, 3.0, frame_id=c.names.map_frame))
    assert c._setpoint_pub.msgs[-1].header.frame_id == "uav1/map"
    c.stopSetpointStream()
