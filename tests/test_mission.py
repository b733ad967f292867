"""End-to-end missions (thesis 6.1): simulator + U-Net + allocation + guidance + nearest-first policy.

Each case is one headless `tools/mission.py` run with its own ROS master (lockstep, as fast as the CPU allows).
"""
from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("mission_tool", ROOT / "tools" / "mission.py")
mission_tool = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(mission_tool)


def run(tmp_path: Path, *argv: str) -> dict:
    out = tmp_path / "mission"
    args = mission_tool.parse(list(argv) + ["--out", str(out), "--no-plots", "--timeout", "900"])
    summary = mission_tool.run_mission(args)
    assert summary is not None, f"no summary; launch log tail:\n{(out / 'launch.log').read_text()[-3000:]}"
    assert (out / "mission.bag").exists()
    return summary


@pytest.mark.parametrize("scenario,seed", [("vineyard_row", 0), ("scattered", 1)])
def test_mission_reaches_all_five_once(tmp_path: Path, scenario: str, seed: int) -> None:
    s = run(tmp_path, "--scenario", scenario, "--seed", str(seed))
    shown = json.dumps({k: s[k] for k in ("success", "targets_reached", "revisits", "done_reason",
                                          "localization_error_m", "mission_time_s")})
    assert s["success"] and s["targets_reached"] == 5, shown
    assert s["revisits"] == 0, shown
    assert s["localization_error_m"]["mean"] <= 0.3, shown
    assert all(t["reach_error_m"] is not None and t["reach_error_m"] < 0.3 for t in s["per_target"]), s["per_target"]
    assert s["mission_time_s"] < 100.0, shown


def test_noisy_mission_succeeds_and_is_reproducible(tmp_path: Path) -> None:
    """Thesis 6.2.3: scattered targets with sigma = 0.7 m on the UAV position; the same run twice is the same run.

    Lockstep holds the simulator at every camera frame until the control node answers, the control node holds its
    answer after each status until the policy acts, and the noise is keyed by the pose stamp: nothing depends on
    the wall clock, so two runs must agree to the last digit (wall time and real-time factor aside).
    """
    runs = [run(tmp_path / name, "--scenario", "scattered", "--seed", "1", "--sigma", "0.7") for name in "ab"]
    for s in runs:
        shown = json.dumps({k: s[k] for k in ("success", "targets_reached", "revisits", "done_reason",
                                              "localization_error_m", "mission_time_s")})
        assert s["success"] and s["targets_reached"] == 5 and s["revisits"] == 0, shown
        assert all(t["reach_error_m"] < 0.3 for t in s["per_target"]), s["per_target"]
    wall_clock = ("wall_time_s", "wall_time_total_s", "real_time_factor")
    a, b = ({k: v for k, v in s.items() if k not in wall_clock} for s in runs)
    assert a == b, f"two runs of one seed differ:\n{json.dumps(a)}\n{json.dumps(b)}"


def test_bad_arguments_stop_before_anything_starts(capsys: pytest.CaptureFixture) -> None:
    for argv in (["--scenario", "moon"], ["--policy", "random"], ["--sigma", "-1"]):
        with pytest.raises(SystemExit) as exc:
            mission_tool.parse(argv)
        assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "unknown SCENARIO 'moon'" in err and "unknown POLICY 'random'" in err and "SIGMA must be >= 0" in err
