"""Our interface packages are wire-compatible with the upstream ones: every MD5 sum the workspace builds equals the
upstream sum in tests/data/upstream_interface_md5.json (computed from the upstream definitions, not from ours).

A node built against the real mavros_msgs / gazebo_msgs / geographic_msgs talks to ours only when the sums match,
and our bags only play against theirs when they do.
"""
from __future__ import annotations

import importlib
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TABLE = json.loads((ROOT / "tests" / "data" / "upstream_interface_md5.json").read_text())["md5"]
PACKAGES = ("mavros_msgs", "gazebo_msgs", "geographic_msgs")


def built_md5(key: str) -> str:
    """MD5 of an interface as the workspace generated it; key is 'msg:pkg/Name' or 'srv:pkg/Name'."""
    kind, full = key.split(":")
    pkg, name = full.split("/")
    module = importlib.import_module(f"{pkg}.{kind}")
    return getattr(module, name)._md5sum


def test_every_upstream_interface_is_built_with_its_md5(capsys) -> None:
    results = {}
    for key, upstream in TABLE.items():
        try:
            results[key] = built_md5(key) == upstream
        except (ImportError, AttributeError):
            results[key] = False
    matched = sum(results.values())
    with capsys.disabled():
        print(f"\n[interfaces] upstream MD5s matched: {matched}/{len(TABLE)}")
    wrong = sorted(k for k, ok in results.items() if not ok)
    assert not wrong, f"{len(wrong)} interfaces missing or differing from upstream: {wrong[:20]}"


def test_table_covers_the_upstream_packages() -> None:
    """79 messages + 45 services (mavros 1.x), 11 + 23 (gazebo_msgs), the 4 geographic_msgs types mavros uses."""
    def count(pkg: str, kind: str) -> int:
        return sum(1 for k in TABLE if k.startswith(f"{kind}:{pkg}/"))

    assert (count("mavros_msgs", "msg"), count("mavros_msgs", "srv")) == (79, 45)
    assert (count("gazebo_msgs", "msg"), count("gazebo_msgs", "srv")) == (11, 23)
    assert count("geographic_msgs", "msg") == 4


@pytest.mark.parametrize("pkg", PACKAGES)
def test_we_ship_no_interface_upstream_lacks(pkg: str) -> None:
    shipped = {f"{kind}:{pkg}/{f.stem}" for kind in ("msg", "srv")
               for f in (ROOT / "catkin_ws" / "src" / pkg / kind).glob(f"*.{kind}")}
    upstream = {k for k in TABLE if k.split(":")[1].startswith(f"{pkg}/")}
    assert shipped == upstream, f"extra: {sorted(shipped - upstream)}, missing: {sorted(upstream - shipped)}"


def test_known_upstream_sums() -> None:
    """Spot checks against sums a Noetic install reports (`rosmsg md5`), so the table itself cannot drift."""
    assert TABLE["msg:mavros_msgs/State"] == "65cd0a9fff993b062b91e354554ec7e9"
    assert TABLE["msg:mavros_msgs/Waypoint"] == "f7090ce9f0c7ad0665de1ddadfd11ace"
    assert TABLE["srv:mavros_msgs/CommandLong"] == "eb9034afc87577c0a235d45b8f3437d2"
    assert TABLE["msg:geographic_msgs/GeoPoint"] == "c48027a852aeff972be80478ff38e81a"
