"""Synthetic hands that hold no grasp: gestures the classifier must call uncertain.

Six gestures (:data:`GESTURES`): a flat open hand (also pressing or pushing), pointing,
thumbs-up, an empty fist, the OK sign and the V sign; each drawn with per-joint noise
(sd :data:`GESTURE_NOISE_DEG`), a random hand size, a uniformly random wrist pose and,
optionally, the detector's errors (``observation``). Training gives them a uniform
target over the six topologies (outlier exposure), so the calibrated top probability
falls on hands unlike any grasp.
"""

from __future__ import annotations

import numpy as np

from handover_drake.grasp.training.synthesis import random_rotations
from handover_drake.hand import human_hand
from handover_drake.hand.keypoints import KEYPOINT_INDEX

GESTURE_NOISE_DEG = 8.0
_FIST = (85.0, 100.0, 60.0)
_STRAIGHT = (5.0, 5.0, 5.0)
_TIPS = (KEYPOINT_INDEX["index_tip"], KEYPOINT_INDEX["middle_tip"])
_OVER_FIST = (100.0, 25.0, 0.0, 35.0, 35.0)
# name: (finger (MCP, PIP, DIP) of index..little, spread deg, thumb (azimuth, elevation, roll, MCP, IP))
GESTURES: dict[str, tuple[tuple[tuple[float, float, float], ...], float, tuple[float, ...]]] = {
    "flat": ((_STRAIGHT,) * 4, 15.0, (35.0, 5.0, 0.0, 5.0, 5.0)),
    "point": ((_STRAIGHT, _FIST, _FIST, _FIST), 0.0, _OVER_FIST),
    "thumbs_up": ((_FIST,) * 4, 0.0, (15.0, 5.0, 0.0, 0.0, 0.0)),
    "fist": ((_FIST,) * 4, 0.0, _OVER_FIST),
    "ok": (((55.0, 65.0, 35.0), _STRAIGHT, _STRAIGHT, _STRAIGHT), 10.0, (75.0, 45.0, 0.0, 25.0, 30.0)),
    "v_sign": ((_STRAIGHT, _STRAIGHT, _FIST, _FIST), 25.0, _OVER_FIST),
}


def synthesize_gestures(n: int, rng: np.random.Generator, *, observe: bool = True) -> np.ndarray:
    """``n`` gesture hands (keypoints (n, 21, 3), metres, world frame), the gestures in turn."""
    from handover_drake.grasp.training.observation import observe as observed

    if n < 0:
        raise ValueError(f"n must be >= 0, got {n}")
    specs = [GESTURES[name] for name in GESTURES]
    kind = np.arange(n) % len(specs)
    flexion = np.array([s[0] for s in specs], dtype=float)[kind] + rng.normal(0.0, GESTURE_NOISE_DEG, (n, 4, 3))
    spread = np.array([s[1] for s in specs])[kind] * np.exp(rng.normal(0.0, 0.3, n))
    abduction = spread[:, None] * human_hand.FINGER_SPREAD_SIGN + rng.normal(0.0, 3.0, (n, 4))
    finger = np.concatenate([abduction[:, :, None], flexion], axis=2)
    thumb = np.array([s[2] for s in specs], dtype=float)[kind] + rng.normal(0.0, GESTURE_NOISE_DEG, (n, 5))
    finger, thumb = human_hand.clip_to_joint_limits(finger, thumb)
    lengths, bases = human_hand.reference_shape(n)
    scale = rng.uniform(0.85, 1.15, n)[:, None, None]
    keypoints_H = human_hand.hand_keypoints(lengths * scale, bases * scale, finger, thumb, np.tile(_TIPS, (n, 1)))
    keypoints = human_hand.transform_keypoints(keypoints_H, random_rotations(n, rng), rng.uniform(-0.5, 0.5, (n, 3)))
    return observed(keypoints, rng) if observe else keypoints
