"""Thesis parameter tables 2.3, 4.1, 5.2, 5.4, 5.5 in config/Iris_param.yaml and the params helpers."""
import math

import pytest

from drone_ml_main import params


THESIS_VALUES = {
    # table 2.1
    "frontal_camera_rpy": [0.0, 55.0, 0.0], "frontal_camera_xyz": [0.1, 0.0, 0.0], "frontal_camera_rate": 10.0,
    "frontal_camera_size": [112, 168], "frontal_camera_hfov": 90.0, "downward_camera_rpy": [0.0, 90.0, 0.0],
    "downward_camera_xyz": [0.0, 0.0, -0.04], "downward_camera_rate": 3.0, "downward_camera_size": [10, 10],
    "downward_camera_hfov": 97.0,
    # table 3.1
    "unet_buffer_size": 10, "unet_epochs": 30, "unet_batch_size": 5, "unet_optimizer": "adam",
    "unet_loss": "binary_crossentropy", "unet_from_logits": False,
    # table 2.3
    "linvel_const": 0.7, "angvel_const": 30, "linvel_const_s": 3, "angvel_const_s": 90, "pos_toll": 0.07,
    "vel_toll": 0.04, "publishkey_rate": 20,
    # table 4.1
    "buff_toll": 1.7, "targ_LOC_toll": 2, "buffer_matrix_length": 15,
    # table 5.2
    "cct": 7, "yaw_lim": 15, "camera_x_targ": 1.6, "pos_toll_outer": 0.07, "vel_toll_outer": 0.07,
    "h_avg_des": 3.5, "p_alt": 3, "d_alt": 0.7, "p_tx": 2.2, "p_ty_far": 35, "p_ty_near": 0.5,
    "actuatecomm_rate": 10,
    # table 5.4
    "cubes_toll": 2.5, "start_point": [0, 0, 2.5], "start_yaw": 0, "pos_toll_RL": 1, "yaw_rate_search": 10,
    "time_limit": 100, "max_roll": 90, "max_pitch": 90, "x_max": 22, "x_min": -2, "y_max": 15, "y_min": -10,
    "z_max": 10, "z_min": -5, "x_min_lim": 5, "x_max_lim": 3, "y_max_lim": 3, "y_min_lim": 3,
    "reward_target_reached": 0, "reward_out_of_bounds": 0, "reward_upside_down": 0,
    "reward_action_out_of_bounds": -10,
    # table 5.5
    "n_actions": 5, "nepisodes": 600, "nsteps": 30, "nep_eval": 100, "nst_eval": 10, "agent": "dqn",
    "memory": 66, "batch_size": 64,
    # workspace additions
    "position_noise_sigma": 0.0, "noise_seed": 0, "service_timeout": 5.0,
}


@pytest.fixture(scope="module")
def table():
    return params.load_params()


@pytest.mark.parametrize("name,value", sorted(THESIS_VALUES.items()))
def test_thesis_value(table, name, value):
    assert name in table
    assert table[name] == value
    assert params.get_param(name) == value


def test_no_unexpected_keys(table):
    assert set(table) == set(THESIS_VALUES) | {"reward_all_target_reached"}


def test_reward_all_target_reached_formula():
    # 250 - 3/100 * time^2
    assert params.all_targets_reward(0.0) == pytest.approx(250.0)
    assert params.all_targets_reward(50.0) == pytest.approx(250.0 - 0.03 * 2500.0)
    assert params.all_targets_reward(100.0) == pytest.approx(-50.0)


def test_default_path_is_package_config():
    assert params.DEFAULT_PARAM_PATH.name == "Iris_param.yaml"
    assert params.DEFAULT_PARAM_PATH.parent.name == "config"
    assert params.DEFAULT_PARAM_PATH.is_file()


def test_load_params_returns_independent_copies():
    a = params.load_params()
    a["start_point"].append(99)
    a["cct"] = -1
    assert params.load_params()["start_point"] == [0, 0, 2.5]
    assert params.get_param("cct") == 7


def test_load_params_other_file(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("cct: 9.5\n")
    assert params.load_params(f) == {"cct": 9.5}
    assert params.get_float("cct", params.load_params(f)) == 9.5


def test_load_params_rejects_non_mapping(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("- 1\n- 2\n")
    with pytest.raises(ValueError, match="mapping"):
        params.load_params(f)


def test_unknown_name_is_a_clear_key_error():
    with pytest.raises(KeyError, match="unknown drone_ml_main parameter 'no_such_param'"):
        params.get_param("no_such_param")


def test_thesis_spellings_are_aliases():
    assert params.get_param("sngvel_const_s") == 90
    assert params.get_param("reward_action_out_of_bonds") == -10
    assert params.get_param("buffer_matrix_lenght") == 15


def test_typed_accessors():
    assert params.get_float("publishkey_rate") == 20.0
    assert isinstance(params.get_float("cct"), float)
    assert params.get_int("buffer_matrix_length") == 15
    assert params.get_str("agent") == "dqn"
    assert params.get_vec3("start_point") == (0.0, 0.0, 2.5)
    with pytest.raises(TypeError, match="agent"):
        params.get_float("agent")
    with pytest.raises(TypeError):
        params.get_int("buff_toll")
    with pytest.raises(TypeError):
        params.get_str("cct")
    with pytest.raises(ValueError, match="3 numbers"):
        params.get_vec3("cct")


def test_unit_helpers():
    assert params.deg_to_rad(180.0) == pytest.approx(math.pi)
    assert params.rad_to_deg(math.pi / 2) == pytest.approx(90.0)
    assert params.get_rad("angvel_const") == pytest.approx(math.radians(30))
    assert params.get_rad("angvel_const_s") == pytest.approx(math.pi / 2)
    assert params.get_rad("yaw_lim") == pytest.approx(math.radians(15))
    assert params.get_rad("yaw_rate_search") == pytest.approx(math.radians(10))
    assert params.get_rad("max_roll") == pytest.approx(math.pi / 2)
    assert params.get_rad("start_yaw") == 0.0
    with pytest.raises(ValueError, match="not given in deg"):
        params.get_rad("cct")


def test_an_unreachable_parameter_server_gives_the_yaml_value_warns_once_and_counts(monkeypatch) -> None:
    import rospy

    def down(key):
        raise OSError("connection refused")

    warnings = []
    monkeypatch.setattr(rospy.core, "is_initialized", lambda: True)
    monkeypatch.setattr(rospy, "has_param", down)
    monkeypatch.setattr(rospy, "logwarn", lambda *args: warnings.append(args))
    monkeypatch.setattr(params, "_UNREACHABLE", {})
    assert params.get_float("cct") == 7.0 and params.get_float("cct") == 7.0 and params.get_float("p_tx") == 2.2
    assert len(warnings) == 1 and "unreachable" in warnings[0][0]
    assert params.unreachable_reads() == {"cct": 2, "p_tx": 1} and params.unreachable_read_count() == 3


@pytest.fixture
def server(param_server):
    """A parameter server of the node /m1/node behind rospy's calls (conftest.py): (values, warnings)."""
    return param_server("/m1/")


def test_the_private_name_wins_then_the_missions_then_the_yaml(server) -> None:
    values, warnings = server
    assert params.mission_name("cct") == f"{params.MISSION_NS}/cct" == "mission/cct"
    values.update({"~cct": 9.0, "mission/cct": 8.0, "cct": 6.0})
    assert params.get_float("cct") == 9.0
    del values["~cct"]
    assert params.get_float("cct") == 8.0
    values.pop("mission/cct"), values.pop("cct")
    assert params.get_float("cct") == 7.0  # the yaml's
    assert warnings == []  # the old place was never the answer


def test_the_old_root_name_is_read_with_one_deprecation_warning_per_name(server) -> None:
    values, warnings = server
    values.update({"cct": 6.0, "p_tx": 1.0})
    assert params.get_float("cct") == 6.0 and params.get_float("cct") == 6.0 and params.get_float("p_tx") == 1.0
    assert len(warnings) == 2, warnings
    assert "/m1/cct is deprecated" in warnings[0] and "set /m1/mission/cct instead" in warnings[0]
    assert "/m1/mission/p_tx" in warnings[1]
    values["mission/cct"] = 8.0
    assert params.get_float("cct") == 8.0 and len(warnings) == 2  # the new name wins over the old


def test_mission_wide_values_outside_the_catalogue_are_read_in_the_same_order(server) -> None:
    values, warnings = server
    assert params.mission_param("RL_scenario_seed") is None and params.mission_param("switches", {}) == {}
    values["RL_scenario_seed"] = 11
    assert params.mission_param("RL_scenario_seed") == 11 and "/m1/mission/RL_scenario_seed" in warnings[0]
    values["mission/RL_scenario_seed"] = 12
    assert params.mission_param("RL_scenario_seed") == 12
    values["~RL_scenario_seed"] = 13
    assert params.mission_param("RL_scenario_seed") == 13 and len(warnings) == 1


def test_mission_param_without_rospy_initialised_is_the_default(monkeypatch) -> None:
    import rospy

    monkeypatch.setattr(rospy.core, "is_initialized", lambda: False)
    assert params.mission_param("thesis_mode", False) is False
