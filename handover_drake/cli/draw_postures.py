"""Draws a receiver hand's posture templates, one per topology (21-keypoint skeletons, 3D).

``python -m handover_drake.cli.draw_postures [--receiver NAME] [--out docs/figures/NAME_postures.png]``
One panel per topology: the waiting skeleton (solid, one colour per finger), the closed one (thin, dashed) and
the topology's object (wireframe) at its target pose, all in the hand's base_link frame.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from pydrake.geometry import Box, Cylinder, Sphere  # noqa: E402

from handover_drake.files import write_atomic_with  # noqa: E402
from handover_drake.grasp import TOPOLOGIES, get_topology  # noqa: E402
from handover_drake.grasp.object_symmetry import object_shape  # noqa: E402
from handover_drake.grasp.pose_estimation import estimate_object_pose  # noqa: E402
from handover_drake.hand.keypoints import BONES, FINGER_CHAINS, WRIST  # noqa: E402
from handover_drake.hand.receivers import DEFAULT_RECEIVER, RECEIVERS, get_receiver  # noqa: E402

FINGER_COLOURS = {"thumb": "tab:red", "index": "tab:orange", "middle": "tab:green", "ring": "tab:purple",
                  "little": "tab:brown"}


def shape_wireframe(shape, n: int = 16) -> list[np.ndarray]:
    """Polylines (each (k, 3)) outlining ``shape`` in its own frame."""
    u = np.linspace(0.0, 2.0 * np.pi, 2 * n + 1)
    lines = []
    if isinstance(shape, Sphere):
        r = shape.radius()
        for a in np.linspace(0.0, np.pi, n // 2, endpoint=False):
            lines.append(np.column_stack([r * np.cos(u) * np.cos(a), r * np.cos(u) * np.sin(a), r * np.sin(u)]))
        for h in np.linspace(-0.8, 0.8, 5):
            lines.append(np.column_stack([r * np.sqrt(1 - h * h) * np.cos(u), r * np.sqrt(1 - h * h) * np.sin(u),
                                          np.full_like(u, r * h)]))
    elif isinstance(shape, Cylinder):
        r, half = shape.radius(), shape.length() / 2
        for zc in (-half, half):
            lines.append(np.column_stack([r * np.cos(u), r * np.sin(u), np.full_like(u, zc)]))
        for a in np.linspace(0.0, 2.0 * np.pi, 8, endpoint=False):
            lines.append(np.array([[r * np.cos(a), r * np.sin(a), -half], [r * np.cos(a), r * np.sin(a), half]]))
    elif isinstance(shape, Box):
        h = np.array([shape.width(), shape.depth(), shape.height()]) / 2
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h
        for i in range(8):
            for j in range(i + 1, 8):
                if np.sum(corners[i] != corners[j]) == 1:
                    lines.append(corners[[i, j]])
    else:
        raise ValueError(f"cannot draw shape {type(shape).__name__}")
    return lines


def draw(out: Path, receiver: str = DEFAULT_RECEIVER) -> None:
    hand = get_receiver(receiver)
    kinematics = hand.kinematics()
    fig = plt.figure(figsize=(15, 10))
    for panel, code in enumerate(TOPOLOGIES, start=1):
        topology = get_topology(code)
        ax = fig.add_subplot(2, 3, panel, projection="3d")
        p_wait = kinematics.keypoints(hand.waiting_postures[code])
        p_closed = kinematics.keypoints(hand.closed_postures[code])
        X_BO = estimate_object_pose(p_wait, code)
        for line in shape_wireframe(object_shape(topology.object_name)):
            p = X_BO.multiply(line.T).T
            ax.plot(p[:, 0], p[:, 1], p[:, 2], color="tab:blue", lw=0.6, alpha=0.6)
        for a, b in BONES:
            ax.plot(*p_closed[[a, b]].T, color="grey", lw=1.0, ls="--")
        for finger, colour in FINGER_COLOURS.items():
            chain = (WRIST,) + FINGER_CHAINS[finger]
            ax.plot(*p_wait[list(chain)].T, color=colour, lw=2.5, label=finger if panel == 1 else None)
        ax.scatter(*p_wait.T, color="black", s=8)
        ax.set_title(f"{code}: {topology.name}\nobject: {topology.object_name}", fontsize=11)
        centre = np.array([-0.02, 0.04, 0.12])
        for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre):
            setter(c - 0.1, c + 0.1)
        ax.set_box_aspect((1, 1, 1))
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y: palm normal")
        ax.set_zlabel("z: fingers")
        ax.view_init(elev=20, azim=60)
    fig.legend(loc="lower center", ncol=5, title="waiting posture (closed: grey dashed; object at its target: blue)")
    fig.suptitle(f"receiver {receiver}: postures, seen from the palm side (base_link frame)", fontsize=13)
    fig.tight_layout(rect=(0, 0.06, 1, 0.97))
    try:
        write_atomic_with(out, lambda tmp: fig.savefig(tmp, dpi=110))
    finally:
        plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--receiver", choices=RECEIVERS, default=DEFAULT_RECEIVER)
    parser.add_argument("--out", type=Path, help="the PNG (default docs/figures/RECEIVER_postures.png)")
    args = parser.parse_args(argv)
    args.out = args.out or Path(f"docs/figures/{args.receiver}_postures.png")
    draw(args.out, args.receiver)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
