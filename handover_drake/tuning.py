"""Every fitted constant of the package shared by the topologies, each with where it was chosen
(a topology's own fitted values are fields of its record, ``hand.topologies``).

A constant here was chosen by measurement, not derived from a model or the paper. Each
line says on which receivers (trial seeds ``seed + 1000 * topology index + i``, see
``trials.seeds``) and with which command. Seeds below ``trials.seeds.TEST_SEED_START``
are the validation range: everything here was chosen there; the test range above it is
for reporting only. Lengths in metres, angles in radians, offsets in the target frame T
(+x the receiver's palm normal, +z the object's axis). The constants of one receiver hand
(its palm, its retargeting weights) live in its module under ``hand.receivers``.
"""

from __future__ import annotations

# --- How the AR10 holds and presents each object (station.object_holds) ---------------------
# Each object's hold and presenting wrist are fields of its topology (hand.topologies). The
# object 4 cm beyond the grasp frame: the search of the holds' rotations (offsets 0, 2, 4 cm).
HOLD_OFFSET_GO = (0.0, 0.04, 0.0)

# --- The way in (grasp.target_refinement.approach_direction, control.servos) -----------------
# The direction each object comes in from is a field of its topology (hand.topologies).
# The pre-approach point lies this far back along the approach direction: from 0.10 m the
# corridor servo's way to the card's point swept the AR10's palm through the index in 16 of the
# validation receivers' 100 wt trials (seeds 5000-5099, kinematic), from 0.15 m in none.
PRE_APPROACH_DISTANCE = 0.15
CORRIDOR_RADIUS = 0.01  # the corridor servo's corridor around the approach line, same trials
# The straight-line servo's gain: the arm covers half the way to its command per step, and gain 1
# overshot (dynamic, hydroelastic, trials 0-11 of each topology: 31 % success; gain 0.5: 50 %).
SERVO_GAIN = 0.5

# --- The kinematic fidelity (rl.envs.kinematic) ---------------------------------------------
# The share of the way to its commanded pose the kinematic arm covers per step, matched to the
# dynamic fidelity's step response (constant full-speed action: 5.1, 12.9, 22.1, 31.1, 41.1 mm
# after 1..5 steps there, 5, 12.5, 21.3, 30.6, 40.3 mm with 0.5).
KINEMATIC_ARM_RESPONSE = 0.5

# --- Targets (grasp.target_refinement) --------------------------------------------------------
# Each topology's offset from eq. 1's point, seat gap and seat tilt are fields of its record
# (hand.topologies).
# How far a blocked target may move: back along the approach (max shift) and across it (lateral
# reach): benchmarks/closing_tolerance.py --receivers 100 --offsets 0 3 --lateral-reach 0 8 on the
# validation receivers whose targets the reach changes (held 13 of 32 without, 25 of 32 with it).
MAX_SHIFT = 0.03
LATERAL_REACH = 0.008
# seat_in_palm's reach into the palm, its tilt step and margin (the wh and wp seats' search)
SEAT_DEPTH = 0.03
TILT_STEP_DEG = 5.0
SEAT_MARGIN = 0.001

# --- The closing check (evaluation) -----------------------------------------------------------
# The receiver's hand closes once the object is this near its target (the last stage of the
# authors' placement, 3 mm): a card 0 / 4 / 8 mm back along its approach held 12 / 3 / 0 of 12
# (benchmarks/closing_tolerance.py --topologies wt --offsets 0 4 8, seeds 5500-5511).
CLOSING_GATE = 0.003

# --- The grasp gate (grasp.training.gate_training) ---------------------------------------------
# The logistic regression's L2 penalty and the synthetic hands' total weight (times the real
# hands'): the grid 1 / 10 / 30 x 0 / 1 / 3, leave-one-source-out on the labelled real photos
# with the threshold nested in each fold (`python -m handover_drake.grasp.training.gate_training
# --sweep`): the most none hands uncertain with <= 10 % of the grasp hands (54 % of 13 and 10 % of 41
# at 30 x 1 and 30 x 3; the lighter synthetic weight taken).
GATE_L2: float = 30.0
GATE_SYNTHETIC_WEIGHT: float = 1.0

# m: how far back from a regrasp's new target the held object goes, on the clearest way in, before going
# in (rl.envs.moving_receiver; HandoverEnvConfig.regrasp_way_in): of 0, 30, 40, 50, 60, 70, 100 mm on the
# validation regrasp trials (20 x 6, shipped_following, behind the 1 mm shield), the most arrived
# (85 %; 0 mm: 61 %) and the most mixed successes (98.3 %, of 0 / 30 / 50 mm): benchmarks/motion_failures.py
# --way-in (docs/results/receiver_motion.md, "The way in")
REGRASP_WAY_IN = 0.05
