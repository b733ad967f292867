"""mavros's param plugin, played by the simulator: ``<ns>/param/{get,set,pull,push}`` and ``param/param_value``.

Semantics as mavros 1.x (plugins/param.cpp) in front of PX4:
    get: reads the value (mavros answers from its cache of the FCU's values; here they are the same).
    set: integer field if non-zero, else real field if non-zero, else zero of the parameter's type; the response
        carries the value in force (the old one when the FCU refused). An unknown name is success=False. A value
        the parameter's type cannot hold is refused (an INT32 beyond -2^31..2^31-1, such as an integer 2^40; a
        FLOAT beyond float32 or not finite), as is one outside the catalogue's range; the value stays. (mavros 1
        narrows the int64 field with ``static_cast<int>``, so PX4 would get 2^40 as 0.)
    pull: every parameter goes onto the ROS parameter server as ``<ns>/param/<NAME>`` (mavros does this after
        connecting, too; so does the simulator at start) and the response counts them.
    push: every ``<ns>/param/<NAME>`` on the parameter server that names a parameter is sent; the response counts
        the accepted ones; unknown names are logged and skipped.
    param_value (mavros_msgs/Param): one message per value the FCU reports: all of them on a pull, and each
        change, whoever made it (mavros, MAVLink, boot overrides).

Threads: services run in rospy's threads (or, pipelined, on the simulation thread at the lockstep gate, with the
node's lock held), the change listener in whichever thread changed the value, under the lock. All access to the
store happens under the node's lock, and no call to the ROS master does: the values go onto the parameter server
from a :class:`ParamMirror` thread, newest value per name, in the order they changed, so the server ends up with the
FCU's values. set, pull and push answer once their values are on the server (as mavros, which updates its ROS
parameter when the FCU's PARAM_VALUE arrives, before it answers), waiting at most ``MIRROR_WAIT_S`` off the lock.
Log lines of sets, refusals and unknown names are rate-limited per kind.
"""
from __future__ import annotations

import threading
from collections import OrderedDict
from functools import partial
from typing import Callable, Dict, Optional, Tuple

import rospy
from mavros_msgs.msg import Param, ParamValue
from mavros_msgs.srv import (ParamGet, ParamGetResponse, ParamPull, ParamPullResponse, ParamPush, ParamPushResponse,
                             ParamSet, ParamSetResponse)
from std_msgs.msg import Header

from uav_sim_bridge.fcu.params import ParamStore
from uav_sim_bridge.log_limit import KindLimiter

MIRROR_WAIT_S = 5.0  # s (wall) a service waits for its values to reach the parameter server before answering
MIRROR_RETRY_S = 0.5  # s (wall) between tries of a value the master did not take
LOG_BURST, LOG_WINDOW_S = 5, 10.0  # lines per kind per window (s of wall time)


def param_value(store: ParamStore, name: str) -> ParamValue:
    """mavros_msgs/ParamValue of a parameter: integer or real field by its type."""
    value = store.get(name)
    if store.spec(name).is_int:
        return ParamValue(integer=int(value), real=0.0)
    return ParamValue(integer=0, real=float(value))


def _master_set(key: str, value) -> None:
    """rospy.set_param, looked up at each call (so a test can stand in for the master)."""
    rospy.set_param(key, value)


class ParamMirror:
    """Puts values onto the ROS parameter server from a thread of its own, so that no caller waits on the master.

    Pending values are coalesced per key (only the newest goes out) and sent in the order of their last change; a
    dict value is a whole subtree (``rospy.set_param`` of a namespace), which supersedes pending keys below it. A
    value the master refuses or cannot take (it went away) is tried again every ``retry_s`` until a newer one
    replaces it, so the server's final state is the last value put for each key.

    :param set_param: the master call, (key, value) -> None
    :param log_warn: where failures are reported (rate-limited)
    :param retry_s: s between tries of a failed value
    """

    def __init__(self, set_param: Callable[[str, object], None] = _master_set,
                 log_warn: Callable[[str], None] = rospy.logwarn, retry_s: float = MIRROR_RETRY_S) -> None:
        self._set = set_param
        self._log = KindLimiter(log_warn, 1, LOG_WINDOW_S)
        self._retry_s = float(retry_s)
        self._cond = threading.Condition(threading.Lock())
        self._pending: "OrderedDict[str, Tuple[int, object]]" = OrderedDict()  # key -> (sequence number, value)
        self._in_flight: Optional[int] = None  # sequence number of the value being sent
        self._seq = 0
        self._closed = False
        self.failures = 0  # master calls that raised
        self.sent = 0  # master calls that succeeded
        self._thread = threading.Thread(target=self._run, name="param_mirror", daemon=True)
        self._thread.start()

    def put(self, key: str, value) -> None:
        """Queue ``key`` = ``value`` (never blocks on the master; safe under any lock)."""
        with self._cond:
            if self._closed:
                return
            if isinstance(value, dict):  # the subtree's snapshot is newer than anything pending below it
                for k in [k for k in self._pending if k.startswith(key + "/")]:
                    del self._pending[k]
            self._seq += 1
            self._pending.pop(key, None)
            self._pending[key] = (self._seq, value)
            self._cond.notify_all()

    def flush(self, timeout_s: float) -> bool:
        """Wait (at most ``timeout_s``) until everything put so far is on the server; True if it is. Call without
        the simulator's lock."""
        with self._cond:
            target = self._seq
            self._cond.wait_for(lambda: self._closed or self._oldest() > target, timeout_s)
            return self._oldest() > target

    def pending(self) -> int:
        """Keys waiting to go out (the one being sent included)."""
        with self._cond:
            return len(self._pending) + (self._in_flight is not None)

    def close(self, timeout_s: float = 1.0) -> None:
        """Send what is pending (for at most ``timeout_s``), then stop the thread; later puts are dropped."""
        self.flush(timeout_s)
        with self._cond:
            self._closed = True
            self._cond.notify_all()
        self._thread.join(timeout=timeout_s + 1.0)

    def _oldest(self) -> float:
        """Sequence number of the oldest value not yet on the server (inf if none; call under _cond)."""
        first = next(iter(self._pending.values()))[0] if self._pending else float("inf")
        return min(first, self._in_flight if self._in_flight is not None else float("inf"))

    def _run(self) -> None:
        while True:
            with self._cond:
                self._cond.wait_for(lambda: self._pending or self._closed)
                if self._closed:
                    return
                key, (seq, value) = self._pending.popitem(last=False)
                self._in_flight = seq
            ok = self._send(key, value)
            with self._cond:
                self._in_flight = None
                if not ok and key not in self._pending and not self._closed:  # not superseded: again, first
                    self._pending[key] = (seq, value)
                    self._pending.move_to_end(key, last=False)
                self._cond.notify_all()
                if not ok:
                    self._cond.wait_for(lambda: self._closed, self._retry_s)

    def _send(self, key: str, value) -> bool:
        try:
            self._set(key, value)
        except Exception as exc:  # the master went away or refused: retried until a newer value replaces it
            self.failures += 1
            self._log.log("set_param", f"uav_sim_bridge: could not mirror {key} to the parameter server "
                                       f"({self.failures} failures so far, retrying): {exc!r}")
            return False
        self.sent += 1
        return True


class MavrosParamPlugin:
    """The four services and the param_value topic on one parameter store.

    :param store: the FCU's parameters.
    :param lock: the lock that guards the simulator.
    :param ns: mavros namespace, e.g. ``/mavros``.
    :param log_result: (what, ok, reason) logger of the node (rate-limited per kind here).
    :param defer: wraps each service handler (the node's pipelined lockstep runs them at its gate).
    :param mirror: where values go to the parameter server (a new :class:`ParamMirror` by default).
    """

    def __init__(self, store: ParamStore, lock, ns: str, log_result: Callable[[str, bool, str], None],
                 defer: Callable[[Callable], Callable] = lambda handler: handler,
                 mirror: Optional[ParamMirror] = None) -> None:
        self.store = store
        self.lock = lock
        self.ns = ns.rstrip("/")
        self._log = log_result
        self._limiters: Dict[Tuple[str, bool], KindLimiter] = {}
        self._limiters_lock = threading.Lock()
        self.mirror = mirror or ParamMirror()
        self.pub_value = rospy.Publisher(f"{self.ns}/param/param_value", Param, queue_size=2000)
        self._push_at_gate = defer(self._apply_push)
        self.services = [
            rospy.Service(f"{self.ns}/param/get", ParamGet, defer(self._srv_get)),
            rospy.Service(f"{self.ns}/param/set", ParamSet, self._mirrored(defer(self._srv_set))),
            rospy.Service(f"{self.ns}/param/pull", ParamPull, self._mirrored(defer(self._srv_pull))),
            rospy.Service(f"{self.ns}/param/push", ParamPush, self._srv_push),
        ]
        store.add_listener(self._on_change)

    def close(self) -> None:
        self.store.remove_listener(self._on_change)
        self.mirror.close()

    def _mirrored(self, handler: Callable) -> Callable:
        """handler, then (off the lock, in the service's thread) a bounded wait for its values on the server."""
        def answer_when_mirrored(req):
            response = handler(req)
            self.mirror.flush(MIRROR_WAIT_S)
            return response
        return answer_when_mirrored

    def _log_limited(self, what: str, ok: bool, reason: str) -> None:
        """log_result(what, ok, reason), at most LOG_BURST lines per (what, ok) per LOG_WINDOW_S."""
        with self._limiters_lock:
            limiter = self._limiters.get((what, ok))
            if limiter is None:
                limiter = self._limiters[(what, ok)] = KindLimiter(partial(self._log, what, ok), LOG_BURST,
                                                                   LOG_WINDOW_S)
        limiter.log(what, reason)

    def _message(self, name: str) -> Param:
        return Param(header=Header(stamp=rospy.Time.now()), param_id=name, value=param_value(self.store, name),
                     param_index=self.store.index(name), param_count=self.store.count())

    def _on_change(self, name: str, value) -> None:
        """A value changed: mavros republishes it and updates its ROS parameter (queued for the mirror thread)."""
        with self.lock:
            msg = self._message(name)
            self.mirror.put(f"{self.ns}/param/{name}", value)  # under the lock: in the order the values changed
        self.pub_value.publish(msg)

    def _queue_pull(self) -> int:
        """Every value queued for the server in one call and published on param_value; returns how many."""
        with self.lock:
            values: Dict[str, object] = {n: self.store.get(n) for n in self.store.names()}
            msgs = [self._message(n) for n in self.store.names()]
            self.mirror.put(f"{self.ns}/param", values)
        for msg in msgs:
            self.pub_value.publish(msg)
        return len(values)

    def pull(self) -> int:
        """All values onto the parameter server and onto param_value; returns how many. Call without the lock: it
        waits (at most MIRROR_WAIT_S) until the server has them."""
        count = self._queue_pull()
        self.mirror.flush(MIRROR_WAIT_S)
        return count

    def _srv_get(self, req) -> ParamGetResponse:
        with self.lock:
            if not self.store.has(req.param_id):
                self._log_limited("param/get", False, f"unknown parameter {req.param_id!r}")
                return ParamGetResponse(success=False)
            return ParamGetResponse(success=True, value=param_value(self.store, req.param_id))

    def _srv_set(self, req) -> ParamSetResponse:
        name = req.param_id
        with self.lock:
            if not self.store.has(name):
                response, ok, reason = ParamSetResponse(success=False), False, f"unknown parameter {name!r}"
            else:
                if req.value.integer != 0:
                    value = req.value.integer
                elif req.value.real != 0.0:
                    value = req.value.real
                else:
                    value = 0 if self.store.spec(name).is_int else 0.0
                ok, reason = self.store.set(name, value)
                response = ParamSetResponse(success=ok, value=param_value(self.store, name))
        self._log_limited("param/set", ok, reason)
        return response

    def _srv_pull(self, req) -> ParamPullResponse:
        count = self._queue_pull()
        self._log_limited("param/pull", True, f"{count} parameters on {self.ns}/param")
        return ParamPullResponse(success=True, param_received=count)

    def _srv_push(self, req) -> ParamPushResponse:
        """Read the server here, in the service's thread (a master call, so never under the lock), then set."""
        try:
            values = rospy.get_param(f"{self.ns}/param", {})
        except KeyError:
            values = {}
        sent = self._push_at_gate(values if isinstance(values, dict) else {})
        self.mirror.flush(MIRROR_WAIT_S)
        return ParamPushResponse(success=True, param_transfered=sent)

    def _apply_push(self, values: Dict[str, object]) -> int:
        """Set every known name of ``values``; returns how many the FCU has now (as mavros counts them)."""
        sent = 0
        for name, value in values.items():
            with self.lock:
                if not self.store.has(name):
                    ok, reason = False, f"unknown parameter {name!r} skipped"
                elif value == self.store.get(name):
                    sent += 1  # mavros sends it anyway; the FCU accepts the value it has
                    continue
                else:
                    ok, reason = self.store.set(name, value)
            self._log_limited("param/push", ok, reason)
            sent += int(ok)
        return sent
