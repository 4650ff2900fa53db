"""A human right hand as the receiver: ``hand.human_hand``'s reference hand as a multibody.

Model ``models/sdf/human_hand_right.sdf`` (model name ``human_hand_right``), written by
``hand.receivers.human_hand_sdf`` (its docstring: frames, joints, geometry). 21 actuated
joints (ACTUATED_JOINTS), none coupled: per long finger abduction, MCP, PIP and DIP; the
thumb's CMC azimuth, elevation and roll, MCP and IP. ``joint_angles`` converts
``human_hand``'s joint parameters (degrees, the thumb curled towards its opposition target)
to this hand's joint vector; at the converted angles the model's keypoints are
``human_hand.hand_keypoints``'s (tests/test_human_receiver.py).

Postures. Each topology's ``GraspSpec`` (``hand.topologies``, the synthetic human grasps'
means) at its mid-range object size, converted:

- WAITING_POSTURES[code]: the pre-shape the synthetic grasps start from
  (``grasp.training.synthesis``' trial layer at its most open): every finger flexion
  ``1 - WAITING_OPENNESS`` of the spec's, the thumb tip ``WAITING_APERTURE_EXTRA_M``
  further from its opposition target than the closed grasp's aperture.
  Its thumb roll is the closed posture's (the straight waiting thumb's roll is nearly
  arbitrary in ``human_hand``, whose roll is measured from the moving opposition target).
- GRASP_CLOSED_POSTURES[code]: the spec's grasp with every finger flexion ``CLOSING_EXTRA_DEG``
  further and the thumb curled as close to its opposition target as it reaches: the way the hand
  closes.
- CLOSED_POSTURES[code]: where ``benchmarks/human_receiver_fit.py`` fitted the topology
  (FITTED_CLOSED_POSTURES), each finger closed from the waiting posture toward the grasp's closed
  posture until it first touches the object at its target, then a squeeze further (0.3 rad, as the SVH's
  templates were made; rp 0.1, wt 0.5, wp 0.5: WAITING_SHAPES' comment); elsewhere the grasp's closed posture, so
  that the PD servos squeeze the object.

TARGET_FITS: how the target refinement moves each topology's eq. 1 pose in this hand
(``hand.receivers.TargetFit``), fitted by the same benchmark with the waiting shapes.
"""

from __future__ import annotations

import numpy as np

from handover_drake.hand import human_hand
from handover_drake.hand.keypoints import FINGER_NAMES, KEYPOINT_INDEX
from handover_drake.hand.receivers import schunk_svh
from handover_drake.hand.receivers.human_hand_sdf import (
    FINGER_RADII,
    MODEL_NAME,
    PALM_THICKNESS,
    SDF_FILE,
    THUMB_ROLL_LIMITS_DEG,
)
from handover_drake.hand.receivers.receiver import PalmGeometry, Receiver, TargetFit
from handover_drake.hand.topologies import TOPOLOGIES, TOPOLOGY_TABLE, GraspSpec, get_topology

_LONG_FINGERS = FINGER_NAMES[1:]
_FINGER_JOINTS = ("abduction", "mcp", "pip", "dip")
_THUMB_JOINTS = ("thumb_azimuth", "thumb_elevation", "thumb_roll", "thumb_mcp", "thumb_ip")
ACTUATED_JOINTS: tuple[str, ...] = _THUMB_JOINTS + tuple(
    f"{finger}_{joint}" for finger in _LONG_FINGERS for joint in _FINGER_JOINTS)
_LIMITS_DEG = np.concatenate([human_hand.THUMB_LIMITS_DEG, np.tile(human_hand.FINGER_LIMITS_DEG, 4)], axis=1)
_LIMITS_DEG[:, 2] = THUMB_ROLL_LIMITS_DEG
JOINT_LIMITS: dict[str, tuple[float, float]] = {
    name: (float(lo), float(hi)) for name, lo, hi in zip(ACTUATED_JOINTS, *np.deg2rad(_LIMITS_DEG))}
# The tip keypoints are the pads' ends.
FINGERTIP_FRAMES: dict[str, str] = {finger: f"kp_{finger}_tip" for finger in FINGER_NAMES}

# The Schunk receiver's servo gains (N m/rad, N m s/rad): phalanges of similar mass.
PD_KP: float = schunk_svh.PD_KP
PD_KD: float = schunk_svh.PD_KD

# The synthetic grasps' pre-shape (grasp.training.synthesis): the thumb 1.5 cm further out at 20 % openness.
APERTURE_PER_OPENNESS_M = 0.075
# Each topology's waiting shape: (openness, thumb azimuth and elevation turn in deg).
# wc, rc, rp, wt: fitted by `python benchmarks/human_receiver_fit.py` (validation persons of its FIT_SEED: the nearest
# shape, with a target fit and its closed posture, whose template and all persons but at most one of 3 held in
# the scripted handover, and of which the classifier reads >= 90 % of 30 persons' variants as the topology; rc
# with `--way-in-margin 2`: its shape with a way in of 0.0 mm was touched by the shipped policy, 3 of 5 validation
# trials). The squeeze past first contact (`--squeeze`), chosen on the shipped policy's dynamic validation trials
# (seed base 0, 10 per topology): rp `--squeeze 0.1` (on the shape 0.3 rad had: 0.1, 0.2, 0.3 held 9, 7, 6 of 10, 0.3
# closing the thin pen's pinch past the pen; the fit with 0.1 then took a nearer shape: 9 of 10), wt `--squeeze 0.5`
# (0.1, 0.2, 0.3, 0.5: 0, 3, 7, 10 of 10); the others 0.3.
# wh, wp: `--topologies wh --offsets palm`, `--topologies wp --offsets palm --squeeze 0.5` (the object's centre
# seated against the palm, the thumb turned out of the palm's front; eq. 1's point for a 0.19 m hand lies 55-95 mm
# in front of the palm, where no shape of the offset grids held: the fingers' closing pushed the large cylinder out,
# the bar sat below their curl and fell). Their squeezes chosen as rp's and wt's: wp 0.3 / 0.5 held 7 / 9 of 10, wh
# 0.3 / 0.5 / 0.7 held 8 of 10 each (the same two persons dropped; 0.3 kept).
WAITING_SHAPES: dict[str, tuple[float, tuple[float, float]]] = {
    "wc": (0.6, (-30.0, 20.0)),
    "wh": (0.2, (0.0, -30.0)),
    "wp": (0.3, (0.0, -10.0)),
    "rc": (0.3, (-20.0, 20.0)),
    "rp": (0.2, (0.0, 20.0)),
    "wt": (0.2, (-30.0, 0.0)),
}
CLOSING_EXTRA_DEG = 15.0


def _rotation_z(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rotation_y(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def joint_angles(finger_deg: np.ndarray, thumb_deg: np.ndarray, thumb_target: tuple[int, int]) -> np.ndarray:
    """This hand's joint vector (ACTUATED_JOINTS order, rad) posing it as ``human_hand`` poses the
    reference hand with ``finger_deg`` (4, 4), ``thumb_deg`` (5,) and ``thumb_target`` (two keypoint
    indices): the same angles, but the thumb's roll, which here is about the metacarpal from
    this model's palmar direction rather than from the direction of the opposition target."""
    finger_deg, thumb_deg = np.asarray(finger_deg, dtype=float), np.asarray(thumb_deg, dtype=float)
    lengths, bases = human_hand.reference_shape(1)
    keypoints = human_hand.hand_keypoints(lengths, bases, finger_deg[None], thumb_deg[None],
                                          np.asarray(thumb_target)[None])[0]
    az, el = np.deg2rad(thumb_deg[:2])
    R_elevated = _rotation_z(az) @ _rotation_y(-el)
    d0 = R_elevated[:, 0]
    target = 0.5 * (keypoints[thumb_target[0]] + keypoints[thumb_target[1]])
    towards = target - keypoints[KEYPOINT_INDEX["thumb_mcp"]]
    w0 = towards - (towards @ d0) * d0
    w0 /= np.linalg.norm(w0)
    roll = np.deg2rad(thumb_deg[2])
    curl = np.cos(roll) * w0 + np.sin(roll) * np.cross(d0, w0)
    model_roll = np.arctan2(-curl @ R_elevated[:, 1], curl @ R_elevated[:, 2])  # from the palmar direction
    thumb = np.array([az, el, model_roll, *np.deg2rad(thumb_deg[3:])])
    return np.concatenate([thumb, np.deg2rad(finger_deg).reshape(-1)])


def _spec_posture(spec: GraspSpec, flexion_factor: float, flexion_extra_deg: float,
                  aperture_extra_m: float, thumb_turn_deg: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    size = 0.5 * sum(spec.size_range_m)
    flexion = np.asarray(spec.finger_deg, dtype=float) * flexion_factor + flexion_extra_deg
    abduction = spec.spread_deg * human_hand.FINGER_SPREAD_SIGN
    finger = np.concatenate([abduction[:, None], flexion], axis=1)
    thumb = np.array([spec.thumb_deg[0] + thumb_turn_deg[0], spec.thumb_deg[1] + thumb_turn_deg[1],
                      spec.thumb_deg[2], 0.0, 0.0])
    target = np.array([[KEYPOINT_INDEX[k] for k in spec.thumb_target]])
    finger, thumb = human_hand.clip_to_joint_limits(finger, thumb)
    lengths, bases = human_hand.reference_shape(1)
    aperture = spec.aperture[0] * size + spec.aperture[1] + aperture_extra_m
    thumb = human_hand.solve_thumb_flexion(lengths, bases, finger[None], thumb[None], target,
                                           np.array([aperture]))[0]
    finger, thumb = human_hand.clip_to_joint_limits(finger, thumb)
    q = joint_angles(finger, thumb, tuple(target[0]))
    return _within_limits(q)


def _within_limits(q: np.ndarray) -> np.ndarray:
    return np.clip(q, [JOINT_LIMITS[j][0] for j in ACTUATED_JOINTS], [JOINT_LIMITS[j][1] for j in ACTUATED_JOINTS])


GRASP_CLOSED_POSTURES: dict[str, np.ndarray] = {
    t.code: _spec_posture(t.grasp, 1.0, CLOSING_EXTRA_DEG, -1.0) for t in TOPOLOGY_TABLE}
_ROLL = ACTUATED_JOINTS.index("thumb_roll")


def waiting_posture(topology: str, openness: float, thumb_turn_deg: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """``topology``'s grasp opened by ``openness``: finger flexions ``1 - openness`` of the spec's, the thumb tip
    ``APERTURE_PER_OPENNESS_M * openness`` further out, its azimuth and elevation turned by ``thumb_turn_deg``,
    its roll the closed posture's."""
    grasp = get_topology(topology).grasp
    posture = _spec_posture(grasp, 1.0 - openness, 0.0, APERTURE_PER_OPENNESS_M * openness, thumb_turn_deg)
    posture[_ROLL] = GRASP_CLOSED_POSTURES[topology][_ROLL]
    return posture


WAITING_POSTURES: dict[str, np.ndarray] = {code: waiting_posture(code, *WAITING_SHAPES[code]) for code in TOPOLOGIES}
# The fitted topologies' closed postures (benchmarks/human_receiver_fit.py, with their waiting shapes).
FITTED_CLOSED_POSTURES: dict[str, np.ndarray] = {
    "wc": np.array([1.0108, 0.926, -1.1491, 0.536, 0.804, 0.1047, 0.6712, 0.8524, 0.6108, 0.0157, 0.8178, 1.0304,
                    0.7469, -0.1047, 1.0472, 1.309, 0.9599, -0.1676, 1.0472, 1.309, 0.9599]),
    "wh": np.array([1.5359, 0.3555, -0.1448, 0.4827, 0.7241, 0.0698, 1.0754, 1.2599, 0.8908, 0.0105, 1.1356, 1.3254,
                    0.9458, -0.0698, 1.1155, 1.3036, 0.9274, -0.1117, 0.9951, 1.1727, 0.8175]),
    "wp": np.array([1.6581, 0.3784, 0.0126, 0.63, 0.9451, 0.0349, 1.2851, 1.8884, 1.199, 0.0052, 1.3427, 1.9199,
                    1.2539, -0.0349, 1.3139, 1.9199, 1.2264, -0.0559, 1.1987, 1.7745, 1.1165]),
    "rc": np.array([1.3624, 0.6272, -0.5697, 0.2489, 0.3733, 0.0873, 0.8611, 0.8092, 0.4628, 0.0131, 1.0169, 0.9594,
                    0.5764, -0.0873, 0.8727, 0.8203, 0.4712, -0.1396, 0.8727, 0.8203, 0.4712]),
    "rp": np.array([1.309, 0.8996, -1.1793, 0.333, 0.4995, 0.0698, 0.9796, 0.8107, 0.4729, 0.0105, 1.0006, 0.8299,
                    0.4886, -0.0698, 0.8869, 0.9613, 0.515, -0.1117, 1.309, 1.4835, 0.8727]),
    "wt": np.array([1.5647, 0.1745, 0.4508, 0.5816, 0.8724, 0.0349, 1.0472, 1.5708, 0.8727, 0.0052, 1.2217, 1.7453,
                    0.9599, -0.0349, 1.309, 1.8326, 1.0472, -0.0559, 1.3963, 1.8326, 1.0472]),
}
# (the fitted postures are printed to 4 decimals: one at a limit may round past it by 1e-5 rad)
CLOSED_POSTURES: dict[str, np.ndarray] = {**GRASP_CLOSED_POSTURES,
                                          **{code: _within_limits(q) for code, q in FITTED_CLOSED_POSTURES.items()}}
# The target fits (the same benchmark: eq. 1's pose, cleared, for wc and rp; rc's disk moved 10 mm along its axis
# and wt's card (0, 8, -10) mm in T first, which gives each a way in past the thumb; wh's cylinder and wp's bar moved
# to their seats against the palm, 2 mm out of it; none of the SVH's offsets and seats, fitted on that hand).
TARGET_FITS: dict[str, TargetFit] = {"wc": TargetFit(), "rc": TargetFit(offset_T=(0.0, 0.0, -0.01)), "rp": TargetFit(),
                                     "wh": TargetFit(offset_T=(0.0064, -0.0731, 0.0214)),
                                     "wp": TargetFit(offset_T=(-0.0046, -0.0578, 0.01)),
                                     "wt": TargetFit(offset_T=(0.0, 0.008, -0.01))}

# The palm as the target refinement models it: the SDF's palm box, its faces half its thickness in
# front of the keypoint plane, its radial side one index radius past the index MCP, from the
# wrist to the index MCP.
PALM = PalmGeometry(
    depth=PALM_THICKNESS / 2,
    finger_radius=FINGER_RADII["index"],
    radial_extent=FINGER_RADII["index"],
    edge_length=float(human_hand.BASE_POINT_RATIOS[1, 1] * human_hand.REFERENCE_HAND_LENGTH_M),
    edge_depth=PALM_THICKNESS / 2,
    edge_radius=0.001,
)

# The retargeting's weights: the Schunk receiver's, not refitted for this hand
# (benchmarks/photo_retarget.py --receiver human_right measures them here).
RETARGET_TUNING = schunk_svh.RETARGET_TUNING

RECEIVER = Receiver(
    name="human_right",
    model_name=MODEL_NAME,
    sdf=SDF_FILE,
    actuated_joints=ACTUATED_JOINTS,
    joint_limits=JOINT_LIMITS,
    coupled_joints={},
    fingertip_frames=FINGERTIP_FRAMES,
    pd_kp=PD_KP,
    pd_kd=PD_KD,
    waiting_postures=WAITING_POSTURES,
    closed_postures=CLOSED_POSTURES,
    opposition_joint="thumb_azimuth",
    spread_joint="index_abduction",
    flexion_joints=tuple(j for j in ACTUATED_JOINTS if j.endswith(("_mcp", "_pip", "_dip", "_ip"))),
    palm=PALM,
    retarget_tuning=RETARGET_TUNING,
    target_fits=TARGET_FITS,
    skin_hue_range=(4, 28),
)
