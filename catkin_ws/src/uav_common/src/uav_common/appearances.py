"""The names of the simulator's appearance presets (sun, light, grass, camera looks), in its order.

The presets themselves are the simulator's (uav_sim_bridge.world.appearance, which checks at import that it defines
exactly these); the names live here so that the thesis package can list them (the U-Net weights manifest records
which looks a model has not seen) without the simulator, pybullet or cv2 installed.
"""
from typing import Tuple

APPEARANCE_NAMES: Tuple[str, ...] = ("default", "low_sun", "overcast", "dry_season", "camera")
