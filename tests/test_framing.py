"""Views framed on the handover: the look-at pose and the camera that frames the hands."""

import numpy as np
import pytest
from pydrake.math import RigidTransform

from handover_drake.station.framing import handover_camera, handover_view, look_at
from handover_drake.station.scenario import LoadScenario


def test_look_at_points_the_optical_axis_at_the_target_with_the_image_upright():
    X_WC = look_at([1.0, -1.0, 1.5], [0.0, 0.0, 1.0])
    R = X_WC.rotation().matrix()
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    toward = np.array([-1.0, 1.0, -0.5]) / np.linalg.norm([-1.0, 1.0, -0.5])
    np.testing.assert_allclose(R[:, 2], toward, atol=1e-12)  # +z of C along the view
    assert R[2, 1] < 0  # +y of C (image down) points down in the world
    with pytest.raises(ValueError, match="parallel"):
        look_at([0, 0, 2], [0, 0, 0])


def test_the_handover_camera_looks_at_the_receivers_hand_from_arms_length():
    scenario = LoadScenario()
    eye, target = handover_view(scenario)
    hand = np.asarray(scenario.X_WHand.translation)
    assert np.linalg.norm(target - hand) < 0.15 and 0.4 < np.linalg.norm(eye - target) < 0.8
    config = handover_camera(scenario, width=320, height=240)
    X_WB = config.X_PB.GetDeterministicValue()
    assert isinstance(X_WB, RigidTransform) and (config.width, config.height) == (320, 240)
    p_CHand = X_WB.inverse() @ hand
    assert p_CHand[2] > 0.3 and abs(p_CHand[0]) / p_CHand[2] < 0.3  # in front, near the image centre
