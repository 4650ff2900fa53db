"""SchunkKeypoints: the receiver's 21 hand keypoints from the Schunk SVH's kinematics."""

from __future__ import annotations

from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import BasicVector, LeafSystem

from handover_drake.hand.keypoints import NUM_KEYPOINTS
from handover_drake.hand.schunk import schunk_keypoints


class SchunkKeypoints(LeafSystem):
    """Input ``schunk_state`` (the Schunk model instance's positions and velocities);
    output ``p_WK`` (63: the 21 keypoints of ``handover_drake.hand.KEYPOINT_NAMES``,
    world frame, metres, row-major (21, 3)). The hand's base pose is read from the
    plant's defaults (the station welds it), so only the hand's joints are an input.
    """

    def __init__(self, plant: MultibodyPlant, schunk_model):
        super().__init__()
        self._plant = plant
        self._model = schunk_model
        self._plant_context = plant.CreateDefaultContext()
        self.DeclareVectorInputPort("schunk_state", plant.num_multibody_states(schunk_model))
        self.DeclareVectorOutputPort("p_WK", BasicVector(3 * NUM_KEYPOINTS), self._calc,
                                     prerequisites_of_calc={self.all_input_ports_ticket()})

    def _calc(self, context, output) -> None:
        state = self.get_input_port().Eval(context)
        self._plant.SetPositionsAndVelocities(self._plant_context, self._model, state)
        output.SetFromVector(schunk_keypoints(self._plant, self._plant_context, self._model).reshape(-1))
