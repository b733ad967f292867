"""mavros's param plugin, played by the simulator: ``<ns>/param/{get,set,pull,push}`` and ``param/param_value``.

Semantics as mavros 1.x (plugins/param.cpp) in front of PX4:
    get: reads the value (mavros answers from its cache of the FCU's values; here they are the same).
    set: integer field if non-zero, else real field if non-zero, else zero of the parameter's type; the response
        carries the value in force (the old one when the FCU refused). An unknown name is success=False.
    pull: every parameter goes onto the ROS parameter server as ``<ns>/param/<NAME>`` (mavros does this after
        connecting, too; so does the simulator at start) and the response counts them.
    push: every ``<ns>/param/<NAME>`` on the parameter server that names a parameter is sent; the response counts
        the accepted ones; unknown names are logged and skipped.
    param_value (mavros_msgs/Param): one message per value the FCU reports: all of them on a pull, and each
        change, whoever made it (mavros, MAVLink, boot overrides).

Threads: services run in rospy's threads, the change listener in whichever thread changed the value; all access
to the store happens under the node's lock.
"""
from __future__ import annotations

from typing import Callable, Dict

import rospy
from mavros_msgs.msg import Param, ParamValue
from mavros_msgs.srv import (ParamGet, ParamGetResponse, ParamPull, ParamPullResponse, ParamPush, ParamPushResponse,
                             ParamSet, ParamSetResponse)
from std_msgs.msg import Header

from uav_sim_bridge.fcu.params import ParamStore


def param_value(store: ParamStore, name: str) -> ParamValue:
    """mavros_msgs/ParamValue of a parameter: integer or real field by its type."""
    value = store.get(name)
    if store.spec(name).is_int:
        return ParamValue(integer=int(value), real=0.0)
    return ParamValue(integer=0, real=float(value))


class MavrosParamPlugin:
    """The four services and the param_value topic on one parameter store.

    :param store: the FCU's parameters.
    :param lock: the lock that guards the simulator.
    :param ns: mavros namespace, e.g. ``/mavros``.
    :param log_result: (what, ok, reason) logger of the node.
    :param defer: wraps each service handler (the node's pipelined lockstep runs them at its gate).
    """

    def __init__(self, store: ParamStore, lock, ns: str, log_result: Callable[[str, bool, str], None],
                 defer: Callable[[Callable], Callable] = lambda handler: handler) -> None:
        self.store = store
        self.lock = lock
        self.ns = ns.rstrip("/")
        self._log = log_result
        self.pub_value = rospy.Publisher(f"{self.ns}/param/param_value", Param, queue_size=2000)
        self.services = [
            rospy.Service(f"{self.ns}/param/get", ParamGet, defer(self._srv_get)),
            rospy.Service(f"{self.ns}/param/set", ParamSet, defer(self._srv_set)),
            rospy.Service(f"{self.ns}/param/pull", ParamPull, defer(self._srv_pull)),
            rospy.Service(f"{self.ns}/param/push", ParamPush, defer(self._srv_push)),
        ]
        store.add_listener(self._on_change)

    def close(self) -> None:
        self.store.remove_listener(self._on_change)

    def _message(self, name: str) -> Param:
        return Param(header=Header(stamp=rospy.Time.now()), param_id=name, value=param_value(self.store, name),
                     param_index=self.store.index(name), param_count=self.store.count())

    def _on_change(self, name: str, value) -> None:
        """A value changed: mavros republishes it and updates its ROS parameter."""
        with self.lock:
            msg = self._message(name)
        self.pub_value.publish(msg)
        try:
            rospy.set_param(f"{self.ns}/param/{name}", value)
        except Exception as exc:  # a master that went away must not fail the change itself
            rospy.logwarn_throttle(5.0, f"uav_sim_bridge: could not mirror {name} to the parameter server: {exc}")

    def pull(self) -> int:
        """All values onto the parameter server in one call and onto param_value; returns how many."""
        with self.lock:
            values: Dict[str, object] = {n: self.store.get(n) for n in self.store.names()}
            msgs = [self._message(n) for n in self.store.names()]
        rospy.set_param(f"{self.ns}/param", values)
        for msg in msgs:
            self.pub_value.publish(msg)
        return len(values)

    def _srv_get(self, req) -> ParamGetResponse:
        with self.lock:
            if not self.store.has(req.param_id):
                rospy.logwarn(f"uav_sim_bridge: param/get: unknown parameter {req.param_id!r}")
                return ParamGetResponse(success=False)
            return ParamGetResponse(success=True, value=param_value(self.store, req.param_id))

    def _srv_set(self, req) -> ParamSetResponse:
        name = req.param_id
        with self.lock:
            if not self.store.has(name):
                rospy.logwarn(f"uav_sim_bridge: param/set: unknown parameter {name!r}")
                return ParamSetResponse(success=False)
            if req.value.integer != 0:
                value = req.value.integer
            elif req.value.real != 0.0:
                value = req.value.real
            else:
                value = 0 if self.store.spec(name).is_int else 0.0
            ok, reason = self.store.set(name, value)
            response = ParamSetResponse(success=ok, value=param_value(self.store, name))
        self._log(f"param/set {name}={value}", ok, reason)
        return response

    def _srv_pull(self, req) -> ParamPullResponse:
        count = self.pull()
        rospy.loginfo(f"uav_sim_bridge: param/pull: {count} parameters on {self.ns}/param")
        return ParamPullResponse(success=True, param_received=count)

    def _srv_push(self, req) -> ParamPushResponse:
        try:
            values = rospy.get_param(f"{self.ns}/param", {})
        except KeyError:
            values = {}
        sent = 0
        for name, value in (values.items() if isinstance(values, dict) else ()):
            with self.lock:
                if not self.store.has(name):
                    rospy.logwarn(f"uav_sim_bridge: param/push: unknown parameter {name!r} skipped")
                    continue
                if value == self.store.get(name):
                    sent += 1  # mavros sends it anyway; the FCU accepts the value it has
                    continue
                ok, reason = self.store.set(name, value)
            self._log(f"param/push {name}={value}", ok, reason)
            sent += int(ok)
        return ParamPushResponse(success=True, param_transfered=sent)
