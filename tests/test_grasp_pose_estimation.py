"""estimate_object_pose against hand-computed cases for every topology, including wt."""

import numpy as np
import pytest
from pydrake.math import RigidTransform

from handover_drake.grasp import TOPOLOGIES
from handover_drake.grasp.pose_estimation import estimate_object_pose
from handover_drake.hand.keypoints import KEYPOINT_INDEX as K


def hand():
    """A right hand in its palm frame: palm in z = 0, fingers along +y, thumb at +x, palm side +z."""
    k = np.zeros((21, 3))
    k[K["index_mcp"]] = [0.02, 0.08, 0.0]
    k[K["middle_mcp"]] = [0.0, 0.085, 0.0]
    k[K["ring_mcp"]] = [-0.015, 0.08, 0.0]
    k[K["little_mcp"]] = [-0.03, 0.07, 0.0]
    k[K["index_pip"]] = [0.02, 0.11, 0.03]
    k[K["index_dip"]] = [0.02, 0.12, 0.05]
    k[K["thumb_cmc"]] = [0.02, 0.02, 0.01]
    k[K["thumb_mcp"]] = [0.04, 0.05, 0.03]
    k[K["thumb_ip"]] = [0.035, 0.08, 0.045]
    k[K["thumb_tip"]] = [0.03, 0.10, 0.05]
    k[K["index_tip"]] = [0.02, 0.12, 0.07]     # 0.0300 from the thumb tip: the closest
    k[K["middle_tip"]] = [0.0, 0.15, 0.05]     # 0.0583
    k[K["ring_tip"]] = [-0.015, 0.14, 0.05]    # 0.0602
    k[K["little_tip"]] = [-0.03, 0.12, 0.04]   # 0.0640
    for finger in ("middle", "ring", "little"):  # PIP/DIP between MCP and tip
        k[K[f"{finger}_pip"]] = 0.6 * k[K[f"{finger}_mcp"]] + 0.4 * k[K[f"{finger}_tip"]]
        k[K[f"{finger}_dip"]] = 0.3 * k[K[f"{finger}_mcp"]] + 0.7 * k[K[f"{finger}_tip"]]
    return k


MIDPOINT_THUMB_INDEX = [0.025, 0.11, 0.06]
# Expected frames (columns x, y, z). The palm normal is +z; x_T is it made orthogonal to z_T.
EXPECTED = {
    # axis wrist -> middle MCP = +y; x = +z; y = z x x = +x
    "wc": (MIDPOINT_THUMB_INDEX, [[0, 0, 1], [1, 0, 0], [0, 1, 0]]),
    "rc": (MIDPOINT_THUMB_INDEX, [[0, 0, 1], [1, 0, 0], [0, 1, 0]]),
    # axis index MCP -> little MCP = (-0.05, -0.01, 0) / |.|; x = +z; y = z x x
    "wh": (MIDPOINT_THUMB_INDEX, None),
    "wp": (MIDPOINT_THUMB_INDEX, None),
    # axis index MCP -> ring MCP = -x; x = +z; y = (-x) x z = +y
    "rp": (MIDPOINT_THUMB_INDEX, [[0, 0, 1], [0, 1, 0], [-1, 0, 0]]),
    # wt: p_m = 0.5 (thumb tip + index PIP); axis index PIP -> index MCP = (0, -0.03, -0.03)/|.|
    "wt": ([0.025, 0.105, 0.04], None),
}


@pytest.mark.parametrize("code", TOPOLOGIES)
def test_hand_computed_cases(code):
    X = estimate_object_pose(hand(), code)
    assert isinstance(X, RigidTransform)
    position, columns = EXPECTED[code]
    assert np.allclose(X.translation(), position, atol=1e-12)
    R = X.rotation().matrix()
    if columns is not None:
        assert np.allclose(R, np.array(columns, dtype=float).T, atol=1e-12)
    if code in ("wh", "wp"):
        z = np.array([-0.05, -0.01, 0.0]) / np.hypot(0.05, 0.01)
        assert np.allclose(R[:, 2], z) and np.allclose(R[:, 0], [0, 0, 1])
        assert np.allclose(R[:, 1], np.cross(z, [0, 0, 1]))
    if code == "wt":
        z = np.array([0.0, -1.0, -1.0]) / np.sqrt(2)
        x = np.array([0.0, -1.0, 1.0]) / np.sqrt(2)  # +z minus its part along the axis
        assert np.allclose(R[:, 2], z) and np.allclose(R[:, 0], x)
        assert np.allclose(R[:, 1], np.cross(z, x))


def test_rp_pinches_with_index_or_middle_not_a_tucked_finger():
    """A tucked ring tip nearer the thumb tip than the index: wc takes it, rp the index."""
    k = hand()
    k[K["ring_tip"]] = [0.03, 0.11, 0.03]  # 0.0224 from the thumb tip
    ring_midpoint = 0.5 * (k[K["thumb_tip"]] + k[K["ring_tip"]])
    assert np.allclose(estimate_object_pose(k, "wc").translation(), ring_midpoint)
    assert np.allclose(estimate_object_pose(k, "rp").translation(), MIDPOINT_THUMB_INDEX)
    k[K["index_tip"]] = [0.0, 0.20, 0.05]  # now the middle tip is the nearer pinching one
    assert np.allclose(estimate_object_pose(k, "rp").translation(), 0.5 * (k[K["thumb_tip"]] + k[K["middle_tip"]]))


def test_pose_moves_with_the_hand():
    X_WH = RigidTransform(np.array([0.3, -0.2, 1.0]))
    X_WH.set_rotation(X_WH.rotation().MakeXRotation(0.7).multiply(X_WH.rotation().MakeZRotation(-1.1)))
    k_W = np.array([X_WH.multiply(p) for p in hand()])
    for code in TOPOLOGIES:
        expected = X_WH.multiply(estimate_object_pose(hand(), code))
        assert estimate_object_pose(k_W, code).IsNearlyEqualTo(expected, 1e-10)


def test_bad_input():
    with pytest.raises(ValueError, match="unknown grasp topology"):
        estimate_object_pose(hand(), "xx")
    with pytest.raises(ValueError, match="one hand"):
        estimate_object_pose(np.stack([hand(), hand()]), "wc")
    with pytest.raises(ValueError, match="millimetres"):
        estimate_object_pose(hand() * 1000, "wc")
    with pytest.raises(ValueError, match="NaN"):
        estimate_object_pose(np.full((21, 3), np.nan), "wc")
