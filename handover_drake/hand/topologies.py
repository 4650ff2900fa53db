"""The six grasp topologies, one record each: everything the package knows about a topology.

A ``Topology`` holds its name and class, the key points of its target (paper eq. 1), its
object, its synthetic grasp (``GraspSpec``, for ``grasp.training.synthesis``), how the AR10
holds and presents its object (``station.object_holds``) and the object's way in. What depends
on the receiver hand (its postures per topology, the offset and the seat of its target:
``hand.receivers.TargetFit``) lives with that receiver's model (``hand.receivers``). The fitted values among the
fields say where they were chosen, as ``tuning`` does for the constants shared by all.

Our definition (docs/topologies.md), along Cutkosky's axes. The paper names the six codes
but never expands them. Each topology says which keypoints give p_t and p_c (the
object position p_m = 0.5 (p_t + p_c), paper eq. 1) and which two give the object
axis p_s -> p_e. For "wt" the paper's own rule holds: p_m = 0.5 (thumb tip + index
PIP), axis index PIP -> index MCP.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from handover_drake.hand.keypoints import KEYPOINT_INDEX

_HALF_PI = math.pi / 2


@dataclass(frozen=True)
class GraspSpec:
    """Mean joint parameters of one topology's synthetic human grasp, for a mid-range object
    (``grasp.training.synthesis``).

    ``finger_deg`` (4, 3): MCP, PIP, DIP flexion of index..little; ``spread_deg``: how far
    the fingers fan out; ``thumb_deg`` (3,): thumb azimuth, elevation, roll;
    ``thumb_target``: the two keypoints whose midpoint the thumb opposes; the thumb
    curls until its tip is ``aperture = factor * object size + offset`` (metres) from
    it; ``size_range_m``: the object size range; ``size_flexion_deg``: how much more the
    fingers flex at the smallest object than at the largest (linear, zero mid-range).
    """

    finger_deg: tuple[tuple[float, float, float], ...]
    spread_deg: float
    thumb_deg: tuple[float, float, float]
    thumb_target: tuple[str, str]
    aperture: tuple[float, float]
    size_range_m: tuple[float, float]
    size_flexion_deg: float


def _same(mcp: float, pip: float, dip: float) -> tuple[tuple[float, float, float], ...]:
    return ((mcp, pip, dip),) * 4


@dataclass(frozen=True)
class Topology:
    """One grasp topology.

    ``contact`` names the keypoints p_c is chosen from: the one closest to the thumb
    tip (the index..little tips; index and middle tips for rp; the index PIP alone for wt).
    ``axis`` is (p_s, p_e) as keypoint names. ``object_name`` names the model in
    ``models/sdf/objects/`` that this topology receives. ``grasp``: its synthetic human
    grasp. ``hold_rpy_GO``: the rpy of the object frame O in the AR10's grasp frame G;
    ``present_j5_j6``: the Sawyer's wrist joints j5, j6 presenting the object (None: the
    neutral pose's). ``approach_from_T``: the direction in T the object comes in from.
    """

    code: str
    name: str
    grasp_class: str
    opposition: str
    typical_object: str
    object_name: str
    contact: tuple[str, ...]
    axis: tuple[str, str]
    grasp: GraspSpec
    hold_rpy_GO: tuple[float, float, float]
    present_j5_j6: tuple[float, float] | None = None
    approach_from_T: tuple[float, float, float] = (1.0, 0.0, 0.0)

    @property
    def contact_indices(self) -> tuple[int, ...]:
        return tuple(KEYPOINT_INDEX[name] for name in self.contact)

    @property
    def axis_indices(self) -> tuple[int, int]:
        return KEYPOINT_INDEX[self.axis[0]], KEYPOINT_INDEX[self.axis[1]]


_FINGERTIPS = ("index_tip", "middle_tip", "ring_tip", "little_tip")
# rp's pen is pinched between the thumb and the index/middle tips, ring and little tucked
# (the receivers' postures); a tucked tip can lie nearer the thumb tip than the pinching ones:
# in 13 of the evaluation's 100 rp receivers (habits of a wide-open thumb) the ring tip did,
# and eq. 1 put the pen in the palm under the thumb, where it touched the thumb coming in.
_PINCHING_TIPS = ("index_tip", "middle_tip")

# The fitted fields (chosen on validation receivers: trial seeds below trials.seeds.TEST_SEED_START)
# hold_rpy_GO: a search over the 24 axis-aligned rotations, two AR10 postures and three offsets,
#   for the largest hand-to-robot clearance at each topology's template receiver (inverse
#   kinematics to the target and the pre-approach pose).
# present_j5_j6 (wt): a grid of j5 x j6 with the straight-line servo through the pre-approach
#   point, 20 posture variants of the wt template.
# approach_from_T (wt): among the 26 axis and diagonal directions, by the card's clearance to the
#   hand along the way in (>= 7 mm over 20 wt posture variants) and the scripted servo (no contact
#   in those 20).
_TIPS = ("index_tip", "middle_tip")
TOPOLOGY_TABLE: tuple[Topology, ...] = (
    Topology("wc", "wrap, circular", "power", "palm; VF1 palm+thumb, VF2 index..little, 3D wrap",
             "ball, 6-9 cm", "ball", _FINGERTIPS, ("wrist", "middle_mcp"),
             GraspSpec(_same(45, 60, 40), 6.0, (70, 45, -5), _TIPS, (0.8, 0.0), (0.06, 0.09), 20.0),
             hold_rpy_GO=(math.pi, 0.0, -_HALF_PI)),
    Topology("wh", "wrap, heavy (large cylinder)", "power", "palm; fingers moderately flexed around a wide object",
             "bottle/can, 6-8 cm", "large_cylinder", _FINGERTIPS, ("index_mcp", "little_mcp"),
             GraspSpec(_same(40, 50, 30), 4.0, (88, 28, 10), _TIPS, (0.5, 0.0), (0.06, 0.08), 15.0),
             hold_rpy_GO=(-_HALF_PI, 0.0, -_HALF_PI)),
    Topology("wp", "wrap, prismatic (medium wrap)", "power", "palm; fingers fully flexed around a handle",
             "handle/bar, 2.5-4 cm", "handle_bar", _FINGERTIPS, ("index_mcp", "little_mcp"),
             GraspSpec(_same(60, 95, 55), 2.0, (95, 25, 20), ("index_dip", "middle_dip"), (0.3, 0.01),
                       (0.025, 0.04), 10.0),
             hold_rpy_GO=(-_HALF_PI, 0.0, -_HALF_PI)),
    Topology("rc", "precision, circular", "precision", "pad; thumb and 2-4 fingertips spread around a rim, 2D",
             "lid/disk, 5-10 cm", "disk", _FINGERTIPS, ("wrist", "middle_mcp"),
             GraspSpec(_same(35, 32, 12), 5.0, (82, 32, 0), _TIPS, (0.9, 0.0), (0.05, 0.10), 15.0),
             hold_rpy_GO=(math.pi, 0.0, -_HALF_PI)),
    Topology("rp", "precision, prismatic", "precision", "pad; thumb opposes index/middle(/ring) tips in a line, 2D",
             "pen, small box", "pen", _PINCHING_TIPS, ("index_mcp", "ring_mcp"),
             GraspSpec(((45, 35, 15), (45, 35, 15), (55, 60, 30), (60, 70, 35)), 4.0,
                       (75, 50, 0), _TIPS, (1.0, 0.01), (0.008, 0.02), 10.0),
             hold_rpy_GO=(-_HALF_PI, 0.0, -_HALF_PI)),
    Topology("wt", "wrap, thumb-side (lateral pinch)", "power, side opposition",
             "VF1 thumb pad, VF2 radial side of index near PIP", "card, key, plate", "card",
             ("index_pip",), ("index_pip", "index_mcp"),
             GraspSpec(((45, 75, 35), (55, 85, 40), (60, 90, 45), (65, 90, 45)), 2.0,
                       (85, 10, 30), ("index_pip", "index_dip"), (1.0, 0.015), (0.002, 0.01), 5.0),
             hold_rpy_GO=(0.0, _HALF_PI, 0.0), present_j5_j6=(-1.6, 2.3), approach_from_T=(-1.0, -1.0, -1.0)),
)

TOPOLOGIES: tuple[str, ...] = tuple(t.code for t in TOPOLOGY_TABLE)
_BY_CODE: dict[str, Topology] = {t.code: t for t in TOPOLOGY_TABLE}


def get_topology(code: str | Topology) -> Topology:
    """The topology of ``code`` (a record is its own topology: one of a table of one's own);
    a ValueError naming the valid codes otherwise."""
    if isinstance(code, Topology):
        return code
    try:
        return _BY_CODE[code]
    except (KeyError, TypeError):
        raise ValueError(f"unknown grasp topology {code!r}; expected one of {TOPOLOGIES}") from None


def topology_index(code: str) -> int:
    """The class index of ``code`` in TOPOLOGIES."""
    get_topology(code)
    return TOPOLOGIES.index(code)


def topology_of_object(object_name: str) -> Topology:
    """The topology that receives ``object_name`` (the first, should two share it); a
    ValueError naming the known objects otherwise."""
    for topology in TOPOLOGY_TABLE:
        if topology.object_name == object_name:
            return topology
    raise ValueError(f"unknown object {object_name!r}; known: {sorted(t.object_name for t in TOPOLOGY_TABLE)}")


# The topologies each object the robot may hand over affords (our reading of how people take it: a pen by
# its shaft, a mug by its handle or its body...), for weighing a hand's reading by the object
# (``grasp.affordances``). Kept beside the topology table, not in it: the robot's object, not the hand's.
OBJECT_AFFORDANCES: dict[str, tuple[str, ...]] = {
    "pen": ("rp", "wt"),
    "mug": ("wp", "wh"),
    "ball": ("wc", "rc"),
    "fruit": ("wc", "rc"),
    "bottle": ("wh", "rc"),
    "can": ("wh", "rc"),
    "cup": ("wh", "rc"),
    "glass": ("wh", "rc"),
    "handle": ("wp", "wt"),
    "lid": ("rc", "rp"),
    "phone": ("wh", "rp", "wt"),
    "utensil": ("wt", "rp", "wp"),
    "card": ("wt", "rp"),
    "plate": ("wt", "rc"),
}

# The entry of OBJECT_AFFORDANCES that each topology's object model (``Topology.object_name``) stands for.
MODEL_AFFORDANCE_ENTRY: dict[str, str] = {
    "ball": "ball", "large_cylinder": "bottle", "handle_bar": "handle", "disk": "lid", "pen": "pen", "card": "card",
}


def model_affordances(object_name: str) -> tuple[str, ...]:
    """The topologies that the object model ``object_name`` (a ``Topology.object_name``) affords,
    its own topology among them; ValueError naming the known models otherwise."""
    if object_name not in MODEL_AFFORDANCE_ENTRY:
        raise ValueError(f"unknown object model {object_name!r}; known: {sorted(MODEL_AFFORDANCE_ENTRY)}")
    return OBJECT_AFFORDANCES[MODEL_AFFORDANCE_ENTRY[object_name]]


def receiving(topology: str | Topology, object_name: str) -> Topology:
    """The record of ``topology`` (a code or a record) receiving the object model ``object_name``
    instead of its own: the hand's key points and fits are the topology's, the object's shape
    (the target's clearance from the fingers, ``grasp.target_refinement``) the one given. A
    receiver who changes grasp while the robot holds its object is handed that object."""
    record = get_topology(topology)
    return record if record.object_name == object_name else dataclasses.replace(record, object_name=object_name)
