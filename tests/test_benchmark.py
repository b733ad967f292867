"""`make benchmark` works on a clean clone: its smoke mode runs every part once, briefly, and writes the report.

The figures of a smoke run are not results (a 2 s bridge run, one mission); the test checks that each part ran and
wrote a plausible value, never a speed.
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.e2e  # agri-uav bench all --smoke flies missions and starts the bridge


ROOT = Path(__file__).resolve().parents[1]


def test_benchmark_smoke_writes_every_figure(tmp_path: Path) -> None:
    out = tmp_path / "benchmark.json"
    proc = subprocess.run([str(Path(sys.executable).parent / "agri-uav"), "bench", "all", "--smoke", "--out", str(out)],
                          cwd=tmp_path, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-3000:]
    doc = json.loads(out.read_text())
    assert doc["smoke"] is True
    for key in ("sim_rtf_bridge", "sim_rtf_bridge_cpu_bound", "unet_ms_per_frame", "allocation_us_per_update",
                "flight_controller_us_per_update", "fast_env_episodes_per_s", "sim_rtf_mission",
                "sim_rtf_mission_pipelined", "pipeline_speedup"):
        assert doc[key], (key, doc.get(key))
    cpu = doc["sim_rtf_bridge_detail"]["cpu_ms_per_sim_s"]
    # the simulator node and its render child both worked, and the subscriber (this benchmark) was counted
    for name in ("uav_sim_bridge", "uav_sim_bridge child", "sim_rtf (subscriber)"):
        assert cpu.get(name, 0) > 0, (name, cpu)
    for missions, pipelined in (("missions", False), ("missions_pipelined", True)):
        (case,) = doc[missions]
        assert case["missions"] == 1 and case["seed_range"] == "evaluation" and case["success_rate"] == 1.0, case
        report = json.loads((tmp_path / f"benchmark_{missions}.json").read_text())
        assert report["lockstep_pipeline"] is pipelined, report
