"""Bounded ROS service calls shared by the mavros client (:mod:`drone_ml_main.control.commander`) and the simulator
client (:mod:`drone_ml_main.control.sim_services`): wait for the service, call it, check the answer, each step within
a timeout, and log why it failed instead of raising. Uses no topic or service of its own."""
from __future__ import annotations

import threading
from typing import Any, Callable, Optional, TypeVar

import rospy

T = TypeVar("T")


def call_with_timeout(fn: Callable[[], T], timeout: float) -> T:
    """fn() on a daemon thread; TimeoutError when it does not return within timeout s (rospy service calls
    have no timeout of their own and would block forever on a server that never answers)."""
    outcome: dict = {}
    done = threading.Event()

    def run() -> None:
        try:
            outcome["value"] = fn()
        except BaseException as exc:  # re-raised in the caller's thread below
            outcome["error"] = exc
        finally:
            done.set()

    threading.Thread(target=run, name="commander-service-call", daemon=True).start()
    if not done.wait(timeout):
        raise TimeoutError(f"no answer within {timeout:.1f} s")
    if "error" in outcome:
        raise outcome["error"]
    return outcome["value"]


def call_service(what: str, service: str, srv_type: type, request: Any, timeout: float,
                 ok_field: Optional[str] = None) -> bool:
    """Wait for ``service``, call it, check ``ok_field`` of the answer; log the reason of any failure.

    :param what: the action, for the log lines ("arm", "set mode OFFBOARD")
    :param service: the service's name (relative names resolve in the node's namespace)
    :param srv_type: its service class (mavros_msgs.srv.SetMode, ...)
    :param request: the request message
    :param timeout: s to wait for the service, then again for its answer
    :param ok_field: the answer's bool field that says it worked (None: any answer is success)
    :return: True when the service answered (with ``ok_field`` true)
    """
    try:
        rospy.wait_for_service(service, timeout=timeout)
    except rospy.ROSInterruptException:
        rospy.logwarn("%s: shutting down before service %s came up", what, service)
        return False
    except rospy.ROSException:
        rospy.logerr("%s failed: service %s not available after %.1f s", what, service, timeout)
        return False
    try:
        response = call_with_timeout(lambda: rospy.ServiceProxy(service, srv_type)(request), timeout)
    except TimeoutError as exc:
        rospy.logerr("%s failed: service %s gave %s", what, service, exc)
        return False
    except (rospy.ServiceException, rospy.ROSException, OSError, ValueError, TypeError) as exc:
        rospy.logerr("%s failed: call to %s raised %s: %s", what, service, type(exc).__name__, exc)
        return False
    if ok_field is not None and not getattr(response, ok_field, False):
        detail = getattr(response, "status_message", "")
        rospy.logerr("%s refused by %s: %s false%s", what, service, ok_field, f" ({detail})" if detail else "")
        return False
    rospy.loginfo("%s: ok", what)
    return True
