"""Keypoint validation: every bad input gives a ValueError naming the problem."""

import numpy as np
import pytest

from handover_drake.grasp.training.dataset import make_dataset
from handover_drake.grasp.validation import validate_keypoints


@pytest.fixture(scope="module")
def hands():
    return make_dataset(2, 2, seed=0).keypoints


def test_accepts_one_hand_a_batch_and_flat_vectors(hands):
    assert validate_keypoints(hands[0]).shape == (21, 3)
    assert validate_keypoints(hands).shape == hands.shape
    assert validate_keypoints(hands[0].ravel()).shape == (21, 3)
    assert validate_keypoints(hands.reshape(len(hands), 63)).shape == hands.shape


@pytest.mark.parametrize("shape", [(20, 3), (21, 2), (62,), (2, 3, 21, 3)])
def test_wrong_shape(shape):
    with pytest.raises(ValueError, match="shape"):
        validate_keypoints(np.ones(shape))


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_nan_or_inf(hands, bad):
    k = hands.copy()
    k[1, 7, 2] = bad
    with pytest.raises(ValueError, match="NaN or inf"):
        validate_keypoints(k)


def test_millimetres_instead_of_metres(hands):
    with pytest.raises(ValueError, match="millimetres"):
        validate_keypoints(hands[0] * 1000.0)
    with pytest.raises(ValueError, match="implausible hand size"):
        validate_keypoints(np.zeros((21, 3)))
