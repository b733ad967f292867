"""Node ``commander`` (scripts/commander.py): the thesis's Commander keeping the UAV state, logged at 1 Hz.

ROS parameters, topics and services: those of :class:`drone_ml_main.control.commander.Commander` (it subscribes to
the mavros state topics; this node calls no service and publishes no setpoint).
"""
from __future__ import annotations

import rospy

from drone_ml_main.control.commander import Commander, format_drone_state


def main() -> None:
    """Node ``commander``: keep the UAV state current and log it at 1 Hz."""
    rospy.init_node("commander")
    commander = Commander()
    commander.updateStateAct()
    rate = rospy.Rate(1.0)
    while not rospy.is_shutdown():
        if commander.state_received:
            rospy.loginfo("%s", format_drone_state(commander.drone_state, commander.state))
        else:
            rospy.loginfo("waiting for a connected FCU on %s", commander.topic("state"))
        try:
            rate.sleep()
        except rospy.ROSTimeMovedBackwardsException:  # simulation reset: keep logging
            continue
        except rospy.ROSInterruptException:
            break
