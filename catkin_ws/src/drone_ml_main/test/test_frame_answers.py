"""The control node answers every frame it holds (actuate_RL_choice._answer_frame): the episode's setpoint when the
frame's handling works, a position hold (logged, counted as fallbacks.callback_error) when it raises, so that the
lockstep simulator, waiting for that answer, never stalls on a failed frame. Runs without a ROS master."""
import threading
from types import SimpleNamespace

import pytest
import rospy

from drone_ml_main.control.commander import POSITION_YAW_TYPE_MASK
from drone_ml_main.control.episode import SetpointCommand, SetpointKind
from drone_ml_main.nodes.actuate_RL_choice import ActuateRLChoice


class _Gate:
    def __init__(self) -> None:
        self.waited = []

    def wait(self, t: float) -> None:
        self.waited.append(t)


@pytest.fixture
def node(monkeypatch):
    """The node's frame-answering state, without its ROS wiring."""
    errors = []
    monkeypatch.setattr(rospy, "logerr_throttle", lambda period, text: errors.append(text))
    n = ActuateRLChoice.__new__(ActuateRLChoice)
    n.gate, n.lock, n.callback_errors, n.published, n.errors = _Gate(), threading.Lock(), 0, [], errors
    n.commander = SimpleNamespace(publishSetpoint=n.published.append)
    n._vehicle_at = lambda t: SimpleNamespace(position=(1.0, 2.0, 3.5), rpy=(0.0, 0.0, 0.25))
    chase = SetpointCommand(SetpointKind.BODY_VELOCITY, velocity=(0.5, 0.0, 0.0), yaw_rate=0.1)
    n.episode = SimpleNamespace(setpoint=lambda t, yaw: chase)
    return n


def test_a_frame_that_fails_is_answered_with_a_hold_and_counted(node) -> None:
    def broken(t, state):
        raise ValueError("a NaN in the cloud")

    stamp = rospy.Time.from_sec(12.3)
    assert ActuateRLChoice._answer_frame(node, stamp, broken) is None
    (hold,) = node.published
    assert hold.header.stamp == stamp and hold.type_mask == POSITION_YAW_TYPE_MASK
    assert (hold.position.x, hold.position.y, hold.position.z, hold.yaw) == (1.0, 2.0, 3.5, 0.25)
    assert node.callback_errors == 1 and "frame t=12.30 failed (ValueError: a NaN in the cloud)" in node.errors[0]
    assert node.gate.waited == [pytest.approx(12.3)]


def test_a_frame_that_works_is_answered_with_the_episodes_setpoint(node) -> None:
    after = []
    out = ActuateRLChoice._answer_frame(node, rospy.Time.from_sec(4.0), lambda t, state: "seen", after.append)
    (setpoint,) = node.published
    assert out == "seen" and after == ["seen"] and node.callback_errors == 0
    assert (setpoint.velocity.x, setpoint.yaw_rate) == (0.5, pytest.approx(0.1))
    assert setpoint.header.stamp.to_sec() == 4.0
