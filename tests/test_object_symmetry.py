"""The object models' symmetries (grasp.object_symmetry) and a regrasp's target that uses them."""

import numpy as np
import pytest
from pydrake.geometry import Box, Cylinder, Sphere
from pydrake.math import RigidTransform, RollPitchYaw

from handover_drake.grasp.object_symmetry import (
    equivalent_poses,
    object_shape,
    shape_symmetry_rotations,
    symmetry_rotations,
)
from handover_drake.grasp.target_refinement import object_sdf
from handover_drake.hand.topologies import TOPOLOGY_TABLE


def test_the_symmetry_follows_the_shape():
    assert isinstance(object_shape("pen"), Cylinder) and isinstance(object_shape("card"), Box)
    assert len(symmetry_rotations("pen")) == 2  # end for end; its turns about its axis are continuous
    assert len(symmetry_rotations("card")) == 4  # 45 x 4 x 70 mm: the identity and three half turns
    assert len(symmetry_rotations("ball")) == 1
    assert len(shape_symmetry_rotations(Box(0.02, 0.02, 0.05))) == 8  # a square section
    assert len(shape_symmetry_rotations(Box(0.03, 0.03, 0.03))) == 24  # a cube
    assert len(shape_symmetry_rotations(Sphere(0.03))) == 1
    for rotations in (symmetry_rotations("card"), shape_symmetry_rotations(Box(0.02, 0.02, 0.05))):
        np.testing.assert_array_equal(rotations[0], np.eye(3))
        for R in rotations:
            np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
            assert np.linalg.det(R) > 0


@pytest.mark.parametrize("object_name", sorted({t.object_name for t in TOPOLOGY_TABLE}))
def test_each_rotation_maps_the_shape_onto_itself(object_name):
    points = np.random.default_rng(0).uniform(-0.1, 0.1, (200, 3))
    sdf = object_sdf(object_name)
    for R in symmetry_rotations(object_name):
        moved = points @ R.T
        np.testing.assert_allclose(sdf(*moved.T), sdf(*points.T), atol=1e-12)


def test_equivalent_poses_keep_the_origin_and_start_with_the_pose():
    X_WT = RigidTransform(RollPitchYaw(0.3, -0.2, 1.1), [0.7, 0.1, 1.0])
    poses = equivalent_poses(X_WT, "card")
    assert poses[0] is X_WT and len(poses) == 4
    for X in poses:
        np.testing.assert_allclose(X.translation(), X_WT.translation())
    signs = np.array(np.meshgrid(*[[1.0, -1.0]] * 3)).T.reshape(-1, 3)
    corners = signs * np.array([0.0225, 0.002, 0.035])  # the card's half-extents

    def world_corners(X):
        return {tuple(np.round(X.multiply(c), 9)) for c in corners}

    for X in poses:  # the same eight corners in the world
        assert world_corners(X) == world_corners(X_WT)
