"""PX4's parameter set: the generated catalogue, the simulator's defaults, PX4's types and ranges. No ROS."""
from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from uav_sim_bridge.fcu import params as px4_params
from uav_sim_bridge.fcu.params import HONOURED, ParamStore, catalogue, sim_speed_params, sitl_defaults

from agri_uav import gen_px4_params, gen_px4_sitl_defaults  # the generators of the two catalogues

ROOT = Path(__file__).resolve().parents[4]


def test_catalogue_is_a_multicopter_sitl_parameter_set() -> None:
    specs = {s.name: s for s in catalogue()}
    assert 1000 < len(specs) < 1500, len(specs)
    # names PX4 users set from offboard scripts, ground stations and SDKs
    for name in ("COM_RCL_EXCEPT", "NAV_RCL_ACT", "NAV_DLL_ACT", "COM_ARM_WO_GPS", "CBRK_SUPPLY_CHK", "EKF2_HGT_REF",
                 "GF_ACTION", "BAT1_N_CELLS", "MPC_XY_VEL_MAX", "MC_ROLLRATE_P", "RTL_RETURN_ALT", "MIS_TAKEOFF_ALT",
                 "SYS_AUTOSTART", "MAV_SYS_ID", "COM_OF_LOSS_T"):
        assert name in specs, name
    for prefix in ("FW_", "VT_", "RO_", "UUV_"):  # fixed wing, VTOL, rover, underwater: not this vehicle
        assert not any(n.startswith(prefix) for n in specs), prefix
    assert all(specs[n].honoured for n in HONOURED) and not specs["EKF2_HGT_REF"].honoured
    assert all(s.description for s in specs.values()), "every parameter has a description"


def test_data_file_names_its_generator_and_source() -> None:
    data = json.loads(px4_params._catalogue_path().read_text())
    about = data["about"]
    assert about["generator"] == "agri-uav px4-params (agri_uav/gen_px4_params.py)"
    assert "parameter_reference.md" in about["source"]
    assert about["count"] == len(data["params"]) == len(catalogue())


def test_defaults_types_and_sim_overrides() -> None:
    store = ParamStore()
    assert store.get("COM_OF_LOSS_T") == 1.0 and isinstance(store.get("COM_OF_LOSS_T"), float)
    assert store.get("NAV_DLL_ACT") == 0 and isinstance(store.get("NAV_DLL_ACT"), int)
    for name, (value, _source) in sitl_defaults().items():
        assert store.get(name) == value
    assert store.spec("MPC_XY_CRUISE").minimum == 3.0 and store.spec("MPC_XY_CRUISE").maximum == 20.0
    assert store.spec("MIS_TAKEOFF_ALT").maximum == math.inf  # PX4 gives no maximum
    names = store.names()
    assert names == sorted(names) and store.index(names[10]) == 10 and store.count() == len(names)


def test_set_follows_px4_types_and_ranges_and_tells_listeners() -> None:
    store = ParamStore({"COM_RCL_EXCEPT": 4})
    heard = []
    store.add_listener(lambda name, value: heard.append((name, value)))
    assert store.get("COM_RCL_EXCEPT") == 4
    assert store.set("NAV_DLL_ACT", 0)[0] and store.set("COM_ARM_WO_GPS", 1.0)[0]
    assert store.get("COM_ARM_WO_GPS") == 1 and isinstance(store.get("COM_ARM_WO_GPS"), int)
    assert store.set("MPC_XY_VEL_MAX", 8)[0] and store.get("MPC_XY_VEL_MAX") == 8.0
    assert heard == [("NAV_DLL_ACT", 0), ("COM_ARM_WO_GPS", 1), ("MPC_XY_VEL_MAX", 8.0)]
    refusals = {
        ("NO_SUCH_PARAM", 1): "unknown parameter",
        ("COM_RCL_EXCEPT", 99): "out of range [0, 7]",  # v1.16's commander_params.c, not the stale reference
        ("COM_RCL_EXCEPT", 2.5): "integer parameter",
        ("MPC_XY_VEL_MAX", float("nan")): "must be finite",
        ("MPC_XY_VEL_MAX", "fast"): "needs a number",
        ("COM_RCL_EXCEPT", 2 ** 40): "beyond INT32",  # the type's range before the catalogue's
        ("MPC_XY_VEL_MAX", 1e39): "beyond float32",
        ("MAV_TYPE", 1): "read-only",
    }
    for (name, value), why in refusals.items():
        ok, reason = store.set(name, value)
        assert not ok and why in reason, (name, value, reason)
    assert len(heard) == 3, "a refused value changes nothing and tells nobody"
    with pytest.raises(ValueError, match="unknown parameter"):
        ParamStore({"NOPE": 1})


def test_generator_parses_the_reference_format(tmp_path: Path) -> None:
    """The markdown PX4's `make parameters_metadata` writes: heading, text, optional values, one table row."""
    ref = tmp_path / "parameter_reference.md"
    ref.write_text("\n".join([
        "# Parameter Reference", "", "## Commander", "",
        "### COM_RCL_EXCEPT (`INT32`) {#COM_RCL_EXCEPT}", "", "Some text.", "", "**Bitmask:**", "", "- `0`: Mission",
        "", "Reboot | minValue | maxValue | increment | default | unit", "--- | --- | --- | --- | --- | ---",
        "&nbsp; | 0 | 31 |  | 0 |", "",
        "### COM_ARM_WO_GPS (`INT32`) {#COM_ARM_WO_GPS}", "", "Text.", "",
        "| Reboot | minValue | maxValue | increment | default | unit |", "| --- | --- | --- | --- | --- | --- |",
        "| &check; |  |  |  | Enabled (1) |  |", "",
        "## FW TECS", "", "### FW_T_CLMB_MAX (`FLOAT`) {#FW_T_CLMB_MAX}", "",
        "Reboot | minValue | maxValue | increment | default | unit", "--- | --- | --- | --- | --- | ---",
        "&nbsp; | 1.0 | 15.0 | 0.5 | 5.0 | m/s", ""]))
    out = tmp_path / "params.json"
    assert gen_px4_params.main([str(ref), "--out", str(out)]) == 0
    params = {p["name"]: p for p in json.loads(out.read_text())["params"]}
    # the fixed-wing group is left out; the source corrections are applied (COM_DLL_EXCEPT added)
    assert set(params) == {"COM_RCL_EXCEPT", "COM_ARM_WO_GPS", "COM_DLL_EXCEPT"}
    assert params["COM_RCL_EXCEPT"]["min"] == 0 and params["COM_RCL_EXCEPT"]["max"] == 7  # source over reference
    assert params["COM_ARM_WO_GPS"]["default"] == 1 and params["COM_ARM_WO_GPS"]["reboot"] is True
    # descriptions are ours and survive a re-run
    data = json.loads(out.read_text())
    data["params"][0]["description"] = "our words"
    out.write_text(json.dumps(data))
    gen_px4_params.main([str(ref), "--out", str(out)])
    assert json.loads(out.read_text())["params"][0]["description"] == "our words"


def test_sitl_defaults_are_what_a_fresh_gazebo_classic_iris_boots_with() -> None:
    """ROMFS/px4fmu_common/init.d-posix/rcS, init.d/rc.mc_defaults, airframes/10015_gazebo-classic_iris (v1.16.0):
    each value with the startup-file line that sets it."""
    sitl = sitl_defaults()
    expected = {"SYS_AUTOSTART": 10015, "COM_RC_IN_MODE": 1, "RTL_RETURN_ALT": 30.0, "RTL_DESCEND_ALT": 10.0,
                "NAV_ACC_RAD": 2.0, "MAV_TYPE": 2, "BAT1_N_CELLS": 4, "COM_CPU_MAX": -1.0, "EKF2_REQ_GPS_H": 0.5,
                "SDLOG_MODE": 1, "IMU_GYRO_RATEMAX": 800, "CA_ROTOR_COUNT": 4}
    for name, value in expected.items():
        assert sitl[name][0] == value, (name, sitl[name])
    assert sitl["COM_RC_IN_MODE"][1] == "ROMFS/px4fmu_common/init.d-posix/rcS:170"
    assert sitl["RTL_RETURN_ALT"][1] == "ROMFS/px4fmu_common/init.d/rc.mc_defaults:20"
    assert all(":" in source for _, source in sitl.values())
    for absent in ("CBRK_SUPPLY_CHK", "NAV_DLL_ACT", "COM_OF_LOSS_T"):  # v1.16's SITL files leave them alone
        assert absent not in sitl
    store = ParamStore()
    assert store.get("COM_RC_IN_MODE") == 1 and store.spec("COM_RC_IN_MODE").default == 1


def test_sitl_defaults_generator_follows_the_boot_order(tmp_path: Path) -> None:
    """A later line wins; `if param compare` blocks hold on a fresh boot; includes are followed; the speed-factor
    block and per-instance lines are left to the simulator; unchanged defaults are not listed."""
    romfs = tmp_path / "ROMFS" / "px4fmu_common"
    (romfs / "init.d-posix" / "airframes").mkdir(parents=True)
    (romfs / "init.d").mkdir()
    (romfs / "init.d-posix" / "rcS").write_text("\n".join([
        "param set MAV_SYS_ID $((px4_instance+1))", "if [ $AUTOCNF = yes ]", "then",
        "\tparam set SYS_AUTOSTART $SYS_AUTOSTART", "fi", "param set-default COM_RC_IN_MODE 1",
        "param set-default NAV_ACC_RAD 5", 'if [ -n "$PX4_SIM_SPEED_FACTOR" ]; then',
        "\tparam set COM_OF_LOSS_T 7", "fi"]) + "\n")
    (romfs / "init.d" / "rc.mc_defaults").write_text("\n".join([
        "if param compare IMU_GYRO_RATEMAX 400", "then", "\tparam set-default IMU_GYRO_RATEMAX 800", "fi",
        "if param compare IMU_GYRO_RATEMAX 123", "then", "\tparam set-default MC_AT_EN 1", "fi",
        "param set-default NAV_ACC_RAD 2", "param set-default MAV_TYPE 0"]) + "\n")
    (romfs / "init.d-posix" / "airframes" / "10015_gazebo-classic_iris").write_text(
        ". ${R}etc/init.d/rc.mc_defaults\nparam set-default -s CA_ROTOR_COUNT 4\n")
    for extra in ("px4-rc.simulator", "px4-rc.mavlinksim"):
        (romfs / "init.d-posix" / extra).write_text("param set-default IMU_INTEG_RATE 250\n")
    out = tmp_path / "sitl.json"
    assert gen_px4_sitl_defaults.main([str(tmp_path), "--out", str(out)]) == 0
    rows = {r["name"]: r for r in json.loads(out.read_text())["params"]}
    assert {n: r["value"] for n, r in rows.items()} == {
        "SYS_AUTOSTART": 10015, "COM_RC_IN_MODE": 1, "NAV_ACC_RAD": 2.0, "IMU_GYRO_RATEMAX": 800,
        "CA_ROTOR_COUNT": 4, "IMU_INTEG_RATE": 250}
    assert rows["NAV_ACC_RAD"]["source"] == "ROMFS/px4fmu_common/init.d/rc.mc_defaults:9"
    assert rows["SYS_AUTOSTART"]["source"].startswith("ROMFS/px4fmu_common/init.d-posix/rcS:4")


def test_speed_factor_scales_the_loss_timeouts_as_rcs() -> None:
    """rcS's PX4_SIM_SPEED_FACTOR block: factor x 10 / 1 / 1 / 5 s, COM_DL_LOSS_T an integer; `param set` stores a
    value beyond the range, which ParamStore.set(check_range=False) does too."""
    assert sim_speed_params(5.0) == {"COM_DL_LOSS_T": 50, "COM_RC_LOSS_T": 5.0, "COM_OF_LOSS_T": 5.0,
                                     "COM_OBC_LOSS_T": 25.0}
    assert sim_speed_params(0.55)["COM_DL_LOSS_T"] == 5 and isinstance(sim_speed_params(2.5)["COM_DL_LOSS_T"], int)
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ValueError):
            sim_speed_params(bad)
    store = ParamStore()
    assert not store.set("COM_OF_LOSS_T", 100.0)[0]  # beyond PX4's range [0, 60] for a user
    assert store.set("COM_OF_LOSS_T", 100.0, check_range=False)[0] and store.get("COM_OF_LOSS_T") == 100.0
    assert not store.set("COM_OF_LOSS_T", math.nan, check_range=False)[0]
