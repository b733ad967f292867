"""cube_centres_xy against the simulator: from afar the centroid point sits on the near face, half a cube in front
of the centre; the correction brings the estimate back to the centre (exact masks from the segmentation buffer)."""
import math

import numpy as np
import pytest

from drone_ml_main.perception.mask_analysis import pixel_coord_from_mask
from drone_ml_main.perception.projection import cube_centres_xy, targets_local_from_cloud
from uav_common import frames
from uav_sim_bridge.cameras import FRONTAL, organised_point_cloud, target_mask
from uav_sim_bridge.sim_core import ModelPose, SimConfig, Simulator


@pytest.fixture(scope="module")
def sim():
    s = Simulator(SimConfig(seed=3, scenario="vineyard_row"))
    yield s
    s.close()


@pytest.mark.parametrize("distance", [4.0, 8.0, 12.0])
def test_far_estimates_move_to_the_cube_centre(sim: Simulator, distance: float) -> None:
    cube = (10.0, 2.0)
    sim.world.move_targets([cube, (19.0, 12.0), (3.0, 12.0), (19.0, -7.0), (3.0, -7.0)])
    x0 = cube[0] - distance
    sim.set_model("iris", ModelPose((x0, cube[1], sim.terrain_height(x0, cube[1]) + 3.5), frames.IDENTITY_QUAT))
    frame = sim.render_camera(FRONTAL)
    mask = target_mask(frame.segmentation, sim.world.target_body_ids[:1])
    assert int((mask > 0).sum()) > 10, "cube not in view"
    pc = pixel_coord_from_mask(mask)
    cloud = organised_point_cloud(frame.depth_m, FRONTAL)
    s = sim.true_state()
    raw, _ = targets_local_from_cloud(pc, cloud, s.position, s.orientation)
    fixed = cube_centres_xy(pc, mask, cloud, s.position, s.orientation)
    assert raw.shape == fixed.shape == (1, 2)
    raw_err = math.hypot(*(raw[0] - cube))
    fixed_err = math.hypot(*(fixed[0] - cube))
    assert fixed_err < 0.25, f"corrected estimate {fixed[0]} is {fixed_err:.2f} m from the centre {cube}"
    if distance >= 8.0:
        assert raw_err > 0.3 and fixed_err < raw_err, (raw_err, fixed_err)


def test_no_targets_gives_empty_rows(sim: Simulator) -> None:
    cloud = np.full((168, 112, 3), np.nan, dtype=np.float32)
    out = cube_centres_xy(np.full((5, 2), -1.0), np.zeros((168, 112), np.uint8), cloud, (0, 0, 3), (0, 0, 0, 1))
    assert out.shape == (0, 2)
