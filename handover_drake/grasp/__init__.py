"""Grasp recognition: topologies, synthetic grasp data, the MLP classifier, object pose estimation.

``GraspClassifier``, ``estimate_object_pose`` and ``validate_keypoints`` are loaded on first
use, so importing the topology table does not import torch or pydrake.
"""

from handover_drake.hand.topologies import (
    TOPOLOGIES,
    TOPOLOGY_TABLE,
    Topology,
    get_topology,
    topology_index,
)

_LAZY = {
    "GraspClassifier": "handover_drake.grasp.classifier",
    "estimate_object_pose": "handover_drake.grasp.pose_estimation",
    "validate_keypoints": "handover_drake.grasp.validation",
}

__all__ = ["TOPOLOGIES", "TOPOLOGY_TABLE", "Topology", "get_topology", "topology_index", *_LAZY]


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
