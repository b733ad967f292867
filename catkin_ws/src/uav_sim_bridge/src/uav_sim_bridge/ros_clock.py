"""rospy's simulated-time subscription, for the nodes that do not need it.

Under ``/use_sim_time`` rospy subscribes every node to /clock at ``init_node``. The simulator publishes /clock
(100 Hz sim time by default), so each subscriber costs it one more write per clock message, through one more
thread hand-off (rospy's queued publisher yields the GIL on every write). Two nodes of this package need no such
subscription: the simulator is the clock's source and sets its own ROS time (:class:`OwnClock`), and the scene
markers node uses no time at all (:func:`drop_clock_subscription`).
"""
from __future__ import annotations

import rospy
from rospy.impl import simtime
from rospy.rostime import _set_rostime


def drop_clock_subscription() -> bool:
    """Unsubscribe this node from /clock (after ``rospy.init_node``); True if it was subscribed (sim time on)."""
    sub = getattr(simtime, "_clock_sub", None)
    if sub is None:
        return False
    sub.unregister()
    simtime._clock_sub = None
    return True


class OwnClock:
    """The ROS time of the node that publishes /clock: set when it publishes, not received back over TCP."""

    def __init__(self) -> None:
        self.sim_time = drop_clock_subscription()

    def set(self, stamp: rospy.Time) -> None:
        """What rospy's /clock subscriber would have done with the clock message of ``stamp``."""
        if self.sim_time:
            _set_rostime(stamp)
