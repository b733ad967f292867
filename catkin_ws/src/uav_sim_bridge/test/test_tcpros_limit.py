"""tcpros_limit: a frame announced beyond the cap is refused before it is buffered; good frames pass unchanged."""
import io
import struct

import pytest
from std_msgs.msg import String

from uav_sim_bridge import tcpros_limit


def frame(msg) -> bytes:
    body = io.BytesIO()
    msg.serialize(body)
    return struct.pack("<I", len(body.getvalue())) + body.getvalue()


def buffer_of(data: bytes) -> io.BytesIO:
    b = io.BytesIO()
    b.write(data)  # rospy's read buffer: written up to tell(), read from the start
    return b


def test_good_frames_pass_through_the_cap():
    import rospy.msg

    read = tcpros_limit.capped(rospy.msg.deserialize_messages, limit=64)
    queue = []
    read(buffer_of(frame(String(data="hello")) + frame(String(data="again"))), queue, String)
    assert [m.data for m in queue] == ["hello", "again"]


@pytest.mark.parametrize("size", [65, 2 ** 31, 2 ** 32 - 1])
def test_a_frame_announced_beyond_the_cap_is_refused_at_once(size):
    import rospy.msg

    read = tcpros_limit.capped(rospy.msg.deserialize_messages, limit=64)
    b = buffer_of(frame(String(data="fine")) + struct.pack("<I", size) + b"xx")
    with pytest.raises(tcpros_limit.FrameTooLarge, match=f"{size} bytes announced"):
        read(b, [], String)
    assert b.tell() == len(frame(String(data="fine"))) + 6, "the buffer's write position moved"


def test_install_is_idempotent_and_covers_rospys_transports():
    import rospy.impl.tcpros_base as tcpros_base
    import rospy.msg

    before = (tcpros_base.deserialize_messages, rospy.msg.deserialize_messages)
    try:
        tcpros_limit.install()
        once = (tcpros_base.deserialize_messages, rospy.msg.deserialize_messages)
        tcpros_limit.install()
        assert (tcpros_base.deserialize_messages, rospy.msg.deserialize_messages) == once
        assert all(getattr(f, "capped", False) for f in once)
    finally:
        tcpros_base.deserialize_messages, rospy.msg.deserialize_messages = before
