"""``BatchedHandoverEnv``: N episodes of the kinematic fidelity stepped together as numpy
arrays, a stable-baselines3 ``VecEnv`` (``make_batched_env``, named ``HandoverDrakeBatched``).

Each of its N slots is the single env ``HandoverDrake-v0`` (kinematic, ``gym.make`` with
its ``TimeLimit`` and ``TimeoutStatus``) in a ``DummyVecEnv``: the same draws from the same
per-slot seeds, actions, observations, eq. 2 reward, touching test, ``info`` and statuses.
What is constant over an episode is set up with Drake, as the single env does it: the
episode's draw and start (``HandoverEnv.start_episode``: the receiver's posture, the
target, the clipped start joints, a curriculum start's IK, the redraws), on one
``KinematicHandover`` per topology shared by the slots. The step is numpy over all slots
at once: ``integrate_twist``, the pose interpolation and the two chord iterations of the
damped-least-squares IK (``rl.envs.kinematic``) with the Sawyer control plant's forward
kinematics and Jacobian in numpy (``chain_kinematics``), the relative pose, reward and status.

The touching test is the single env's SceneGraph query (``KinematicHandover.contact_count``,
the station posed at the slot's state), run only for the slots where it can find
something: the collision geometries of the receiver and of the robot and object (read
from the SceneGraph's inspector) are held in rounded boxes and bounding spheres
(``collision_bounds``), and a slot none of whose pairs can come within the query's reach
(0, or ``touch_margin`` for the AR10 and the object) by the spheres or, for the pairs
whose spheres do, by ``collision_bounds.distance_lower_bounds`` has no contact, which the
query would confirm.

Finished episodes restart inside the batch (SB3's convention: ``terminal_observation`` in
the slot's ``info``, ``TimeLimit.truncated`` on a truncation; the first observation of the
next episode in the returned observations). ``seed(s)`` seeds the next ``reset`` with s,
s + 1, ... per slot, as ``DummyVecEnv``; later episodes continue each slot's generator.
Not supported (ValueError): the dynamic fidelity, the clearance shield, a moving receiver
(``motion``) and the observation ``pose_velocity``.
"""

from __future__ import annotations

import numpy as np
import torch
from gymnasium.utils import seeding
from pydrake.math import RigidTransform, RotationMatrix
from stable_baselines3.common.vec_env import VecEnv

from handover_drake.control.handover_observation import observation_of_relative_pose
from handover_drake.control.twist_command import ACTION_SIZE
from handover_drake.geometry import ORIENTATION_TOLERANCE, POSITION_TOLERANCE
from handover_drake.rl.env_config import HandoverEnvConfig
from handover_drake.rl.envs import array_rotations as rot
from handover_drake.rl.envs.chain_kinematics import ChainKinematics
from handover_drake.rl.envs.collision_bounds import bounding_radius, distance_lower_bounds, rounded_box
from handover_drake.rl.envs.handover_env import START_ATTEMPTS, HandoverEnv
from handover_drake.rl.envs.kinematic import IK_DAMPING, IK_ITERATIONS, IK_TOLERANCE
from handover_drake.rl.envs.registration import BATCHED_ENV_ID, MAX_EPISODE_STEPS
from handover_drake.station.contacts import collision_geometries
from handover_drake.trials.outcome import Status

HELD_FRAME = "held_object"
_REACH_SLACK = 1e-6  # m: added to the bounds' reach, against rounding


class _Geometries:
    """One topology's collision geometries as rounded boxes (``collision_bounds``) with their
    bounding spheres: the Sawyer's on its bodies (``sawyer_bodies`` chain slots, poses in
    them), the AR10's and the object's in the held frame, and the receiver's in world (this
    episode's posture: ``receiver_poses``)."""

    def __init__(self, backend, chain: ChainKinematics):
        plant, handles = backend.station.plant(), backend.station.handles
        context = backend.station_context
        plant_context = plant.GetMyContextFromRoot(context)
        query = backend.station.GetOutputPort("query_object").Eval(context)
        inspector = query.inspector()

        def shapes(geometries):
            shapes = [inspector.GetShape(g) for g in geometries]
            boxes = [rounded_box(shape) for shape in shapes]
            return (np.array([b[0] for b in boxes]), np.array([b[1] for b in boxes]),
                    np.array([bounding_radius(shape) for shape in shapes]))

        def ordered(instances):
            return sorted(collision_geometries(plant, instances), key=lambda g: g.get_value())

        self.receiver = ordered([handles.receiver])
        self.receiver_half, self.receiver_rounding, self.receiver_radii = shapes(self.receiver)
        # each receiver geometry's body (an index into receiver_bodies) and its pose on it
        self._plant = plant
        receiver_bodies = [plant.GetBodyFromFrameId(inspector.GetFrameId(g)) for g in self.receiver]
        self.receiver_bodies = list({body.index(): body for body in receiver_bodies}.values())
        slot_of = {body.index(): k for k, body in enumerate(self.receiver_bodies)}
        self._receiver_body_of = np.array([slot_of[body.index()] for body in receiver_bodies])
        X_BG = [plant.EvalBodyPoseInWorld(plant_context, body).inverse() @ query.GetPoseInWorld(g)
                for body, g in zip(receiver_bodies, self.receiver)]
        self._receiver_R_BG = np.array([X.rotation().matrix() for X in X_BG])
        self._receiver_p_BG = np.array([X.translation() for X in X_BG])
        sawyer = ordered([handles.sawyer])
        self.sawyer_bodies, rotations, offsets = [], [], []
        for geometry in sawyer:
            body = plant.GetBodyFromFrameId(inspector.GetFrameId(geometry))
            X_BG = plant.EvalBodyPoseInWorld(plant_context, body).inverse() @ query.GetPoseInWorld(geometry)
            self.sawyer_bodies.append(chain.bodies.index(body.name()))
            rotations.append(X_BG.rotation().matrix())
            offsets.append(X_BG.translation())
        self.sawyer_rotations, self.sawyer_offsets = np.array(rotations), np.array(offsets)
        self.sawyer_half, self.sawyer_rounding, self.sawyer_radii = shapes(sawyer)
        held = ordered([handles.ar10, handles.object])
        X_OW = backend.X_WO.inverse()
        X_OG = [X_OW @ query.GetPoseInWorld(g) for g in held]
        self.held_rotations = np.array([X.rotation().matrix() for X in X_OG])
        self.held_offsets = np.array([X.translation() for X in X_OG])
        self.held_half, self.held_rounding, self.held_radii = shapes(held)
        self.held_reach = float((np.linalg.norm(self.held_offsets, axis=1) + self.held_radii).max())

    def receiver_poses(self, backend) -> tuple[np.ndarray, np.ndarray]:
        """(rotations (H, 3, 3), centres (H, 3)) of the receiver's geometries in world now:
        their bodies' poses in the station's plant (no SceneGraph update) times their fixed
        poses on them."""
        plant_context = self._plant.GetMyContextFromRoot(backend.station_context)
        X_WB = np.array([self._plant.EvalBodyPoseInWorld(plant_context, body).GetAsMatrix34()
                         for body in self.receiver_bodies])[self._receiver_body_of]
        R_WB, p_WB = X_WB[:, :, :3], X_WB[:, :, 3]
        return R_WB @ self._receiver_R_BG, p_WB + _apply(R_WB, self._receiver_p_BG)


class BatchedHandoverEnv(VecEnv):
    """See the module docstring. ``n_envs`` slots of the kinematic env of ``config``
    (``HandoverEnvConfig``), episodes of at most ``max_episode_steps``."""

    def __init__(self, n_envs: int, config: HandoverEnvConfig | None = None,
                 max_episode_steps: int = MAX_EPISODE_STEPS):
        config = (config or HandoverEnvConfig()).validated()
        if n_envs < 1 or max_episode_steps < 1:
            raise ValueError(f"batched env: need n_envs >= 1 and max_episode_steps >= 1, got {n_envs}, "
                             f"{max_episode_steps}")
        if config.fidelity != "kinematic":
            raise ValueError(f"batched env: the kinematic fidelity only, got {config.fidelity!r}")
        if config.shield_margin is not None:
            raise ValueError("batched env: the clearance shield (shield_margin) is not supported; "
                             "use HandoverDrake-v0")
        self._env = HandoverEnv(config)  # the single env whose episodes the slots start
        if self._env.motion.kind != "static" or config.motion_mix or config.observation != "pose":
            raise ValueError(f"batched env: a still receiver and the observation 'pose' only, got motion "
                             f"{config.motion_mix or self._env.motion.kind!r} and observation "
                             f"{config.observation!r}; use HandoverDrake-v0")
        self.config = self._env.config
        self.max_episode_steps = int(max_episode_steps)
        super().__init__(n_envs, self._env.observation_space, self._env.action_space)
        first = self._env.backend_for(self._env.topologies[0])
        self._chain = ChainKinematics(first.control_plant)
        self._held = {}  # topology -> (R_BF, p_BF) of the held frame on its body
        self._geometries = {}  # topology -> _Geometries
        self._held_body = None
        self._reach = 0.0 if config.touch_margin is None else float(config.touch_margin)
        n = n_envs
        self._rngs = [None] * n
        self._slot_backend = [None] * n
        self._topology = [""] * n
        self._receiver_positions = [None] * n
        self.q = np.zeros((n, 7))
        self.R_WO, self.p_WO = np.tile(np.eye(3), (n, 1, 1)), np.zeros((n, 3))
        self.R_WD, self.p_WD = self.R_WO.copy(), np.zeros((n, 3))
        self.R_WT, self.p_WT = self.R_WO.copy(), np.zeros((n, 3))
        self._R_BF, self._p_BF = self.R_WO.copy(), np.zeros((n, 3))
        self._J = np.zeros((n, 6, 7))
        # per slot, its episode's geometries (padded to the widest topology: radius -inf)
        self._receiver = _slot_table(n, rotations=(3, 3), centres=(3,), half=(3,), rounding=(), radii=())
        self._held_geometries = _slot_table(n, rotations=(3, 3), offsets=(3,), half=(3,), rounding=(), radii=())
        self._sawyer = None  # the Sawyer's geometries (_Geometries), the same in every topology
        self._receiver_enclosing = (np.zeros((n, 3)), np.zeros(n))  # a sphere around each slot's receiver
        self._held_reach = np.zeros(n)  # the radius about the held frame's origin holding the held geometries
        self._contacts_so_far = np.zeros(n, dtype=int)
        self._reached = np.zeros(n, dtype=bool)
        self._elapsed = np.zeros(n, dtype=int)
        self._actions = np.zeros((n, ACTION_SIZE))
        self._q_lower = first.control_plant.GetPositionLowerLimits()
        self._q_upper = first.control_plant.GetPositionUpperLimits()
        self._started = False

    # -- the episodes' set-up (Drake) -------------------------------------------------------
    def _topology_setup(self, topology: str, backend) -> None:
        """The held frame's offset and the collision geometries of ``topology`` (``backend`` posed
        at an episode's start), checked against the backend's control plant."""
        body, R_BF, p_BF = self._chain.frame_offset(backend.control_plant, HELD_FRAME)
        if self._held_body is None:
            self._held_body = body
        if body != self._held_body:
            raise ValueError(f"batched env: the held frame is on {body}, not {self._held_body}")
        self._held[topology] = (R_BF, p_BF)
        q = backend.arm_positions[None]
        R, p, _ = self._chain.frame_pose_and_jacobian(self._chain.body_poses(q), body, R_BF, p_BF, jacobian=False)
        X = backend.X_WO
        if not (np.allclose(R[0], X.rotation().matrix(), atol=1e-9) and np.allclose(p[0], X.translation(), atol=1e-9)):
            raise ValueError(f"batched env: the numpy kinematics of {topology} disagree with its control plant")
        geometries = _Geometries(backend, self._chain)
        if self._sawyer is None:
            self._sawyer = geometries
            self._sawyer_bodies = np.array(geometries.sawyer_bodies)
        self._geometries[topology] = geometries

    def _start(self, slots: np.ndarray, seeds) -> np.ndarray:
        """Starts the next episodes of ``slots`` (each seeded with its ``seeds`` entry unless
        None) and sets their ``reset_infos``; returns their first observations.
        ``HandoverEnv.start_episode`` for all of them at once: each slot draws its start
        (``_draw_start``), the starts' contact counts are taken together (``_contact_counts``:
        Drake's query only where a pair may come within reach), and the slots whose start
        ``HandoverEnv.start_kept`` rejects draw again, up to ``START_ATTEMPTS`` times each."""
        for slot, seed in zip(slots, seeds):
            if seed is not None or self._rngs[slot] is None:
                self._rngs[slot] = seeding.np_random(seed)[0]
        counts = np.zeros(len(slots), dtype=int)
        drawing = np.arange(len(slots))  # the places in slots that draw (again)
        for _ in range(START_ATTEMPTS):
            drawn = slots[drawing]
            room = [self._draw_start(slot) for slot in drawn.tolist()]
            R, p, _ = self._chain.body_poses(self.q[drawn])
            counts[drawing] = self._contact_counts(R, p, drawn)
            kept = np.array([self._env.start_kept(count, has_room)
                             for count, has_room in zip(counts[drawing].tolist(), room)])
            drawing = drawing[~kept]
            if not len(drawing):
                break
        self.R_WD[slots], self.p_WD[slots] = self.R_WO[slots], self.p_WO[slots]
        self._J[slots] = self._chain.frame_pose_and_jacobian(self._chain.body_poses(self.q[slots]), self._held_body,
                                                             self._R_BF[slots], self._p_BF[slots])[2]
        self._contacts_so_far[slots] = 0
        self._reached[slots] = False
        self._elapsed[slots] = 0
        observations, _, infos, _ = self._evaluate(slots, counts, np.zeros(len(slots), dtype=bool))
        for slot, info in zip(slots, infos):
            self.reset_infos[slot] = info
        return observations

    def _draw_start(self, slot: int) -> bool:
        """``HandoverEnv.draw_start`` from ``slot``'s generator, recorded as the slot's
        episode; returns whether the receiver has room."""
        env = self._env
        room = env.draw_start(self._rngs[slot])
        backend, topology = env.backend, env.episode.topology
        if topology not in self._geometries:
            self._topology_setup(topology, backend)
        geometries = self._geometries[topology]
        self._slot_backend[slot], self._topology[slot] = backend, topology
        self._receiver_positions[slot] = backend.receiver_positions
        self.q[slot] = backend.arm_positions
        X_WO, X_WT = backend.X_WO, backend.X_WT
        self.R_WO[slot], self.p_WO[slot] = X_WO.rotation().matrix(), X_WO.translation()
        self.R_WT[slot], self.p_WT[slot] = X_WT.rotation().matrix(), X_WT.translation()
        self._R_BF[slot], self._p_BF[slot] = self._held[topology]
        _set_row(self._held_geometries, slot, rotations=geometries.held_rotations,
                 offsets=geometries.held_offsets, half=geometries.held_half, rounding=geometries.held_rounding,
                 radii=geometries.held_radii)
        rotations, centres = geometries.receiver_poses(backend)
        _set_row(self._receiver, slot, rotations=rotations, centres=centres, half=geometries.receiver_half,
                 rounding=geometries.receiver_rounding, radii=geometries.receiver_radii)
        self._receiver_enclosing[0][slot], self._receiver_enclosing[1][slot] = _enclosing_sphere(
            centres, geometries.receiver_radii)
        self._held_reach[slot] = geometries.held_reach
        return room

    # -- VecEnv --------------------------------------------------------------------------------
    def reset(self):
        observations = self._start(np.arange(self.num_envs), self._seeds)
        self._reset_seeds()
        self._reset_options()
        self._started = True
        return observations

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions, dtype=float).reshape(self.num_envs, -1)

    def step_wait(self):
        if not self._started:
            raise RuntimeError("BatchedHandoverEnv.step called before reset")
        a = np.minimum(np.maximum(self._actions, -1.0), 1.0)
        if a.shape[1] != ACTION_SIZE or not np.isfinite(a).all():
            raise ValueError(f"actions must be {self.num_envs} x {ACTION_SIZE} finite numbers, got {self._actions!r}")
        self._integrate_twist(a)
        solver_failure = self._move_arm()
        everyone = np.arange(self.num_envs)
        counts = self._contact_counts(*self._poses[:2], query=~solver_failure)
        self._elapsed += 1
        observations, rewards, infos, statuses = self._evaluate(everyone, counts, solver_failure)
        terminated = np.zeros(self.num_envs, dtype=bool)
        if self.config.terminate_on_success:
            terminated |= statuses == _SUCCESS
        if self.config.terminate_on_contact:
            terminated |= statuses == _CONTACT
        time_up = self._elapsed >= self.max_episode_steps
        truncated = solver_failure | time_up
        dones = terminated | truncated
        for info, cut in zip(infos, (truncated & ~terminated).tolist()):
            info["TimeLimit.truncated"] = cut
        ended = np.flatnonzero(dones)
        for slot in ended:
            info = infos[slot]
            if truncated[slot] and info["status"] == Status.IN_PROGRESS:
                info["status"] = Status.FAILURE_TIMEOUT
            info["terminal_observation"] = observations[slot].copy()
        if len(ended):
            observations[ended] = self._start(ended, [None] * len(ended))
        return observations, rewards, dones, infos

    def close(self) -> None:
        self._env.close()

    def get_attr(self, attr_name: str, indices=None) -> list:
        """The single env's attribute (every slot's, since they share it)."""
        return [getattr(self._env, attr_name) for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value, indices=None) -> None:
        raise AttributeError(f"BatchedHandoverEnv: its slots share one env; cannot set {attr_name!r} per slot")

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list:
        return [getattr(self._env, method_name)(*method_args, **method_kwargs) for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list:
        return [False for _ in self._indices(indices)]

    def _indices(self, indices) -> list:
        if indices is None:
            return list(range(self.num_envs))
        return [indices] if isinstance(indices, int) else list(indices)

    # -- the step (numpy) ----------------------------------------------------------------------
    def _integrate_twist(self, a: np.ndarray) -> None:
        """``twist_command.integrate_twist`` on every slot."""
        scales = self._env.scales
        offset_T = self.p_WO - self.p_WT
        distance = np.sqrt(np.einsum("ij,ij->i", offset_T, offset_T))
        if scales.slowdown_radius == 0:
            translation = np.full(self.num_envs, scales.translation)
        else:
            translation = scales.translation * np.minimum(1.0, np.maximum(distance / scales.slowdown_radius,
                                                                          scales.slowest))
        p_WD = self.p_WD + _apply(self.R_WT, translation[:, None] * a[:, :3])
        R_WD = rot.rotation_from_vector(_apply(self.R_WT, scales.rotation * a[:, 3:])) @ self.R_WD
        lead_p, lead_r = scales.max_lead * translation, scales.max_lead * scales.rotation
        offset = p_WD - self.p_WO
        lead = np.sqrt(np.einsum("ij,ij->i", offset, offset))
        far = lead > lead_p
        p_WD[far] = self.p_WO[far] + offset[far] * (lead_p[far] / lead[far])[:, None]
        angle, axis = rot.angle_axis(_transpose(self.R_WO) @ R_WD)
        turned = angle > lead_r
        if turned.any():
            R_WD[turned] = self.R_WO[turned] @ rot.rotation_about(axis[turned], np.full(turned.sum(), lead_r))
        self.R_WD, self.p_WD = R_WD, p_WD

    def _move_arm(self) -> np.ndarray:
        """``KinematicHandover.move_arm_toward`` of the interpolated pose (``IK_ITERATIONS``
        chord iterations) on every slot; returns which slots' IK failed (non-finite joints:
        those keep their arm)."""
        response = self.config.arm_response
        angle, axis = rot.angle_axis(_transpose(self.R_WO) @ self.R_WD)
        R_goal = self.R_WO @ rot.rotation_about(axis, response * angle)
        p_goal = self.p_WO + response * (self.p_WD - self.p_WO)
        q, R_WO, p_WO = self.q.copy(), self.R_WO.copy(), self.p_WO.copy()
        J = self._J
        # torch's batched inverse: less overhead per small matrix than numpy's
        J_pinv = _transpose(J) @ torch.linalg.inv(torch.from_numpy(J @ _transpose(J) + IK_DAMPING * np.eye(6))).numpy()
        active = np.ones(self.num_envs, dtype=bool)
        poses = None
        for _ in range(IK_ITERATIONS):
            error = np.concatenate([rot.rotation_vector(R_goal @ _transpose(R_WO)), p_goal - p_WO], axis=1)
            active &= np.einsum("ij,ij->i", error, error) >= IK_TOLERANCE ** 2
            if not active.any():
                break
            q[active] = np.minimum(np.maximum(q[active] + _apply(J_pinv[active], error[active]), self._q_lower),
                                   self._q_upper)
            poses = self._chain.body_poses(q)
            R, p, _ = self._chain.frame_pose_and_jacobian(poses, self._held_body, self._R_BF, self._p_BF,
                                                          jacobian=False)
            R_WO[active], p_WO[active] = R[active], p[active]
        failed = ~np.isfinite(q).all(axis=1)
        moved = ~failed
        self.q[moved], self.R_WO[moved], self.p_WO[moved] = q[moved], R_WO[moved], p_WO[moved]
        if poses is None or failed.any():
            poses = self._chain.body_poses(self.q)
        self._poses = poses
        self._J = self._chain.frame_pose_and_jacobian(poses, self._held_body, self._R_BF, self._p_BF)[2]
        return failed

    def _contact_counts(self, R: np.ndarray, p: np.ndarray, slots: np.ndarray | None = None,
                        query: np.ndarray | None = None) -> np.ndarray:
        """``KinematicHandover.contact_count`` of each of ``slots`` (indices; None: all) in its
        state now, R, p its Sawyer's body poses (``ChainKinematics.body_poses``), where a pair
        of its geometries may come within reach (module docstring) and ``query`` (a mask of
        slots: None, every one) allows; 0 elsewhere."""
        def rows(array):
            return array if slots is None else array[slots]

        receiver = {name: rows(array) for name, array in self._receiver.items()}
        held = {name: rows(array) for name, array in self._held_geometries.items()}
        sawyer, enclosing = self._sawyer, tuple(rows(array) for array in self._receiver_enclosing)
        R_WO, p_WO = rows(self.R_WO), rows(self.p_WO)
        centre, radius = enclosing
        near = np.zeros(len(p), dtype=bool)
        # the held geometries: the slots whose held ball meets the receiver's enclosing sphere, then
        # each geometry's sphere against it (in the held frame: R_WO^T (c - p_WO) against the offsets)
        gap = centre - p_WO
        held_near = np.flatnonzero(np.einsum("ij,ij->i", gap, gap)
                                   < (rows(self._held_reach) + radius + self._reach + _REACH_SLACK) ** 2)
        reach = self._reach + _REACH_SLACK
        if len(held_near):
            R_near = R_WO[held_near]
            offsets = held["offsets"][held_near] - _apply(_transpose(R_near), gap[held_near])[:, None]
            k, a = np.nonzero(np.einsum("kgi,kgi->kg", offsets, offsets)
                              < np.maximum(held["radii"][held_near] + radius[held_near, None] + reach, 0.0) ** 2)
            slots_a = held_near[k]
            centres = p_WO[slots_a] + _apply(R_near[k], held["offsets"][slots_a, a])
            pairs, a, b = _sphere_pairs(centres, held["radii"][slots_a, a], slots_a, a, receiver, reach)
        if len(held_near) and len(pairs):
            bounds = distance_lower_bounds(centres[pairs], R_WO[slots_a[pairs]] @ held["rotations"][slots_a[pairs], a],
                                           held["half"][slots_a[pairs], a], held["rounding"][slots_a[pairs], a],
                                           *(receiver[name][slots_a[pairs], b]
                                             for name in ("centres", "rotations", "half", "rounding")))
            near[slots_a[pairs[bounds < reach]]] = True
        # the Sawyer's geometries: each one's sphere against the enclosing sphere, then the pairs
        bodies = self._sawyer_bodies
        centres = p[:, bodies] + np.einsum("ngij,gj->ngi", R[:, bodies], sawyer.sawyer_offsets)
        gap = centres - centre[:, None]
        slots_a, a = np.nonzero(np.einsum("ngi,ngi->ng", gap, gap)
                                < np.maximum(sawyer.sawyer_radii + radius[:, None] + _REACH_SLACK, 0.0) ** 2)
        if len(slots_a):
            centres = centres[slots_a, a]
            pairs, a, b = _sphere_pairs(centres, sawyer.sawyer_radii[a], slots_a, a, receiver, _REACH_SLACK)
        if len(slots_a) and len(pairs):
            slots_p = slots_a[pairs]
            bounds = distance_lower_bounds(centres[pairs], R[slots_p, bodies[a]] @ sawyer.sawyer_rotations[a],
                                           sawyer.sawyer_half[a], sawyer.sawyer_rounding[a],
                                           *(receiver[name][slots_p, b]
                                             for name in ("centres", "rotations", "half", "rounding")))
            near[slots_p[bounds < _REACH_SLACK]] = True
        if query is not None:
            near &= query
        counts = np.zeros(len(p), dtype=int)
        everyone = np.arange(len(p)) if slots is None else slots
        for k in np.flatnonzero(near):
            slot = everyone[k]
            backend = self._slot_backend[slot]
            backend.place(self._receiver_positions[slot], self.q[slot],
                          RigidTransform(RotationMatrix(self.R_WO[slot]), self.p_WO[slot]))
            counts[k] = backend.contact_count()
        return counts

    def _evaluate(self, slots: np.ndarray, counts: np.ndarray, solver_failure: np.ndarray):
        """(observations, rewards, infos, statuses) of ``slots`` (``HandoverEnv._evaluate``),
        adding ``counts`` to their contacts so far."""
        R_TW = _transpose(self.R_WT[slots])
        p_TO = _apply(R_TW, self.p_WO[slots]) - _apply(R_TW, self.p_WT[slots])
        r_TO = rot.rotation_vector(R_TW @ self.R_WO[slots])
        distance = np.sqrt(np.einsum("ij,ij->i", p_TO, p_TO))
        self._contacts_so_far[slots] += counts
        within = (distance <= POSITION_TOLERANCE) & (np.abs(r_TO) <= ORIENTATION_TOLERANCE).all(axis=1)
        self._reached[slots] |= within
        touched = self._contacts_so_far[slots] > 0
        statuses = np.where(solver_failure, _SOLVER, np.where(touched, _CONTACT, np.where(within, _SUCCESS,
                                                                                            _IN_PROGRESS)))
        weights = self._env.reward_weights
        rewards = (np.exp(-distance / weights.distance_scale)
                   + np.exp(-np.abs(r_TO) / weights.angle_scale).sum(axis=1) - weights.alpha * counts)
        observations = observation_of_relative_pose(p_TO, r_TO, distance)
        topologies = [self._topology[slot] for slot in slots]
        infos = [{
            "distance": d,
            "orientation_error": r,
            "contact_count": c,
            "contacts_so_far": so_far,
            "topology": topology,
            "reached": reached,
            "solver_failure": failed,
            "target_speed": 0.0,
            "status": _STATUSES[status],
            "is_success": status == _SUCCESS,
        } for d, r, c, so_far, topology, reached, failed, status in zip(
            distance.tolist(), r_TO, counts.tolist(), self._contacts_so_far[slots].tolist(), topologies,
            self._reached[slots].tolist(), solver_failure.tolist(), statuses.tolist())]
        return observations, rewards.astype(np.float32), infos, statuses


_STATUSES = (Status.IN_PROGRESS, Status.SUCCESS, Status.FAILURE_HUMAN_CONTACT, Status.FAILURE_SOLVER)
_IN_PROGRESS, _SUCCESS, _CONTACT, _SOLVER = range(4)


def _transpose(R: np.ndarray) -> np.ndarray:
    return np.swapaxes(R, -1, -2)


def _apply(M: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Each matrix of ``M`` (N, a, b) times the matching vector of ``v`` (N, b) (einsum: for
    small matrices a few times faster than matmul's batched product)."""
    return np.einsum("...ij,...j->...i", M, v)


def _enclosing_sphere(centres: np.ndarray, radii: np.ndarray) -> tuple[np.ndarray, float]:
    """(centre (3,), radius) of a sphere holding the spheres ``centres`` (M, 3), ``radii`` (M,)."""
    centre = centres.mean(axis=0)
    return centre, float((np.linalg.norm(centres - centre, axis=1) + radii).max())


def _sphere_pairs(centres, radii, slots, geometries, receiver: dict, reach: float):
    """(pairs, a, b): the spheres (P, 3), ``radii`` (P,), each of ``geometries`` (P,) of the
    slot ``slots`` (P,), whose distance to one of that slot's receiver spheres b
    (``receiver["centres"]``, ``["radii"]``) is below ``reach``: the indices p into them, with
    geometries[p], and b."""
    gap = centres[:, None] - receiver["centres"][slots]
    reach_b = np.maximum(radii[:, None] + receiver["radii"][slots] + reach, 0.0)
    pairs, b = np.nonzero(np.einsum("pbk,pbk->pb", gap, gap) < reach_b ** 2)
    return pairs, geometries[pairs], b


def _slot_table(n: int, **shapes) -> dict:
    """Arrays (n, 0, *shape) per name: a row per slot, widened by ``_set_row``."""
    return {name: np.zeros((n, 0, *shape)) for name, shape in shapes.items()}


def _set_row(table: dict, slot: int, **values) -> None:
    """Sets ``slot``'s row of each array of ``table`` to ``values`` (widening the table as
    needed), the rest of the row to 0 (radii: -inf, which no bound reaches)."""
    for name, value in values.items():
        array, width = table[name], len(value)
        fill = -np.inf if name == "radii" else 0.0
        if width > array.shape[1]:
            pad = [(0, 0), (0, width - array.shape[1])] + [(0, 0)] * (array.ndim - 2)
            table[name] = array = np.pad(array, pad, constant_values=fill)
        array[slot] = fill
        array[slot, :width] = value


def make_batched_env(config: HandoverEnvConfig | None, n_envs: int,
                     max_episode_steps: int = MAX_EPISODE_STEPS) -> BatchedHandoverEnv:
    """``BATCHED_ENV_ID`` (``HandoverDrakeBatched``): ``n_envs`` slots of the kinematic env of ``config``."""
    return BatchedHandoverEnv(n_envs, config, max_episode_steps)
