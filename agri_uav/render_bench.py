#!/usr/bin/env python3
"""Camera render cost of the default world on this machine (pybullet DIRECT, TinyRenderer, one core).

Renders frames from poses along a flight line from the spawn point across the target area and prints ms/frame
(mean, p95) for:
- frontal: the default world (its shadows are baked into the terrain and draped under the targets);
- frontal_no_world_shadows: the same world built with WorldConfig(shadows=False);
- frontal_renderer_shadow_pass: the default world with the TinyRenderer's own shadow pass on (render(shadows=True));
- downward: the default world;
- frontal_quarter_pixels, frontal_one_pixel: the default world through the frontal camera at half its width and
  height (84 x 56, the same field of view) and at 1 x 1 pixel (the same horizontal one): what the cost owes to
  pixels, not to the scene.
The variants are measured interleaved, pose by pose, so drifting machine load hits them alike.
The last stdout line is a JSON dict of the figures. One example frontal image is written as PNG.

Usage: agri-uav bench render [--frames N] [--seed S] [--example /tmp/frontal_example.png]
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from typing import Dict, List, Optional, Sequence, Tuple

import cv2
import numpy as np
import pybullet as p


from uav_common.frames import Quat, Vec3, quat_from_euler
from uav_sim_bridge import cameras, world


def flight_line(count: int) -> List[Tuple[Vec3, Quat]]:
    """Poses (map, m / quaternion) from the spawn point at 2.5 m to (18, 10), heading along the line, with the few
    degrees of roll and pitch a flying quadrotor has, and a slow yaw sweep so trees come into view."""
    start, end = np.array([0.0, 0.0]), np.array([18.0, 10.0])
    heading = math.atan2(end[1] - start[1], end[0] - start[0])
    poses = []
    for k in range(count):
        s = k / max(1, count - 1)
        x, y = start + s * (end - start)
        altitude = 2.5 + 0.5 * math.sin(2.0 * math.pi * s)
        roll = math.radians(4.0) * math.sin(6.0 * math.pi * s)
        pitch = math.radians(6.0) * math.cos(4.0 * math.pi * s)
        yaw = heading + math.radians(60.0) * math.sin(2.0 * math.pi * s)
        poses.append(((float(x), float(y), altitude), quat_from_euler(roll, pitch, yaw)))
    return poses


def stats(samples_s: Sequence[float]) -> Dict[str, float]:
    ms = np.asarray(samples_s) * 1e3
    return {"mean_ms": round(float(ms.mean()), 3), "p95_ms": round(float(np.percentile(ms, 95)), 3)}


def main(argv: Optional[List[str]] = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=120, help="poses along the flight line")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--example", default="/tmp/frontal_example.png", help="where to write one frontal image")
    defaults = world.WorldConfig()
    parser.add_argument("--cells", type=int, default=defaults.heightfield_cells, help="heightfield cells per side")
    parser.add_argument("--trees", type=int, default=defaults.num_trees)
    args = parser.parse_args(argv)

    clients = {}
    t0 = time.perf_counter()
    common = dict(seed=args.seed, heightfield_cells=args.cells, num_trees=args.trees)
    for name, cfg in (("default", world.WorldConfig(**common)),
                      ("no_world_shadows", world.WorldConfig(shadows=False, **common))):
        client = p.connect(p.DIRECT)
        clients[name] = (client, world.World(client, cfg))
    build_s = time.perf_counter() - t0
    default_client, default_world = clients["default"]
    light = default_world.light_direction

    samples: Dict[str, List[float]] = {"frontal": [], "frontal_no_world_shadows": [],
                                       "frontal_renderer_shadow_pass": [], "downward": [],
                                       "frontal_quarter_pixels": [], "frontal_one_pixel": []}
    quarter = dataclasses.replace(cameras.FRONTAL, width=cameras.FRONTAL.width // 2,
                                  height=cameras.FRONTAL.height // 2)
    one_pixel = dataclasses.replace(cameras.FRONTAL, width=1, height=1)
    poses = flight_line(args.frames)
    targets_and_trees = set(default_world.target_body_ids) | set(default_world.tree_body_ids)
    best_example = -1
    for k, (position, orientation) in enumerate(poses):
        runs = (("frontal", default_client, cameras.FRONTAL, False),
                ("frontal_no_world_shadows", clients["no_world_shadows"][0], cameras.FRONTAL, False),
                ("frontal_renderer_shadow_pass", default_client, cameras.FRONTAL, True),
                ("downward", default_client, cameras.DOWNWARD, False),
                ("frontal_quarter_pixels", default_client, quarter, False),
                ("frontal_one_pixel", default_client, one_pixel, False))
        for key, client, spec, renderer_shadows in runs:
            t = time.perf_counter()
            frame = cameras.render(client, spec, position, orientation, shadows=renderer_shadows,
                                   light_direction=light)
            samples[key].append(time.perf_counter() - t)
            if key == "frontal":  # keep the frame showing the most targets and trees as the example
                shown = int(np.isin(frame.segmentation, list(targets_and_trees)).sum())
                if shown > best_example:
                    best_example = shown
                    cv2.imwrite(args.example, frame.bgr)

    result: Dict[str, object] = {key: stats(values) for key, values in samples.items()}
    result.update({
        "frames": len(poses), "seed": args.seed, "world_build_s": round(build_s, 2),
        "heightfield_cells": args.cells, "trees": len(default_world.tree_body_ids),
        "frontal_size": [cameras.FRONTAL.width, cameras.FRONTAL.height], "example_png": args.example,
    })
    # Simulated seconds per wall second for one core doing only physics (240 Hz, ~10 us/step measured) and the
    # two cameras at their rates: an upper bound on the real-time factor the renderer allows.
    frontal_ms = result["frontal"]["mean_ms"]  # type: ignore[index]
    downward_ms = result["downward"]["mean_ms"]  # type: ignore[index]
    per_sim_second_ms = 10.0 * frontal_ms + 3.0 * downward_ms + 240 * 0.010
    result["render_bound_real_time_factor"] = round(1000.0 / per_sim_second_ms, 1)
    for key in samples:
        print(f"{key:30s} mean {result[key]['mean_ms']:6.2f} ms   p95 {result[key]['p95_ms']:6.2f} ms")  # type: ignore
    print(f"world build {build_s:.2f} s (two worlds, textures cached after the first run); "
          f"render-bound real-time factor {result['render_bound_real_time_factor']}x; example: {args.example}")
    for client, _ in clients.values():
        p.disconnect(client)
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
