"""urdf/iris.urdf (robot_description for rviz) is the simulated Iris: one link, IrisParams' mass, inertia and
collision box, arms and rotors at IrisParams' hubs, the pybullet visual's body and rotor discs. No ROS master."""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Dict, List, Tuple

import numpy as np
import pytest

from uav_sim_bridge.vehicle import IRIS
from uav_sim_bridge.world import iris as iris_body
from uav_sim_bridge.world.iris import (IRIS_ROTOR_DISC_RADIUS_M, IRIS_ROTOR_DISC_Z_M, IRIS_VISUAL_BODY_CENTRE_M,
                                       IRIS_VISUAL_BODY_HALF_M)


URDF = Path(__file__).resolve().parents[1] / "urdf" / "iris.urdf"  # this package's source tree


def floats(text: str) -> List[float]:
    return [float(v) for v in text.split()]


@pytest.fixture(scope="module")
def robot() -> ET.Element:
    root = ET.parse(URDF).getroot()
    assert root.tag == "robot" and root.get("name") == "iris"
    return root


@pytest.fixture(scope="module")
def visuals(robot: ET.Element) -> Dict[str, Tuple[List[float], List[float], ET.Element]]:
    """name -> (xyz, rpy, geometry child) of base_link's visuals."""
    out = {}
    for v in robot.find("link").findall("visual"):
        origin = v.find("origin")
        out[v.get("name")] = (floats(origin.get("xyz")), floats(origin.get("rpy")), v.find("geometry")[0])
    return out


def test_one_link_base_link_without_camera_frames(robot: ET.Element) -> None:
    # the bridge's tf_static publishes base_link -> the camera optical frames: no links or joints for them here
    assert [link.get("name") for link in robot.findall("link")] == ["base_link"]
    assert robot.findall("joint") == []


def test_inertial_and_collision_are_iris_params(robot: ET.Element) -> None:
    link = robot.find("link")
    inertial = link.find("inertial")
    assert floats(inertial.find("origin").get("xyz")) == [0.0, 0.0, 0.0]  # base_link is the centre of gravity
    assert float(inertial.find("mass").get("value")) == IRIS.mass
    inertia = inertial.find("inertia").attrib
    assert (float(inertia["ixx"]), float(inertia["iyy"]), float(inertia["izz"])) == IRIS.inertia
    assert all(float(inertia[k]) == 0.0 for k in ("ixy", "ixz", "iyz"))  # principal axes = FLU
    collisions = link.findall("collision")
    assert len(collisions) == 1
    assert tuple(floats(collisions[0].find("geometry/box").get("size"))) == IRIS.body_size


def test_body_is_the_pybullet_visual_body(visuals) -> None:
    xyz, rpy, geometry = visuals["body"]
    assert geometry.tag == "box"
    assert floats(geometry.get("size")) == pytest.approx([2.0 * h for h in IRIS_VISUAL_BODY_HALF_M])
    assert xyz == pytest.approx(list(IRIS_VISUAL_BODY_CENTRE_M)) and rpy == [0.0, 0.0, 0.0]


@pytest.mark.parametrize("i", range(4))
def test_arm_motor_and_rotor_at_the_rotor_hub(visuals, i: int) -> None:
    hx, hy = IRIS.rotor_positions[i]
    xyz, rpy, arm = visuals[f"arm_{i}"]
    assert arm.tag == "box"
    length, width, height = floats(arm.get("size"))
    assert length == pytest.approx(math.hypot(hx, hy), abs=1e-6)  # from the centre to the hub
    assert xyz[:2] == pytest.approx([hx / 2.0, hy / 2.0]) and rpy[:2] == [0.0, 0.0]
    assert rpy[2] == pytest.approx(math.atan2(hy, hx), abs=1e-6)
    xyz, _, motor = visuals[f"motor_{i}"]
    assert motor.tag == "cylinder" and xyz[:2] == pytest.approx([hx, hy])
    xyz, rpy, disc = visuals[f"rotor_{i}"]
    assert disc.tag == "cylinder" and rpy == [0.0, 0.0, 0.0]
    assert xyz == pytest.approx([hx, hy, IRIS_ROTOR_DISC_Z_M])
    assert float(disc.get("radius")) == IRIS_ROTOR_DISC_RADIUS_M
    assert float(disc.get("length")) < 0.01  # a disc


def test_front_rotors_are_coloured_apart_from_the_rear_ones(robot: ET.Element) -> None:
    colours = {m.get("name"): m.find("color").get("rgba") for m in robot.findall("material")}
    used = {v.get("name"): v.find("material").get("name") for v in robot.find("link").findall("visual")}
    front = {used[f"rotor_{i}"] for i, (x, _) in enumerate(IRIS.rotor_positions) if x > 0.0}
    rear = {used[f"rotor_{i}"] for i, (x, _) in enumerate(IRIS.rotor_positions) if x < 0.0}
    assert len(front) == len(rear) == 1 and colours[front.pop()] != colours[rear.pop()]
    assert set(used.values()) <= set(colours)  # every material a visual names is defined


def test_pybullet_rotor_discs_sit_on_the_rotor_hubs() -> None:
    triangles = iris_body._iris_visual_triangles()
    discs = np.split(triangles[12:], 4)  # after the body box's 12 triangles, one octagon per rotor
    for disc, (hx, hy) in zip(discs, IRIS.rotor_positions):
        points = disc.reshape(-1, 3)
        assert points[:, :2].mean(axis=0) == pytest.approx([hx, hy], abs=1e-9)
        assert np.ptp(points[:, 0]) == pytest.approx(2.0 * IRIS_ROTOR_DISC_RADIUS_M, abs=0.02)
