#!/usr/bin/env python3
"""rostest: the control node's outputs can be plotted field by field. `rostopic echo -p` (the CSV rqt_plot and
PlotJuggler users reach for) of /actuate_RL_choice/debug and RL_episode_status, taken from a flying mission, has one
column per field, and the numeric fields parse as numbers."""
import csv
import io
import math
import subprocess
import unittest

import rospy
import rostest

from drone_ml_main import protocol


ECHO_TIMEOUT_S = 150.0  # wall s: the mission's start and its first status (reset_done) take well under this


def echo_csv(topic: str, n: int) -> list:
    """The rows of ``rostopic echo -p -n n topic`` as dicts keyed by its column names."""
    out = subprocess.run(["rostopic", "echo", "-p", "-n", str(n), topic], capture_output=True, text=True,
                         timeout=ECHO_TIMEOUT_S)
    assert out.returncode == 0, f"rostopic echo -p {topic} failed: {out.stderr[-2000:]}"
    return list(csv.DictReader(io.StringIO(out.stdout)))


class PlottableTopicsTest(unittest.TestCase):
    def test_debug_fields_are_numeric_columns(self):
        rows = echo_csv(protocol.DEBUG_TOPIC, 3)
        self.assertEqual(len(rows), 3, rows)
        for row in rows:
            numbers = {col: float(row[col]) for col in (
                "field.t", "field.h_avg", "field.vx_cmd", "field.vy_cmd", "field.yaw_rate_cmd", "field.vz_cmd",
                "field.uav.x", "field.uav.y", "field.uav.z", "field.yaw", "field.noise0", "field.targ_LOC9",
                "field.pixel_coord0", "field.pid_state2")}
            for col in ("field.t", "field.vz_cmd", "field.uav.z", "field.yaw", "field.targ_LOC9"):
                self.assertTrue(math.isfinite(numbers[col]), f"{col}: {row[col]!r}")
            self.assertGreaterEqual(int(row["field.target"]), -1)
            self.assertGreaterEqual(int(row["field.seen"]), 0)
            self.assertEqual(row["field.header.frame_id"], protocol.MAP_FRAME)
            # stamped with the frame's sim time, which t repeats in seconds
            self.assertAlmostEqual(int(row["field.header.stamp"]) * 1e-9, numbers["field.t"], places=3)
        self.assertLess(float(rows[0]["field.t"]), float(rows[-1]["field.t"]))

    def test_status_fields_are_columns(self):
        rows = echo_csv(protocol.STATUS_TOPIC, 1)  # latched: the latest status, the reset's or a later one
        self.assertEqual(len(rows), 1, rows)
        row = rows[0]
        self.assertIn(row["field.result"], protocol.RESULTS)
        self.assertIn(row["field.done_reason"], ("",) + protocol.DONE_REASONS)
        self.assertGreaterEqual(int(row["field.seq"]), 1)
        self.assertGreaterEqual(int(row["field.episode"]), 1)
        for col in ("field.action", "field.targets_reached", "field.target", "field.fallback_pose_wait",
                    "field.fallback_action_wait", "field.fallback_callback_error", "field.fallback_param_server"):
            int(row[col])
        for col in ("field.t", "field.t_episode", "field.state_cam0", "field.state_cam11"):
            self.assertTrue(math.isfinite(float(row[col])), f"{col}: {row[col]!r}")
        float(row["field.uav_xy0"])  # NaN unless the status is a reach


if __name__ == "__main__":
    rospy.init_node("plottable_topics_test")
    rostest.rosrun("drone_ml_main", "plottable_topics", PlottableTopicsTest)
