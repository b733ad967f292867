#!/usr/bin/env python3
"""Camera render cost of the default world on this machine (pybullet DIRECT, TinyRenderer, one core).

Renders frames from poses along a flight line from the spawn point across the target area and prints ms/frame
(mean, p95) for:
- frontal: the default world (its shadows are baked into the terrain and draped under the targets);
- frontal_no_world_shadows: the same world built with WorldConfig(shadows=False);
- frontal_renderer_shadow_pass: the default world with the TinyRenderer's own shadow pass on (render(shadows=True));
- downward: the default world;
- frontal_fast, downward_fast: the default world through World.render with the compiled renderer
  (uav_sim_bridge.fast_render: the same pictures as TinyRenderer, bit for bit), and fast_speedup, frontal over
  frontal_fast (interleaved with the TinyRenderer frames, each evicts the other's caches: a render process that draws
  only with one of them sees a larger ratio, see docs/fast_renderer.md);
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
import sys
import time
from typing import Dict, List, Optional, Sequence, Tuple

import cv2
import numpy as np
import pybullet as p


from uav_common.frames import Quat, Vec3
from uav_sim_bridge import cameras, fast_render, world


def flight_line(count: int) -> List[Tuple[Vec3, Quat]]:
    """Poses (map, m / quaternion) from the spawn point at 2.5 m to (18, 10), heading along the line, with the few
    degrees of roll and pitch a flying quadrotor has, and a slow yaw sweep so trees come into view (the renderer
    comparison, uav_sim_bridge.fast_render, flies the same line)."""
    return fast_render.flight_line(count)


def stats(samples_s: Sequence[float]) -> Dict[str, float]:
    ms = np.asarray(samples_s) * 1e3
    return {"mean_ms": round(float(ms.mean()), 3), "p95_ms": round(float(np.percentile(ms, 95)), 3)}


def _time_fast(scene: world.World, position: Vec3, orientation: Quat, samples: Dict[str, List[float]]) -> None:
    """One frontal and one downward frame through World.render with the compiled renderer, timed."""
    for key, spec in (("frontal_fast", cameras.FRONTAL), ("downward_fast", cameras.DOWNWARD)):
        t = time.perf_counter()
        scene.render(spec, position, orientation)
        samples[key].append(time.perf_counter() - t)


def _report_fast(result: Dict[str, object], fast_used: str) -> None:
    """Both renderers' frontal ms and their ratio (added to result as fast_speedup), or why fast was not timed."""
    if fast_used != "fast":
        print(f"fast renderer not measured: {fast_used}")
        return
    tiny_ms, fast_ms = (float(result[key]["mean_ms"]) for key in ("frontal", "frontal_fast"))  # type: ignore[index]
    result["fast_speedup"] = round(tiny_ms / fast_ms, 2)
    print(f"frontal: TinyRenderer {tiny_ms:.2f} ms, fast_render {fast_ms:.2f} ms (World.render), "
          f"ratio {result['fast_speedup']}x")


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
    fast_used = default_world.use_renderer("fast")  # World.render draws with it; cameras.render stays pybullet's
    if fast_used == "fast":
        samples.update({"frontal_fast": [], "downward_fast": []})
    quarter = dataclasses.replace(cameras.FRONTAL, width=cameras.FRONTAL.width // 2,
                                  height=cameras.FRONTAL.height // 2)
    one_pixel = dataclasses.replace(cameras.FRONTAL, width=1, height=1)
    poses = flight_line(args.frames)
    if fast_used == "fast":  # untimed: its first frame tiles the textures and sets up its buffers
        _time_fast(default_world, *poses[0], {"frontal_fast": [], "downward_fast": []})
    targets_and_trees = set(default_world.target_body_ids) | set(default_world.tree_body_ids)
    best_example = -1
    for k, (position, orientation) in enumerate(poses):
        runs = (("frontal", default_client, cameras.FRONTAL, False),
                ("frontal_no_world_shadows", clients["no_world_shadows"][0], cameras.FRONTAL, False),
                ("frontal_renderer_shadow_pass", default_client, cameras.FRONTAL, True),
                ("downward", default_client, cameras.DOWNWARD, False),
                ("frontal_quarter_pixels", default_client, quarter, False),
                ("frontal_one_pixel", default_client, one_pixel, False))
        if fast_used == "fast":
            _time_fast(default_world, position, orientation, samples)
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
    result["fast_renderer"] = fast_used
    for key in samples:
        print(f"{key:30s} mean {result[key]['mean_ms']:6.2f} ms   p95 {result[key]['p95_ms']:6.2f} ms")  # type: ignore
    print(f"world build {build_s:.2f} s (two worlds, textures cached after the first run); "
          f"render-bound real-time factor {result['render_bound_real_time_factor']}x; example: {args.example}")
    _report_fast(result, fast_used)
    for client, _ in clients.values():
        p.disconnect(client)
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
