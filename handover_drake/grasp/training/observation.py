"""Keypoints as a monocular detector (MediaPipe) reports them, from exact synthetic keypoints.

Per hand a random camera looks along a uniformly random direction v. Then, in order:

- depth compression: the keypoints' offsets from their centroid along v are scaled by
  ``depth_scale`` (MediaPipe's world landmarks flatten the hand in depth: the real
  photos' depth / in-plane spread is 0.90 against 1.02 for exact random views);
- noise: per hand an in-plane sd drawn from ``plane_noise_m``, ``depth_factor`` times
  that along v, ``tip_factor`` times more at the fingertips (the real keypoints' joint
  angles scatter about twice as much as the synthetic ones with 2 mm noise);
- occlusion: each long finger with probability ``finger_occlusion`` loses its PIP, DIP
  and tip, which get a gross error (sd ``occlusion_error_m``, mostly in depth), as
  MediaPipe's guess at a hidden finger;
- a depth flip with probability ``depth_flip``: the hand reflected along v through its
  centroid (the palm side read as the back: 5 of the 54 real hands bend backwards).

A hand whose observed palm (wrist to middle MCP) would come out shorter than
``MIN_PALM_SHARE`` of its true one is returned exact, so every output passes
``grasp.validation``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from handover_drake.hand.keypoints import (
    FINGER_CHAINS,
    FINGERTIPS,
    KEYPOINT_INDEX,
    WRIST,
)


@dataclass(frozen=True)
class ObservationModel:
    """The detector's errors (see the module docstring); ``MEDIAPIPE_LIKE`` is the one training uses."""

    depth_scale: tuple[float, float] = (0.55, 1.0)
    plane_noise_m: tuple[float, float] = (0.001, 0.005)
    depth_factor: float = 2.5
    tip_factor: float = 1.5
    finger_occlusion: float = 0.05
    occlusion_error_m: float = 0.012
    depth_flip: float = 0.05


MEDIAPIPE_LIKE = ObservationModel()
MIN_PALM_SHARE = 0.7
_MIDDLE_MCP = KEYPOINT_INDEX["middle_mcp"]
_TIPS = list(FINGERTIPS.values())
_OCCLUDABLE = [list(FINGER_CHAINS[f][1:]) for f in ("index", "middle", "ring", "little")]


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def observe(keypoints: np.ndarray, rng: np.random.Generator, model: ObservationModel = MEDIAPIPE_LIKE) -> np.ndarray:
    """Observed keypoints (N, 21, 3) of exact keypoints (N, 21, 3), metres."""
    keypoints = np.asarray(keypoints, dtype=float)
    n = keypoints.shape[0]
    view = _unit(rng.normal(size=(n, 3)))[:, None, :]                                  # (N, 1, 3)
    centroid = keypoints.mean(axis=1, keepdims=True)
    offsets = keypoints - centroid
    along = np.sum(offsets * view, axis=-1, keepdims=True)
    scale = rng.uniform(*model.depth_scale, (n, 1, 1))
    flip = np.where(rng.uniform(size=(n, 1, 1)) < model.depth_flip, -1.0, 1.0)
    out = centroid + offsets + (flip * scale - 1.0) * along * view
    sd = rng.uniform(*model.plane_noise_m, (n, 1, 1)) * np.ones((1, 21, 1))
    sd[:, _TIPS] *= model.tip_factor
    noise = rng.normal(size=(n, 21, 3)) * sd
    noise += (model.depth_factor - 1.0) * np.sum(noise * view, axis=-1, keepdims=True) * view
    for joints in _OCCLUDABLE:
        hidden = rng.uniform(size=n) < model.finger_occlusion
        gross = rng.normal(0.0, model.occlusion_error_m, (n, len(joints), 3))
        gross += 1.5 * np.sum(gross * view, axis=-1, keepdims=True) * view
        noise[:, joints] += hidden[:, None, None] * gross
    out = out + noise
    palm = lambda k: np.linalg.norm(k[:, _MIDDLE_MCP] - k[:, WRIST], axis=-1)
    too_short = palm(out) < MIN_PALM_SHARE * palm(keypoints)
    out[too_short] = keypoints[too_short]
    return out
