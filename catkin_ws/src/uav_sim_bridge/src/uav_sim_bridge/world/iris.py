"""The Iris quadrotor's pybullet body: mass, inertia and rotor hubs of PX4 SITL's iris model (from
:data:`uav_sim_bridge.vehicle.IRIS`, their one home), a light visual mesh.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np
import pybullet as p

from uav_common.frames import IDENTITY_QUAT, Quat

from ..fast_render import pybullet_for
from ..vehicle import IRIS
from .meshes import box_triangles, cone, flat_mesh


IRIS_MASS_KG = IRIS.mass
IRIS_INERTIA_DIAG = IRIS.inertia  # kg m^2, PX4 SITL iris model
IRIS_COLLISION_SIZE_M = (0.47, 0.47, 0.11)
# The light visual's body box and rotor discs, base_link FLU, m (urdf/iris.urdf shows the same in rviz).
IRIS_VISUAL_BODY_HALF_M = (0.08, 0.06, 0.035)
IRIS_VISUAL_BODY_CENTRE_M = (-0.02, 0.0, 0.015)
IRIS_ROTOR_DISC_RADIUS_M = 0.10
IRIS_ROTOR_DISC_Z_M = 0.07  # disc height above the centre of gravity


def _iris_visual_triangles() -> np.ndarray:
    """Dark central body and four rotor discs, placed so that neither camera sees them up to ~15 deg of tilt.

    The frontal camera sits at x = 0.1 m, the downward one at z = -0.04 m; the body stays behind and above them
    (x <= 0.06 m, z >= -0.02 m), the discs 7 cm above the lens plane, 0.1 m in radius, at the Iris rotor positions.
    """
    body = box_triangles(IRIS_VISUAL_BODY_HALF_M, IRIS_VISUAL_BODY_CENTRE_M)
    parts = [body]
    for hx, hy in IRIS.rotor_positions:
        # a flat octagon: a cone of no height, closed below
        disc = cone(IRIS_ROTOR_DISC_Z_M, 0.0001, IRIS_ROTOR_DISC_RADIUS_M, 8, 0.0)
        disc[:, :, 0] += hx
        disc[:, :, 1] += hy
        parts.append(disc)
    return np.concatenate(parts)


def create_iris(client: int, position: Sequence[float] = (0.0, 0.0, 0.5 * IRIS_COLLISION_SIZE_M[2]),
                orientation: Quat = IDENTITY_QUAT) -> int:
    """Create the Iris quadrotor body (base_link at its centre of mass) and return its pybullet body id.

    Box collision 0.47 x 0.47 x 0.11 m, 1.5 kg, inertia diag (0.029125, 0.029125, 0.055225) kg m^2, no damping
    (aerodynamic drag is modelled by the flight dynamics code). Default pose: resting on the ground at the spawn.
    """
    half = [0.5 * s for s in IRIS_COLLISION_SIZE_M]
    pb = pybullet_for(client)  # the visual goes into the scene of the client's world, for its camera renderer
    collision = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=client)
    vertices, indices, normals = flat_mesh(_iris_visual_triangles())
    visual = pb.createVisualShape(p.GEOM_MESH, vertices=vertices, indices=indices, normals=normals,
                                 rgbaColor=[0.12, 0.12, 0.13, 1.0], physicsClientId=client)
    body = pb.createMultiBody(IRIS_MASS_KG, collision, visual, basePosition=list(position),
                             baseOrientation=list(orientation), physicsClientId=client)
    p.changeDynamics(body, -1, mass=IRIS_MASS_KG, localInertiaDiagonal=list(IRIS_INERTIA_DIAG),
                     linearDamping=0.0, angularDamping=0.0, physicsClientId=client)
    return body
