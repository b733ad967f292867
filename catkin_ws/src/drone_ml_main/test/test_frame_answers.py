"""The control node answers every frame it holds (control.frame_responder.FrameResponder, which actuate_RL_choice
builds): the episode's setpoint when the frame's handling works, a position hold (logged, counted as
fallbacks.callback_error) when it raises, so that the lockstep simulator, waiting for that answer, never stalls on a
failed frame. Runs without a ROS master."""
import threading
from types import SimpleNamespace

import pytest
import rospy
from geometry_msgs.msg import PoseStamped, TwistStamped

from drone_ml_main.control.commander import POSITION_YAW_TYPE_MASK
from drone_ml_main.control.drone_state import PositionNoise
from drone_ml_main.control.episode import SetpointCommand, SetpointKind
from drone_ml_main.control.frame_responder import FrameResponder
from drone_ml_main.nodes.actuate_RL_choice import ActuateRLChoice


class _Gate:
    def __init__(self) -> None:
        self.waited = []

    def wait(self, t: float) -> None:
        self.waited.append(t)


class _Commander:
    """The Commander's part a responder uses: the pose history, the noise, the setpoint publisher."""

    def __init__(self, pose: PoseStamped, velocity: TwistStamped) -> None:
        self.published, self.asked = [], []
        self.pose, self.velocity = pose, velocity
        self.noise = PositionNoise(0.0, 0)

    def state_at(self, t: float, wall_timeout: float):
        self.asked.append((t, wall_timeout))
        return self.pose, self.velocity

    def publishSetpoint(self, target) -> None:
        self.published.append(target)


def _pose(x: float, y: float, z: float) -> PoseStamped:
    pose = PoseStamped()
    pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = x, y, z
    pose.pose.orientation.z, pose.pose.orientation.w = 0.12467473338522769, 0.9921976672293290  # yaw 0.25 rad
    return pose


@pytest.fixture
def responder(monkeypatch):
    """A FrameResponder over a fake gate, commander and episode (no node, no ROS)."""
    errors = []
    monkeypatch.setattr(rospy, "logerr_throttle", lambda period, text: errors.append(text))
    velocity = TwistStamped()
    velocity.twist.linear.z = -0.2
    chase = SetpointCommand(SetpointKind.BODY_VELOCITY, velocity=(0.5, 0.0, 0.0), yaw_rate=0.1)
    episode = SimpleNamespace(setpoint=lambda t, yaw: chase)
    r = FrameResponder(_Gate(), threading.Lock(), _Commander(_pose(1.0, 2.0, 3.5), velocity), episode, pose_wait=0.7)
    r.errors = errors
    return r


def test_a_frame_that_fails_is_answered_with_a_hold_and_counted(responder) -> None:
    def broken(t, state):
        raise ValueError("a NaN in the cloud")

    stamp = rospy.Time.from_sec(12.3)
    assert responder.answer_frame(stamp, broken) is None
    (hold,) = responder.commander.published
    assert hold.header.stamp == stamp and hold.type_mask == POSITION_YAW_TYPE_MASK
    assert (hold.position.x, hold.position.y, hold.position.z) == (1.0, 2.0, 3.5)
    assert hold.yaw == pytest.approx(0.25)
    assert responder.callback_errors == 1
    assert "frame t=12.30 failed (ValueError: a NaN in the cloud)" in responder.errors[0]
    assert responder.gate.waited == [pytest.approx(12.3)]


def test_a_frame_that_works_is_answered_with_the_episodes_setpoint(responder) -> None:
    after, seen = [], []

    def handle(t, state):
        seen.append((t, state.position, state.velocity, state.rpy[2]))
        return "seen"

    out = responder.answer_frame(rospy.Time.from_sec(4.0), handle, after.append)
    (setpoint,) = responder.commander.published
    assert out == "seen" and after == ["seen"] and responder.callback_errors == 0
    assert (setpoint.velocity.x, setpoint.yaw_rate) == (0.5, pytest.approx(0.1))
    assert setpoint.header.stamp.to_sec() == 4.0
    # the handler saw the vehicle of the frame's own stamp, asked for with ~pose_wait
    assert responder.commander.asked == [(4.0, 0.7)]
    assert seen == [(4.0, (1.0, 2.0, 3.5), (0.0, 0.0, -0.2), pytest.approx(0.25))]


def test_no_pose_yet_means_no_answer(responder) -> None:
    responder.commander.pose = None
    assert responder.answer_frame(rospy.Time.from_sec(1.0), lambda t, state: "seen") is None
    assert responder.commander.published == [] and responder.callback_errors == 0


def test_the_node_reports_its_responders_failed_frames() -> None:
    """ActuateRLChoice's fallbacks (its summary's callback_error) read the responder's count."""
    node = ActuateRLChoice.__new__(ActuateRLChoice)
    node.responder = SimpleNamespace(callback_errors=3)
    node.commander = SimpleNamespace(state_wait_timeouts=2)
    node.gate = SimpleNamespace(timeouts=1)
    fallbacks = node.fallbacks()
    assert (fallbacks["callback_error"], fallbacks["pose_wait"], fallbacks["action_wait"]) == (3, 2, 1)
