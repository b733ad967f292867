"""Several vehicles in one world (sim_core's share_world_with; PX4's multi-vehicle SITL). No ROS."""
from __future__ import annotations

from typing import Iterator, List

import pytest

from uav_sim_bridge.fcu.setpoints import Setpoint
from uav_sim_bridge.sim_core import ModelPose, SimConfig, Simulator
from uav_sim_bridge.ros.config import instance_port


def _config(i: int, y: float = 0.0) -> SimConfig:
    return SimConfig(seed=10000, cameras=(), model_name=f"iris_{i}", instance=i, spawn=(0.0, y, 0.0, 0.0, 0.0, 0.0))


@pytest.fixture
def fleet() -> Iterator[List[Simulator]]:
    first = Simulator(_config(0))
    second = Simulator(_config(1, 3.0), share_world_with=first)
    yield [first, second]
    second.close()
    first.close()


def _stream(fleet: List[Simulator], heights: List[float], seconds: float) -> None:
    """Step the world, each vehicle's offboard client sending its setpoint at 10 Hz (sim time)."""
    for k in range(int(round(seconds * 240))):
        if k % 24 == 0:
            for sim, z in zip(fleet, heights):
                sim.fc.set_setpoint(Setpoint(position=(0.0, 0.0, z)), sim.time)
        fleet[0].step()


def _take_off(fleet: List[Simulator], heights: List[float]) -> None:
    _stream(fleet, heights, 1.0)
    for sim in fleet:
        for ok, reason in (sim.fc.set_mode("OFFBOARD", sim.time), sim.fc.arm(sim.time)):
            assert ok, reason


def test_vehicles_share_the_world_and_its_models(fleet: List[Simulator]) -> None:
    first, second = fleet
    assert first.world is second.world and first.client == second.client
    assert first.model_names()[:2] == ["iris_0", "iris_1"] == second.model_names()[:2]
    assert second.get_model("iris_1").position[1] == pytest.approx(3.0, abs=0.01)
    # either vehicle's view moves any model of the world, the other vehicle included
    first.set_model("iris_1", ModelPose((2.0, 5.0, 4.0), (0.0, 0.0, 0.0, 1.0)))
    assert second.true_state().position == pytest.approx((2.0, 5.0, 4.0))


def test_one_step_advances_every_vehicle_each_on_its_own_fcu(fleet: List[Simulator]) -> None:
    first, second = fleet
    _take_off(fleet, [2.0, 4.0])
    _stream(fleet, [2.0, 4.0], 8.0)
    assert first.time == second.time == pytest.approx(9.0)
    assert first.estimated_state().position[2] == pytest.approx(2.0, abs=0.1)
    assert second.estimated_state().position[2] == pytest.approx(4.0, abs=0.1)
    assert second.true_state().position[1] == pytest.approx(3.0, abs=0.1)  # its local origin is below its spawn


def test_reset_world_puts_every_vehicle_back_at_its_spawn(fleet: List[Simulator]) -> None:
    first, second = fleet
    second.set_model("iris_0", ModelPose((5.0, 5.0, 3.0), (0.0, 0.0, 0.0, 1.0)))
    second.reset_world()
    assert first.true_state().position[:2] == pytest.approx((0.0, 0.0), abs=0.01)
    assert second.true_state().position[:2] == pytest.approx((0.0, 3.0), abs=0.01)
    assert first.scenario_draws == second.scenario_draws == 1


def test_joining_a_world_is_checked(fleet: List[Simulator]) -> None:
    first, second = fleet
    with pytest.raises(ValueError, match="taken"):
        Simulator(_config(1), share_world_with=first)
    with pytest.raises(ValueError, match="made the world"):
        Simulator(_config(2), share_world_with=second)
    first.step()
    with pytest.raises(ValueError, match="before its first step"):
        Simulator(_config(3), share_world_with=first)


def test_gps_noise_differs_per_vehicle() -> None:
    noisy = [SimConfig(seed=10000, cameras=(), gps_noise_sigma=1.0, model_name=f"iris_{i}", instance=i)
             for i in range(2)]
    first = Simulator(noisy[0])
    second = Simulator(noisy[1], share_world_with=first)
    try:
        for _ in range(240):
            first.step()
        assert first._gps_offset != second._gps_offset
    finally:
        second.close()
        first.close()


def test_instance_ports_follow_px4_sitl() -> None:
    assert [instance_port(14580, i) for i in range(3)] == [14580, 14581, 14582]
    assert instance_port(0, 2) == 0  # any free port stays any free port
    assert instance_port(-1, 2) == -1  # a link left out stays out
