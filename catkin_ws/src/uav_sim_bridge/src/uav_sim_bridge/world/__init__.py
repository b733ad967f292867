"""The simulated physical environment of thesis 2.3 in pybullet: uneven textured terrain, trees, five red targets.

Modules: :mod:`.config` (WorldConfig, seed streams), :mod:`.terrain` (heightmap, Bullet-identical grid),
:mod:`.meshes` (primitives), :mod:`.trees`, :mod:`.textures` (terrain texture, baked shadows), :mod:`.shadows`
(the targets' shadows), :mod:`.world` (:class:`World`: the bodies and targets), :mod:`.iris` (the UAV body),
:mod:`.scene_mesh` (terrain and trees as plain triangle meshes for rviz).
Target layouts come from :mod:`uav_common.scenarios` (no pybullet).

Pure Python, no ROS imports. Frame: ``map`` (ENU, z up, m), origin at the UAV spawn point, where the terrain height
is exactly 0.

Design, driven by the TinyRenderer's cost (every pixel the frontal camera draws costs ~0.3 us, every triangle in the
scene ~0.35 us whether seen or not; see agri_uav/render_bench.py):
- the terrain is one heightfield for collision and one visual mesh over the *same* vertices and the same triangle
  split, so depth images, rayTest and :meth:`World.terrain_height` agree to float precision; 2 m cells keep the
  rolling 1-2 m hills of the thesis heightmap at ~1.8k triangles;
- a single procedural texture (grass / dirt / fungus tiles blended by noise) covers the whole terrain, so the grass
  detail costs no triangles;
- shadows are part of the scene, not of the renderer: tree shadows are baked into the terrain texture, and every
  target has a shadow polygon lying on the ground (a visual-only body whose normals face away from the light, so
  only the ambient term lights it, tinted with the local ground colour). The TinyRenderer's own shadow pass would
  add ~3 ms per frame for a 20 % darkening with self-shadowing stripes on the terrain. Shadow shapes are made once
  per yaw step and then only moved and re-tinted: pybullet never frees a visual shape, so re-creating them per
  episode would leak memory.
- trees and targets are created before the terrain so that, drawn first, they hide the terrain pixels behind them
  from the (expensive) fragment shader through the depth test.
"""
from .config import WorldConfig, default_cache_dir
from .iris import IRIS_COLLISION_SIZE_M, IRIS_INERTIA_DIAG, IRIS_MASS_KG, create_iris
from .terrain import TerrainGrid, generate_heightmap
from .textures import material_tile_paths
from .world import TARGET_COLOR_RGBA, TARGET_MODEL_PREFIX, World


__all__ = ["IRIS_COLLISION_SIZE_M", "IRIS_INERTIA_DIAG", "IRIS_MASS_KG", "TARGET_COLOR_RGBA", "TARGET_MODEL_PREFIX",
           "TerrainGrid", "World", "WorldConfig", "create_iris", "default_cache_dir", "generate_heightmap",
           "material_tile_paths"]
