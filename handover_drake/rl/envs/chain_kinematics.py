"""Forward kinematics and Jacobians of a MultibodyPlant's revolute chain for many joint
vectors at once, in numpy: what the batched kinematic env asks of the Sawyer control plant.

``ChainKinematics(plant)`` reads from the plant (finalized, revolute and weld joints only,
one position per revolute joint) each joint's fixed frames and axis. ``body_poses(q)``
(q: (N, n) joint positions) gives every body's world pose as Drake composes it,
X_WC = X_WP X_PF X_FM(q) X_MC; ``frame_pose_and_jacobian`` a frame's pose and the
spatial-velocity Jacobian of its origin, expressed in world, as
``CalcJacobianSpatialVelocity(..., kQDot, frame, [0, 0, 0], world, world)`` ((N, 6, n):
angular rows first). tests/test_batched_env.py checks them against the plant.
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import BodyIndex, JointIndex


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _pose(X) -> tuple[np.ndarray, np.ndarray]:
    return X.rotation().matrix(), X.translation()


class ChainKinematics:
    """See the module docstring. ``bodies``: the plant's body names in order of ``body_poses``."""

    def __init__(self, plant: MultibodyPlant):
        self.num_positions = plant.num_positions()
        joints = [plant.get_joint(JointIndex(i)) for i in range(plant.num_joints())]
        by_child = {}
        for joint in joints:
            if joint.type_name() not in ("revolute", "weld"):
                raise ValueError(f"ChainKinematics: joint {joint.name()} is {joint.type_name()}, not revolute or weld")
            by_child[joint.child_body().index()] = joint
        # bodies in an order where each comes after its parent (world first)
        # (child index, parent index, R_PF, p_PF, axis or None, its cross-product matrix K and K^2, position index,
        #  R_MC, p_MC)
        self._steps = []
        order = {BodyIndex(0): 0}
        pending = [plant.get_body(BodyIndex(i)).index() for i in range(1, plant.num_bodies())]
        while pending:
            progressed = False
            for body in list(pending):
                joint = by_child.get(body)
                if joint is None:
                    raise ValueError(f"ChainKinematics: body {plant.get_body(body).name()} has no joint (floating?)")
                parent = joint.parent_body().index()
                if parent not in order:
                    continue
                R_PF, p_PF = _pose(joint.frame_on_parent().GetFixedPoseInBodyFrame())
                X_MC = joint.frame_on_child().GetFixedPoseInBodyFrame().inverse()
                if joint.type_name() == "weld":
                    X_PM = joint.frame_on_parent().GetFixedPoseInBodyFrame() @ joint.X_FM()
                    R_PF, p_PF = _pose(X_PM)
                    axis, K, index = None, None, -1
                else:
                    axis, index = np.asarray(joint.revolute_axis(), dtype=float), joint.position_start()
                    K = _skew(axis)
                self._steps.append((len(order), order[parent], R_PF, p_PF, axis, K, None if K is None else K @ K, index,
                                    *_pose(X_MC)))
                order[body] = len(order)
                pending.remove(body)
                progressed = True
            if not progressed:
                raise ValueError("ChainKinematics: the plant's joints do not form a tree from the world")
        self._order = order
        # the bodies joined to the world by welds alone have constant poses, and a revolute joint on
        # one a constant frame F: both made once ({slot: (R, p)}; {child slot: (R_WF, p_WF, R_WF K,
        # R_WF K^2, the axis in world)})
        self._fixed = {0: (np.eye(3), np.zeros(3))}
        self._fixed_frames = {}
        for child, parent, R_PF, p_PF, axis, K, K2, _, R_MC, p_MC in self._steps:
            if parent in self._fixed:
                R_P, p_P = self._fixed[parent]
                R_WF, p_WF = R_P @ R_PF, p_P + R_P @ p_PF
                if axis is None:
                    self._fixed[child] = (R_WF @ R_MC, p_WF + R_WF @ p_MC)
                else:
                    self._fixed_frames[child] = (R_WF, p_WF, R_WF @ K, R_WF @ K2, R_WF @ axis)
        self.bodies = [None] * len(order)
        for body, slot in order.items():
            self.bodies[slot] = plant.get_body(body).name()

    def body_poses(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, list]:
        """(R (N, B, 3, 3), p (N, B, 3), joint axes): every body's world pose at ``q`` (N, n),
        in ``bodies`` order, and per revolute joint (body slot, world axis (N, 3), world
        origin (N, 3))."""
        n = len(q)
        R = np.empty((len(self._order), n, 3, 3))  # body-major: each body's block contiguous
        p = np.empty((len(self._order), n, 3))
        R[0], p[0] = np.eye(3), 0.0
        axes = []
        for child, parent, R_PF, p_PF, axis, K, K2, index, R_MC, p_MC in self._steps:
            if child in self._fixed:
                R[child], p[child] = self._fixed[child]
                continue
            if child in self._fixed_frames:  # Rodrigues (below) with a constant R_WF
                R_WF, p_WF, R_WFK, R_WFK2, axis_W = self._fixed_frames[child]
                angle = q[:, index, None, None]
                R_WM = R_WF + np.sin(angle) * R_WFK + (1.0 - np.cos(angle)) * R_WFK2
                axes.append((child, np.broadcast_to(axis_W, (n, 3)), np.broadcast_to(p_WF, (n, 3)), index))
                R_M = R_WM.reshape(3 * n, 3)
                R[child] = (R_M @ R_MC).reshape(n, 3, 3)
                p[child] = p_WF + (R_M @ p_MC).reshape(n, 3)
                continue
            R_P = R[parent].reshape(3 * n, 3)  # products with a constant matrix as one matrix product
            R_WF = (R_P @ R_PF).reshape(n, 3, 3)
            p_WF = p[parent] + (R_P @ p_PF).reshape(n, 3)
            if axis is None:
                R_WM = R_WF
            else:  # Rodrigues: R_WF (I + sin K + (1 - cos) K^2), K the axis' cross-product matrix
                R_F = R_WF.reshape(3 * n, 3)
                angle = q[:, index, None, None]
                R_WM = (R_WF + np.sin(angle) * (R_F @ K).reshape(n, 3, 3)
                        + (1.0 - np.cos(angle)) * (R_F @ K2).reshape(n, 3, 3))
                axes.append((child, (R_F @ axis).reshape(n, 3), p_WF, index))
            R_M = R_WM.reshape(3 * n, 3)
            R[child] = (R_M @ R_MC).reshape(n, 3, 3)
            p[child] = p_WF + (R_M @ p_MC).reshape(n, 3)
        return np.swapaxes(R, 0, 1), np.swapaxes(p, 0, 1), axes

    def frame_offset(self, plant: MultibodyPlant, frame_name: str) -> tuple[str, np.ndarray, np.ndarray]:
        """(body name, R_BF, p_BF): where the frame ``frame_name`` of ``plant`` (this chain's
        plant or one with the same bodies and another frame on them) sits on its body."""
        frame = plant.GetFrameByName(frame_name)
        return (frame.body().name(), *_pose(frame.GetFixedPoseInBodyFrame()))

    def frame_pose_and_jacobian(self, poses, body: str, R_BF: np.ndarray, p_BF: np.ndarray,
                                jacobian: bool = True):
        """(R_WF (N, 3, 3), p_WF (N, 3), J (N, 6, n) or None) of the frame F at (``R_BF``,
        ``p_BF``: (3, 3), (3,) or one per row) on ``body``, from ``poses`` (``body_poses``'
        output at q): its pose and the Jacobian of its origin's spatial velocity in world
        (module docstring)."""
        R, p, axes = poses
        slot = self.bodies.index(body)
        R_WF = R[:, slot] @ R_BF
        p_WF = p[:, slot] + (R[:, slot] @ p_BF[..., None])[..., 0]
        if not jacobian:
            return R_WF, p_WF, None
        J = np.zeros((len(R), 6, self.num_positions))
        ancestors = self._ancestors(slot)
        for child, axis, origin, index in axes:
            if child in ancestors:
                J[:, :3, index] = axis
                r = p_WF - origin
                J[:, 3, index] = axis[:, 1] * r[:, 2] - axis[:, 2] * r[:, 1]
                J[:, 4, index] = axis[:, 2] * r[:, 0] - axis[:, 0] * r[:, 2]
                J[:, 5, index] = axis[:, 0] * r[:, 1] - axis[:, 1] * r[:, 0]
        return R_WF, p_WF, J

    def _ancestors(self, slot: int) -> set:
        parents = {child: parent for child, parent, *_ in self._steps}
        chain = {slot}
        while slot in parents:
            slot = parents[slot]
            chain.add(slot)
        return chain
