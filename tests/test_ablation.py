"""`make ablation` (agri_uav/ablation.py): its configurations and figures, without flying (the missions are
tests/test_mission.py's and tests/test_faults.py's business)."""
from __future__ import annotations

import pytest

from drone_ml_main import thesis_mode

from agri_uav import ablation




def test_configurations_are_thesis_default_and_the_default_minus_each_switch() -> None:
    configs = dict(ablation.configurations())
    assert configs["thesis"] == ["--thesis-mode"] and configs["default"] == []
    assert len(configs) == 2 + len(thesis_mode.SWITCHES)
    for switch in thesis_mode.SWITCHES:
        argv = configs[f"default-{switch.name}"]
        parsed = ablation.mission_tool.parse(argv)
        assert parsed.switch_values == {switch.name: switch.thesis}, (switch.name, parsed.switch_values)


def test_rewards_on_both_clocks_and_zero_for_a_failed_run() -> None:
    ok = {"success": True, "mission_time_s": 40.0, "mission_time_thesis_clock_s": 70.0}
    assert ablation.terminal_reward(ok, "mission_time_s") == pytest.approx(250.0 - 0.03 * 1600.0)
    assert ablation.terminal_reward(ok, "mission_time_thesis_clock_s") == pytest.approx(250.0 - 0.03 * 4900.0)
    assert ablation.terminal_reward({"success": False, "mission_time_s": 40.0}, "mission_time_s") == 0.0
    r = ablation.row("default", "scattered", 0.0, [ok, {"success": False, "seed": 10001, "targets_reached": 3}])
    assert r["mean_reward"] == pytest.approx((250.0 - 48.0) / 2) and r["success_rate"] == 0.5
    assert r["mean_mission_time_s"] == 40.0 and r["missions"] == 2


def test_bad_switches_and_workers_stop_before_anything_starts(capsys: pytest.CaptureFixture) -> None:
    with pytest.raises(SystemExit):
        ablation.mission_tool.parse(["--switches", "row_max_gaps=lots"])
    with pytest.raises(SystemExit):
        ablation.mission_tool.parse(["--switches", "wings=2"])
    with pytest.raises(SystemExit):
        ablation.parse(["--workers", "-1"])
    err = capsys.readouterr().err
    assert "SWITCHES" in err and "WORKERS must be a positive integer" in err
