"""An object model's collision shape and the rotations that leave it as it is (its symmetry).

``object_shape(name)`` reads the one collision shape of ``models/sdf/objects/<name>.sdf``
with Drake's parser (it must sit at the body frame). ``symmetry_rotations(name)`` derives
from it the discrete rotations (in the object's frame, the identity first) that map the shape
onto itself: for a box the axis-aligned rotations that map its half-extents onto themselves
(three half turns for three distinct sides, more where two sides are equal); for a cylinder
the half turn about x that turns it end for end (its turns about its axis, z, are continuous
and not listed); for a sphere (every rotation) and any other shape the identity alone.

``equivalent_poses(X_WT, name)``: the poses ``X_WT @ S`` for those rotations, the same set of
points (the symmetry is about the frame's origin): a pose equal up to the object's symmetry
is the same pose. A receiver who changes grasp takes the held object in the one of them that
keeps the robot's hand farthest from the receiver's (``rl.envs.moving_receiver``).
"""

from __future__ import annotations

import itertools
from functools import cache

import numpy as np
from pydrake.geometry import Box, Cylinder, SceneGraph
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from handover_drake.assets import add_package, model_url

_EXTENT_TOLERANCE = 1e-9  # m: two half-extents of a box this close are equal


@cache
def object_shape(object_name: str):
    """The collision shape (a ``pydrake.geometry.Shape``) of ``models/sdf/objects/<object_name>.sdf``;
    ValueError where the model has other than one collision shape or it is not at the body frame."""
    plant = MultibodyPlant(0.0)
    scene_graph = SceneGraph()
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    model = add_package(Parser(plant)).AddModelsFromUrl(model_url(f"objects/{object_name}.sdf"))[0]
    geometries = plant.GetCollisionGeometriesForBody(plant.GetBodyByName("object", model))
    if len(geometries) != 1:
        raise ValueError(f"object {object_name!r} has {len(geometries)} collision shapes; expected one")
    inspector = scene_graph.model_inspector()
    if not inspector.GetPoseInFrame(geometries[0]).IsExactlyIdentity():
        raise ValueError(f"object {object_name!r}: its collision shape is not at the body frame")
    return inspector.GetShape(geometries[0])


def _axis_aligned_rotations() -> list[np.ndarray]:
    """The 24 proper rotations that permute and flip the frame's axes, the identity first."""
    rotations = []
    for permutation in itertools.permutations(range(3)):
        for signs in itertools.product((1.0, -1.0), repeat=3):
            R = np.zeros((3, 3))
            R[range(3), permutation] = signs
            if np.linalg.det(R) > 0:
                rotations.append(R)
    return rotations


def shape_symmetry_rotations(shape) -> tuple[np.ndarray, ...]:
    """The discrete rotations that map ``shape`` onto itself (module docstring)."""
    if isinstance(shape, Cylinder):
        return np.eye(3), np.diag([1.0, -1.0, -1.0])
    if isinstance(shape, Box):
        half = 0.5 * np.array([shape.width(), shape.depth(), shape.height()])
        return tuple(R for R in _axis_aligned_rotations() if np.allclose(np.abs(R) @ half, half,
                                                                           atol=_EXTENT_TOLERANCE))
    return (np.eye(3),)


@cache
def symmetry_rotations(object_name: str) -> tuple[np.ndarray, ...]:
    """``shape_symmetry_rotations`` of the object model ``object_name``'s collision shape."""
    return shape_symmetry_rotations(object_shape(object_name))


def equivalent_poses(X_WT: RigidTransform, object_name: str) -> list[RigidTransform]:
    """The poses equal to ``X_WT`` up to the symmetry of ``object_name`` (``X_WT`` first)."""
    return [X_WT] + [X_WT @ RigidTransform(RotationMatrix(S)) for S in symmetry_rotations(object_name)[1:]]
