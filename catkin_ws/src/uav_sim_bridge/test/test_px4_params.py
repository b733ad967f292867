"""PX4's parameter set: the generated catalogue, the simulator's defaults, PX4's types and ranges. No ROS."""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import pytest

from uav_sim_bridge.fcu import params as px4_params
from uav_sim_bridge.fcu.params import HONOURED, SIM_DEFAULTS, ParamStore, catalogue

ROOT = Path(__file__).resolve().parents[4]
sys.path.insert(0, str(ROOT / "tools"))
import gen_px4_params  # noqa: E402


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
    assert about["generator"] == "tools/gen_px4_params.py" and "parameter_reference.md" in about["source"]
    assert about["count"] == len(data["params"]) == len(catalogue())


def test_defaults_types_and_sim_overrides() -> None:
    store = ParamStore()
    assert store.get("COM_OF_LOSS_T") == 1.0 and isinstance(store.get("COM_OF_LOSS_T"), float)
    assert store.get("NAV_DLL_ACT") == 0 and isinstance(store.get("NAV_DLL_ACT"), int)
    for name, value in SIM_DEFAULTS.items():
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
        ("COM_RCL_EXCEPT", 99): "out of range [0, 31]",
        ("COM_RCL_EXCEPT", 2.5): "integer parameter",
        ("MPC_XY_VEL_MAX", float("nan")): "must be finite",
        ("MPC_XY_VEL_MAX", "fast"): "needs a number",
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
    assert set(params) == {"COM_RCL_EXCEPT", "COM_ARM_WO_GPS"}  # the fixed-wing group is left out
    assert params["COM_RCL_EXCEPT"]["min"] == 0 and params["COM_RCL_EXCEPT"]["max"] == 31
    assert params["COM_ARM_WO_GPS"]["default"] == 1 and params["COM_ARM_WO_GPS"]["reboot"] is True
    # descriptions are ours and survive a re-run
    data = json.loads(out.read_text())
    data["params"][0]["description"] = "our words"
    out.write_text(json.dumps(data))
    gen_px4_params.main([str(ref), "--out", str(out)])
    assert json.loads(out.read_text())["params"][0]["description"] == "our words"
