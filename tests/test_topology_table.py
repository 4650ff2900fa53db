"""A topology is one record: a seventh in a table of one's own gets its data, classifier and target."""

import dataclasses

import numpy as np
import pytest
from pydrake.math import RigidTransform

from handover_drake.grasp.classifier import HIDDEN_SIZES, GraspClassifier
from handover_drake.grasp.pose_estimation import estimate_object_pose
from handover_drake.grasp.preprocessing import preprocess
from handover_drake.grasp.target_refinement import clear_of_fingers, keypoint_clearance, refined_object_pose, seat_in_palm
from handover_drake.grasp.training.dataset import make_dataset
from handover_drake.grasp.training.train import ClassifierTrainConfig, train_mlp
from handover_drake.hand.receivers import DEFAULT_RECEIVER, TargetFit, get_receiver
from handover_drake.hand.topologies import (
    TOPOLOGIES,
    TOPOLOGY_TABLE,
    GraspSpec,
    get_topology,
    model_affordances,
    receiving,
)
from handover_drake.station.object_holds import object_hold_pose, presenting_joints

# a wrap around a thin ball-sized object: what a new topology would add; a receiver's offset and seat for it
SEVENTH = dataclasses.replace(
    get_topology("wc"), code="wx", name="wrap, test", object_name="ball",
    grasp=GraspSpec(((50, 70, 45),) * 4, 3.0, (80, 40, 0), ("index_tip", "middle_tip"), (0.7, 0.0),
                    (0.05, 0.07), 15.0))
SEVENTH_FIT = TargetFit(offset_T=(-0.001, 0.0, 0.002), seat_gap=0.014, seat_tilt_deg=10.0)
TABLE = (*TOPOLOGY_TABLE, SEVENTH)


def test_a_seventh_topology_builds_its_data_classifier_and_target():
    dataset = make_dataset(12, 3, seed=0, table=TABLE)
    assert dataset.topologies == (*TOPOLOGIES, "wx") and np.bincount(dataset.labels).tolist() == [12] * 7
    assert np.isfinite(dataset.keypoints).all()
    seventh = dataset.keypoints[dataset.labels == 6]
    assert not np.allclose(seventh.mean(axis=0), dataset.keypoints[dataset.labels == 0].mean(axis=0))

    features = preprocess(dataset.keypoints)
    config = ClassifierTrainConfig(epochs=2, batch_size=32)
    model = train_mlp(features, dataset.labels, config, num_topologies=len(TABLE))
    assert model.layer_sizes == (*HIDDEN_SIZES, 7)
    classifier = GraspClassifier(model, metadata={"topologies": [t.code for t in TABLE]})
    codes, probabilities = classifier.predict(dataset.keypoints)
    assert probabilities.shape == (len(dataset), 7) and set(codes) <= set(classifier.topologies)
    assert classifier.metadata["layer_sizes"][-1] == 7

    keypoints = seventh[0]
    svh = get_receiver(DEFAULT_RECEIVER)
    assert svh.target_fit(SEVENTH) == TargetFit()  # a receiver without a fit for it: eq. 1's pose, cleared
    assert refined_object_pose(keypoints, SEVENTH).IsExactlyEqualTo(
        clear_of_fingers(estimate_object_pose(keypoints, SEVENTH), keypoints, SEVENTH))
    fitted = dataclasses.replace(svh, target_fits={**svh.target_fits, "wx": SEVENTH_FIT})
    X_WT = refined_object_pose(keypoints, SEVENTH, receiver=fitted)
    offset = estimate_object_pose(keypoints, SEVENTH) @ RigidTransform(np.asarray(SEVENTH_FIT.offset_T))
    expected = seat_in_palm(clear_of_fingers(offset, keypoints, SEVENTH), keypoints, SEVENTH, SEVENTH_FIT.seat_gap,
                            max_tilt=np.deg2rad(SEVENTH_FIT.seat_tilt_deg))
    assert X_WT.IsExactlyEqualTo(expected)


def test_the_package_table_is_untouched_and_its_objects_read_from_their_records():
    assert TOPOLOGIES == ("wc", "wh", "wp", "rc", "rp", "wt") and "wx" not in TOPOLOGIES
    card = get_topology("wt")
    assert presenting_joints("card")[5:] == card.present_j5_j6
    assert presenting_joints("ball")[5:] != card.present_j5_j6
    assert np.allclose(object_hold_pose("card").rotation().ToRollPitchYaw().vector(), card.hold_rpy_GO)


def test_each_object_model_affords_its_own_grasp_and_another():
    for record in TOPOLOGY_TABLE:
        afforded = model_affordances(record.object_name)
        assert record.code in afforded and len(set(afforded) - {record.code}) >= 1
    with pytest.raises(ValueError, match="unknown object model"):
        model_affordances("mug")


def test_a_grasp_receiving_another_object_clears_that_objects_shape():
    svh = get_receiver(DEFAULT_RECEIVER)
    keypoints = svh.kinematics().keypoints(svh.template_postures("wt")[0])
    assert receiving("wt", "card") is get_topology("wt")
    pen_in_wt = receiving("wt", "pen")
    assert pen_in_wt.code == "wt" and pen_in_wt.object_name == "pen"
    X_card, X_pen = refined_object_pose(keypoints, "wt"), refined_object_pose(keypoints, pen_in_wt)
    assert not X_card.IsNearlyEqualTo(X_pen, 1e-6)  # the pen is cleared of the fingers, not the card
    assert keypoint_clearance(X_pen, keypoints, "pen") > max(keypoint_clearance(X_card, keypoints, "pen"), 0.0)
