"""The simulator node's parameters without ROS: NodeConfig.from_params's defaults, its refusals (the messages the
node ends with as a "bad configuration") and what the vehicle index changes in a world of several."""
from __future__ import annotations

import math

import pytest

from uav_sim_bridge.ros.config import NodeConfig, instance_port, params_getter
from uav_sim_bridge.sim_core import SimConfig


def config(index: int = 0, **params) -> NodeConfig:
    return NodeConfig.from_params(params_getter(params), index)


def test_the_defaults_are_one_px4_sitl_vehicle_in_the_root_namespace() -> None:
    cfg = config()
    assert (cfg.vehicles, cfg.index, cfg.instance, cfg.prefix, cfg.frame_prefix, cfg.mavros_ns) == (1, 0, 0, "", "",
                                                                                                  "mavros")
    assert (cfg.rtf, cfg.lockstep, cfg.lockstep_timeout, cfg.pipeline) == (1.0, False, 0.5, False)
    assert cfg.lockstep_cameras == {"depth_camera_frontal"}
    assert (cfg.telemetry_rate, cfg.clock_rate) == (50.0, 100.0)
    assert (cfg.cameras_on, cfg.render_process, cfg.start_paused, cfg.inert_launch_args) == (True, True, False, "")
    assert cfg.renderer == "fast"
    assert cfg.sim == SimConfig()  # the world and vehicle as the simulator's own defaults: iris, seed 0, PX4's home
    assert cfg.mavlink == dict(bind="127.0.0.1", gcs_port=18570, gcs_remote_port=14550, offboard_port=14580,
                               offboard_remote_port=14540, remote_host="127.0.0.1")
    link = cfg.mavlink_config(system_id=1)
    assert link.system_id == 1


def test_params_are_read_as_given() -> None:
    cfg = config(rtf=0, lockstep=True, lockstep_cameras=" depth_camera_frontal, depth_camera_downward ,",
                 lockstep_timeout=2, telemetry_rate=25, ns="/team/", mavros_ns="/fcu/", tf_prefix="/drone/",
                 seed=7, scenario="scattered", fcu_params={"COM_OF_LOSS_T": 1.0}, mavlink=False,
                 inert_launch_args="  vehicle:=iris  ", renderer=" pybullet")
    assert (cfg.rtf, cfg.lockstep, cfg.lockstep_timeout, cfg.telemetry_rate) == (0.0, True, 2.0, 25.0)
    assert cfg.lockstep_cameras == {"depth_camera_frontal", "depth_camera_downward"}
    assert (cfg.prefix, cfg.mavros_ns, cfg.frame_prefix) == ("team/", "fcu", "drone/")
    assert (cfg.sim.seed, cfg.sim.scenario, cfg.sim.fc_params) == (7, "scattered", {"COM_OF_LOSS_T": 1.0})
    assert cfg.mavlink is None and cfg.inert_launch_args == "vehicle:=iris"
    assert cfg.renderer == "pybullet"
    with pytest.raises(AssertionError, match="~mavlink is false"):
        cfg.mavlink_config(system_id=1)


@pytest.mark.parametrize("params, message", [
    ({"rtf": -1.0}, "~rtf must be >= 0 (0 = as fast as possible), got -1.0"),
    ({"rtf": "fast"}, "~rtf must be a number, got 'fast'"),
    ({"lockstep_timeout": 0.0}, "~lockstep_timeout must be finite and > 0, got 0.0"),
    ({"telemetry_rate": math.inf}, "~telemetry_rate must be finite and > 0, got inf"),
    ({"clock_rate": "x"}, "~clock_rate must be a number, got 'x'"),
    ({"vehicles": 0}, "~vehicles must be >= 1, got 0"),
    ({"instance": -1}, "~instance must be >= 0, got -1"),
    ({"model_name": "  "}, "~model_name must not be empty"),
    ({"renderer": "opengl"}, "~renderer must be one of pybullet, fast, got 'opengl'"),
])
def test_a_bad_value_is_refused_naming_the_param(params, message) -> None:
    with pytest.raises(ValueError) as err:
        config(**params)
    assert str(err.value) == message


def test_a_vehicle_of_several_gets_its_namespace_instance_spawn_and_model() -> None:
    """PX4's multi-vehicle SITL: vehicle i under uav<i>/, instance ~instance + i (ports and MAV_SYS_ID follow),
    ~spacing m further along y, model <model_name>_<i>; ~tf_prefix gives way to uav<i>."""
    params = dict(vehicles=3, instance=1, spacing=2.5, y=1.0, x=4.0, model_name="iris", tf_prefix="ignored",
                  ns="team", fcu_params={"COM_OF_LOSS_T": 1.0})
    cfg = config(2, **params)
    assert (cfg.index, cfg.instance, cfg.prefix, cfg.frame_prefix) == (2, 3, "team/uav2/", "team/uav2/")
    assert cfg.sim.spawn == (4.0, 1.0 + 2.5 * 2, 0.0, 0.0, 0.0, 0.0)
    assert (cfg.sim.model_name, cfg.sim.instance) == ("iris_2", 3)
    assert cfg.sim.fc_params == {"MAV_SYS_ID": 4, "COM_OF_LOSS_T": 1.0}  # PX4's rcS: instance + 1
    assert (cfg.mavlink["gcs_port"], cfg.mavlink["offboard_port"], cfg.mavlink["offboard_remote_port"]) == (
        18573, 14583, 14543)
    assert cfg.mavlink["gcs_remote_port"] == 14550  # the GCS listens on one port for every vehicle
    primary = config(0, **params)
    assert (primary.prefix, primary.instance, primary.sim.model_name) == ("team/uav0/", 1, "iris_0")
    assert primary.sim.spawn[1] == 1.0


def test_an_own_mav_sys_id_overrides_the_instance_s() -> None:
    assert config(1, vehicles=2, fcu_params={"MAV_SYS_ID": 9}).sim.fc_params == {"MAV_SYS_ID": 9}


def test_instance_ports_move_positive_ports_only() -> None:
    assert (instance_port(14540, 2), instance_port(0, 2), instance_port(-1, 2)) == (14542, 0, -1)
