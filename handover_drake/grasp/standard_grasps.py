"""One standard grasp per topology (paper §2.1, Fig. 3): selection, storage, drawing.

Criterion: among the poses of a topology that the classifier assigns to it with
probability >= ``min_probability`` (unambiguous members), the medoid in the classifier's
feature space (``canonical`` preprocessing), i.e. the pose with the smallest summed
distance to all other poses of its class. The medoid is the most typical member and,
unlike a mean pose, is a real hand; the probability gate keeps poses from the "wh"/"rc"
overlap out. Standard grasps are stored in the palm frame (``preprocessing.palm_frame``),
metres, in ``handover_drake/grasp/data/standard_grasps.npz``.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from handover_drake.files import write_atomic_with
from handover_drake.grasp.classifier import GraspClassifier
from handover_drake.grasp.pose_estimation import contact_point, estimate_object_pose
from handover_drake.grasp.preprocessing import palm_frame, preprocess
from handover_drake.hand.keypoints import BONES, FINGERTIPS
from handover_drake.hand.topologies import TOPOLOGIES, get_topology

DEFAULT_STANDARD_GRASPS_PATH: Path = Path(__file__).resolve().parent / "data" / "standard_grasps.npz"


def select_standard_grasps(keypoints: np.ndarray, labels: np.ndarray, classifier: GraspClassifier,
                           min_probability: float = 0.95) -> dict[str, np.ndarray]:
    """{code: keypoints (21, 3) in the palm frame} chosen by the criterion of the module doc."""
    _, probabilities = classifier.predict_indices(keypoints)
    features = preprocess(keypoints, "canonical")
    chosen = {}
    for index, code in enumerate(TOPOLOGIES):
        members = np.flatnonzero((labels == index) & (probabilities[:, index] >= min_probability))
        if members.size == 0:
            raise ValueError(f"no pose of topology {code!r} reaches probability {min_probability}")
        f = features[members]
        medoid = members[np.argmin(np.linalg.norm(f[:, None] - f[None], axis=-1).sum(axis=1))]
        R_WP, p_WP = palm_frame(keypoints[medoid])
        chosen[code] = (keypoints[medoid] - p_WP) @ R_WP
    return chosen


def save_standard_grasps(grasps: dict[str, np.ndarray], path: str | os.PathLike = DEFAULT_STANDARD_GRASPS_PATH) -> Path:
    return write_atomic_with(path, lambda tmp: np.savez(tmp, **grasps))


def load_standard_grasps(path: str | os.PathLike = DEFAULT_STANDARD_GRASPS_PATH) -> dict[str, np.ndarray]:
    """{code: keypoints (21, 3)} for all six topologies; clear errors on a missing or bad file."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"standard grasps file not found: {path}")
    try:
        with np.load(path) as data:
            grasps = {code: np.array(data[code], dtype=float) for code in TOPOLOGIES}
    except (KeyError, OSError, ValueError) as error:
        raise ValueError(f"corrupt standard grasps file {path}: {error}") from error
    for code, k in grasps.items():
        if k.shape != (21, 3):
            raise ValueError(f"standard grasp {code!r} in {path} has shape {k.shape}, expected (21, 3)")
    return grasps


def draw_standard_grasps(grasps: dict[str, np.ndarray], path: str | os.PathLike) -> Path:
    """A Fig. 3-like PNG: skeletons, key points p_t, p_c, p_s, p_e in green, the object axis dotted orange."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(12, 7.5))
    for i, code in enumerate(TOPOLOGIES):
        k = grasps[code]
        topology = get_topology(code)
        ax = fig.add_subplot(2, 3, i + 1, projection="3d")
        for parent, child in BONES:
            ax.plot(*k[[parent, child]].T, color="0.35", lw=2)
        ax.scatter(*k.T, color="0.2", s=8)
        start, end = topology.axis_indices
        key = np.array([k[FINGERTIPS["thumb"]], contact_point(k, code), k[start], k[end]])
        ax.scatter(*key.T, color="limegreen", s=60, edgecolor="darkgreen", depthshade=False)
        X_PT = estimate_object_pose(k, code)
        p_m, z = X_PT.translation(), X_PT.rotation().matrix()[:, 2]
        line = np.array([p_m - 0.06 * z, p_m + 0.06 * z])
        ax.plot(*line.T, color="darkorange", ls=":", lw=3)
        ax.scatter(*p_m, color="darkorange", s=40)
        ax.set_title(f"{code}: {topology.name}", fontsize=10)
        centre, half = k.mean(axis=0), 0.11
        ax.set(xlim=(centre[0] - half, centre[0] + half), ylim=(centre[1] - half, centre[1] + half),
               zlim=(centre[2] - half, centre[2] + half))
        ax.set_box_aspect((1, 1, 1))
        ax.view_init(elev=20, azim=35, roll=0)
        ax.tick_params(labelsize=6)
    fig.suptitle("Standard grasps (palm frame, m): key points p_t, p_c, p_s, p_e in green, object axis orange")
    fig.tight_layout()
    try:
        return write_atomic_with(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    finally:
        plt.close(fig)


def main() -> None:
    """Select from a fresh paper-size data set with the shipped model, store, draw into docs/figures."""
    from handover_drake.grasp.training.dataset import make_dataset

    dataset = make_dataset(100, 10, seed=0)
    grasps = select_standard_grasps(dataset.keypoints, dataset.labels, GraspClassifier.load_default())
    print(f"wrote {save_standard_grasps(grasps)}")
    print(f"wrote {draw_standard_grasps(grasps, Path('docs/figures/standard_grasps.png'))}")


if __name__ == "__main__":
    main()
