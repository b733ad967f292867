"""A cap on the TCPROS frames the bridge reads (its subscriptions and service requests).

rospy reads a frame's 4-byte length and then buffers until that many bytes have come, whatever the length says: a
peer announcing 4 GiB makes the node allocate it. Nothing the bridge subscribes to or serves comes near a
mebibyte (the largest, a mavros mission/push of PX4's 10,000 items, is about 0.4 MiB), so a frame announced
beyond :data:`MAX_FRAME_BYTES` ends that connection as a peer hanging up would (rospy's TransportTerminated:
its transports close the socket; a DeserializationError would leave a service connection open), and the node
goes on. rospy has no setting for this, so :func:`install` wraps the one function
its transports call to cut frames out of the read buffer, in this process only.
"""
from __future__ import annotations

import struct
from typing import Callable

from rospy.exceptions import TransportTerminated

MAX_FRAME_BYTES = 4 * 1024 * 1024  # bytes: ten times the largest request the bridge takes


class FrameTooLarge(TransportTerminated):
    """A frame announced beyond the cap: the connection is ended."""


def frames_within(buffer, start: int, limit: int) -> None:
    """Raise :class:`FrameTooLarge` when a frame length in ``buffer`` (from ``start`` to its write position)
    exceeds ``limit``; the buffer's position is left where it was."""
    end = buffer.tell()
    pos = start
    try:
        while end - pos >= 4:
            buffer.seek(pos)
            (size,) = struct.unpack("<I", buffer.read(4))
            if size > limit:
                raise FrameTooLarge(f"a TCPROS frame of {size} bytes announced, more than the "
                                                 f"{limit} bytes this node takes: connection refused")
            pos += 4 + size
    finally:
        buffer.seek(end)


def capped(read: Callable, limit: int = MAX_FRAME_BYTES) -> Callable:
    """``read`` (rospy.msg.deserialize_messages) that first checks the frame lengths against ``limit``."""
    def deserialize_messages(b, msg_queue, data_class, queue_size=None, max_msgs=None, start=0):
        frames_within(b, start, limit)
        return read(b, msg_queue, data_class, queue_size=queue_size, max_msgs=max_msgs, start=start)
    deserialize_messages.capped = True  # type: ignore[attr-defined]
    return deserialize_messages


def install(limit: int = MAX_FRAME_BYTES) -> None:
    """Cap every TCPROS frame this process reads (subscriptions, service requests and answers); idempotent."""
    import rospy.impl.tcpros_base as tcpros_base
    import rospy.msg

    for module in (tcpros_base, rospy.msg):
        if not getattr(module.deserialize_messages, "capped", False):
            module.deserialize_messages = capped(module.deserialize_messages, limit)
