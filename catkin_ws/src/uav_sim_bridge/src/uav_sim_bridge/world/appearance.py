"""Appearance presets: the light, the season and the camera a field is seen with (beyond the thesis, whose Gazebo
world has one sun, one grass and one ideal camera; thesis 7.1.2 asks for more realistic scenes).

A preset changes only what the frontal and downward cameras see, never the geometry: terrain, trees and target
layouts follow the world seed alone, so a mission at one seed flies the same field under every preset. Each preset
is cheap: lighting is a renderer argument, the season is baked into the cached terrain texture, and the camera
effects (exposure, blur, sensor noise) cost well under a millisecond on a 168 x 112 frame.

Presets (``APPEARANCES``):
  default      the thesis-like scene: sun 50 deg high from the north-west, green grass with dirt patches
  low_sun      morning / evening: sun 15 deg high from the south-west, warm light, long tree and target shadows
  overcast     flat light from a grey sky: strong ambient, weak diffuse, no cast shadows
  dry_season   summer drought: straw-yellow and brown grass, large patches of bare soil
  camera       the default scene through a cheaper camera: +30 % exposure, slight blur, sensor noise
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Dict, Optional, Tuple

import cv2
import numpy as np

from uav_common.appearances import APPEARANCE_NAMES
from uav_common.frames import Vec3


RGB = Tuple[float, float, float]


def sun_direction(elevation_deg: float, azimuth_deg: float) -> Vec3:
    """Unit vector from the scene towards the sun, map frame (ENU); azimuth counter-clockwise from east."""
    el, az = math.radians(elevation_deg), math.radians(azimuth_deg)
    return (math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el))


@dataclass(frozen=True)
class Appearance:
    """One preset (see the module docstring).

    :param name: preset name. :param sun_elevation_deg: sun above the horizon (deg). :param sun_azimuth_deg: sun
        azimuth, counter-clockwise from east (deg). :param ambient: TinyRenderer ambient coefficient (a surface in
        shadow keeps only this). :param diffuse: TinyRenderer diffuse coefficient. :param light_rgb: colour of the
        light (0..1 per channel). :param cast_shadows: bake tree shadows and drape target shadows.
    :param grass_rgb: (dark, mid, dry) grass colours of the material tile (0..255), or None for the default green.
    :param bare_soil: lowers the threshold of the dirt patches by this much (0: default; 0.1: about twice the area).
    :param exposure: gain on the rendered colours (1: none). :param blur_sigma_px: Gaussian blur (0: none).
    :param noise_sigma: Gaussian sensor noise, in 8-bit grey levels (0: none).
    """

    name: str
    sun_elevation_deg: float = 50.0
    sun_azimuth_deg: float = 120.0
    ambient: float = 0.45
    diffuse: float = 0.65
    light_rgb: RGB = (1.0, 1.0, 1.0)
    cast_shadows: bool = True
    grass_rgb: Optional[Tuple[RGB, RGB, RGB]] = None
    bare_soil: float = 0.0
    exposure: float = 1.0
    blur_sigma_px: float = 0.0
    noise_sigma: float = 0.0

    @property
    def light_direction(self) -> Vec3:
        return sun_direction(self.sun_elevation_deg, self.sun_azimuth_deg)

    @property
    def texture_fields(self) -> Dict[str, object]:
        """What shapes the terrain texture (the texture cache key includes it)."""
        return {"grass": self.grass_rgb, "soil": self.bare_soil}

    @property
    def has_camera_effects(self) -> bool:
        return self.exposure != 1.0 or self.blur_sigma_px > 0.0 or self.noise_sigma > 0.0

    def apply_camera(self, bgr: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """The camera effects on one 8-bit BGR frame (a new array; the input when the preset has none)."""
        if not self.has_camera_effects:
            return bgr
        img = bgr.astype(np.float32) * self.exposure
        if self.blur_sigma_px > 0.0:
            img = cv2.GaussianBlur(img, (0, 0), self.blur_sigma_px)
        if self.noise_sigma > 0.0:
            img += rng.normal(0.0, self.noise_sigma, img.shape).astype(np.float32)
        return np.clip(img, 0.0, 255.0).astype(np.uint8)


DEFAULT = Appearance("default")

APPEARANCES: Dict[str, Appearance] = {a.name: a for a in (
    DEFAULT,
    Appearance("low_sun", sun_elevation_deg=15.0, sun_azimuth_deg=215.0, ambient=0.35, diffuse=0.8,
               light_rgb=(1.0, 0.86, 0.68)),
    Appearance("overcast", sun_elevation_deg=75.0, ambient=0.85, diffuse=0.25, light_rgb=(0.92, 0.94, 1.0),
               cast_shadows=False),
    Appearance("dry_season", grass_rgb=((112, 92, 52), (168, 146, 84), (196, 176, 112)), bare_soil=0.12),
    Appearance("camera", exposure=1.3, blur_sigma_px=0.7, noise_sigma=6.0),
)}
if tuple(APPEARANCES) != APPEARANCE_NAMES:  # the names' one home is uav_common: a preset added here goes there too
    raise ImportError(f"uav_sim_bridge.world.appearance defines {tuple(APPEARANCES)}, but "
                      f"uav_common.appearances.APPEARANCE_NAMES lists {APPEARANCE_NAMES}: add the name there")


def appearance(name: str) -> Appearance:
    """The preset called ``name``; ValueError listing the presets for an unknown one."""
    try:
        return APPEARANCES[name]
    except KeyError:
        raise ValueError(f"unknown appearance {name!r} (use one of: {', '.join(APPEARANCES)})") from None
