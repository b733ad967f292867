#!/usr/bin/env python3
"""Real-time factor of the bridge headless with rtf:=0 (as fast as possible) and both cameras subscribed.

Starts `mavros_posix_sitl_CUSTOM.launch rtf:=0` with its own master, subscribes to every camera topic (images
and point clouds, so both cameras render and publish), flies an offboard hover at 3 m and reads the achieved
real-time factor the node reports on /uav_sim_bridge/real_time_factor, plus an independent measure (sim
seconds of /clock per wall second) over the same window. Prints a table; the last line is JSON.

Over the same window it reads the CPU time of every process of the launch and of its own (which deserialises every
image and cloud, as any subscriber does) from /proc (``drone_ml_main.process_cpu``): ``cpu_ms_per_sim_s`` by
process, their total, and ``rtf_cpu_bound``, the real-time factor this machine's cores would allow for that much CPU
even if they were perfectly shared (cores x 1000 / total). It also lists the launch's sockets that listen beyond
loopback (``sockets_beyond_loopback``: none by default, docs/network.md).

Usage (with catkin_ws/devel/setup.bash sourced): agri-uav bench sim-rtf [--seconds 20] [--lockstep]
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import threading
import time
from typing import Dict, List, Optional, Sequence

from drone_ml_main import process_cpu
from drone_ml_main.launcher import RosLaunch, wait_for_master_topic


SUBSCRIBER = "sim_rtf (subscriber)"  # this process: its subscriptions deserialise every image and cloud


def _subscribe(counts: Dict[str, int], reported: List[float], clock: Dict[str, float], last_frame: dict) -> list:
    """The benchmark's subscriptions: frames counted per camera and kind, the reported real-time factor, /clock,
    and the newest frontal frame's stamp (which a lockstep answer carries)."""
    import rospy
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Image, PointCloud2
    from std_msgs.msg import Float64

    def count(_msg, key: str) -> None:
        counts[key] = counts.get(key, 0) + 1

    def frame_stamp(msg) -> None:
        last_frame["stamp"] = msg.header.stamp

    subs = [rospy.Subscriber(f"/{cam}/{kind}", cls, count, f"{cam}/{kind}", queue_size=5)
            for cam in ("depth_camera_frontal", "depth_camera_downward")
            for kind, cls in (("rgb/image_raw", Image), ("depth/points", PointCloud2))]
    subs.append(rospy.Subscriber("/uav_sim_bridge/real_time_factor", Float64, lambda m: reported.append(m.data)))
    subs.append(rospy.Subscriber("/clock", Clock, lambda m: clock.update(t=m.clock.to_sec())))
    subs.append(rospy.Subscriber("/depth_camera_frontal/rgb/image_raw", Image, frame_stamp, queue_size=5))
    return subs


def measure(seconds: float, lockstep: bool, seed: int, launch_prefix: str = "",
            extra_args: Sequence[str] = ()) -> Dict[str, float]:
    launch_args = ["uav_sim_bridge", "mavros_posix_sitl_CUSTOM.launch", "rtf:=0", f"seed:={seed}",
                   f"lockstep:={'true' if lockstep else 'false'}", "output:=log"] + list(extra_args)
    if launch_prefix:
        launch_args.append(f"launch_prefix:={launch_prefix}")
    with RosLaunch(launch_args) as launch:
        if not wait_for_master_topic(launch.env, "/mavros/state", 90.0):
            raise RuntimeError("the simulator did not start")
        os.environ["ROS_MASTER_URI"] = launch.env["ROS_MASTER_URI"]
        import rospy
        from mavros_msgs.msg import PositionTarget
        from mavros_msgs.srv import CommandBool, SetMode

        rospy.init_node("sim_rtf_benchmark", disable_signals=True)
        counts: Dict[str, int] = {}
        reported: List[float] = []
        clock = {"t": 0.0}
        last_frame = {"stamp": None}
        subs = _subscribe(counts, reported, clock, last_frame)
        pub = rospy.Publisher("/mavros/setpoint_raw/local", PositionTarget, queue_size=10)
        sp = PositionTarget(coordinate_frame=PositionTarget.FRAME_LOCAL_NED, type_mask=0b101111111000)
        sp.position.z = 3.0
        stop = threading.Event()

        def stream() -> None:
            # 20 Hz of wall clock is plenty at any rtf; in lockstep each answer carries the newest frame's stamp
            while not stop.is_set():
                sp.header.stamp = last_frame["stamp"] or rospy.Time(0)
                pub.publish(sp)
                time.sleep(0.005 if lockstep else 0.02)

        threading.Thread(target=stream, daemon=True).start()
        time.sleep(1.0)
        rospy.wait_for_service("/mavros/set_mode", 30)
        rospy.ServiceProxy("/mavros/set_mode", SetMode)(base_mode=0, custom_mode="OFFBOARD")
        rospy.ServiceProxy("/mavros/cmd/arming", CommandBool)(value=True)
        time.sleep(2.0)  # climb out, then measure
        root = launch.process.pid  # roslaunch: rosmaster, the nodes and their children descend from it
        cpu0, own0 = process_cpu.tree_cpu(root), process_cpu.own_cpu_s()
        w0, s0, c0 = time.monotonic(), clock["t"], dict(counts)
        n0 = len(reported)
        time.sleep(seconds)
        w1, s1 = time.monotonic(), clock["t"]
        cpu1, own1 = process_cpu.tree_cpu(root), process_cpu.own_cpu_s()
        beyond = launch.sockets_beyond_loopback()  # with every node up: docs/network.md
        stop.set()
        for s in subs:
            s.unregister()
        frames = {k: counts.get(k, 0) - c0.get(k, 0) for k in counts}
        rtf_clock = (s1 - s0) / (w1 - w0)
        window = reported[n0:]
        cpu0[SUBSCRIBER], cpu1[SUBSCRIBER] = own0, own1
        cpu_ms = process_cpu.ms_per_sim_s(cpu0, cpu1, s1 - s0)
        return {
            "rtf_clock": round(rtf_clock, 2),
            "rtf_reported_mean": round(sum(window) / len(window), 2) if window else float("nan"),
            "frontal_frames_per_sim_s": round(frames.get("depth_camera_frontal/rgb/image_raw", 0) / (s1 - s0), 2),
            "downward_frames_per_sim_s": round(frames.get("depth_camera_downward/rgb/image_raw", 0) / (s1 - s0), 2),
            "sim_seconds": round(s1 - s0, 1),
            "wall_seconds": round(w1 - w0, 1),
            "cpu_ms_per_sim_s": cpu_ms,
            "cpu_ms_per_sim_s_total": round(sum(cpu_ms.values()), 1),
            "rtf_cpu_bound": process_cpu.cpu_bound_rtf(cpu_ms.values(), os.cpu_count() or 1),
            "sockets_beyond_loopback": beyond,
        }


def main(argv: Optional[List[str]] = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seconds", type=float, default=20.0, help="wall seconds to measure")
    parser.add_argument("--lockstep", action="store_true", help="measure with lockstep on")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--profile", default="", help="write a cProfile of the bridge node to this file")
    parser.add_argument("launch_args", nargs="*", help="extra name:=value launch arguments for the bridge")
    args = parser.parse_args(argv)
    prefix = f"{sys.executable} -m cProfile -o {os.path.abspath(args.profile)}" if args.profile else ""
    result = measure(args.seconds, args.lockstep, args.seed, prefix, args.launch_args)
    result.update({"lockstep": args.lockstep, "cpus": os.cpu_count()})
    print(f"bridge headless, rtf:=0, both cameras subscribed{' , lockstep' if args.lockstep else ''}:")
    for k, v in result.items():
        if k not in ("cpu_ms_per_sim_s", "sockets_beyond_loopback"):
            print(f"  {k:28s} {v}")
    beyond = result["sockets_beyond_loopback"]
    print(f"sockets of the launch beyond loopback: {len(beyond)}{' (all on loopback)' if not beyond else ''}")
    for line in beyond:
        print(f"  {line}")
    print("CPU ms per simulated second, by process:")
    for name, ms in result["cpu_ms_per_sim_s"].items():
        print(f"  {name:28s} {ms}")
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
