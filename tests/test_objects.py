"""The six handover objects: parse, sizes, masses, inertias, frame convention."""

import numpy as np
import pytest
from pydrake.geometry import Box, Cylinder, Sphere
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder

from handover_drake.assets import add_package, model_url
from handover_drake.grasp import TOPOLOGY_TABLE

# name: (shape, dimensions (m) as Drake reports them, mass (kg))
EXPECTED = {
    "ball": (Sphere, (0.035,), 0.080),
    "large_cylinder": (Cylinder, (0.035, 0.12), 0.200),
    "handle_bar": (Cylinder, (0.015, 0.16), 0.100),
    "card": (Box, (0.045, 0.004, 0.070), 0.025),
    "disk": (Cylinder, (0.04, 0.015), 0.080),
    "pen": (Cylinder, (0.0075, 0.14), 0.025),
}


def _dimensions(shape):
    if isinstance(shape, Sphere):
        return (shape.radius(),)
    if isinstance(shape, Cylinder):
        return (shape.radius(), shape.length())
    return (shape.width(), shape.depth(), shape.height())


def test_every_topology_has_its_object():
    assert {t.object_name for t in TOPOLOGY_TABLE} == set(EXPECTED)


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_object_model(name):
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    (instance,) = add_package(Parser(plant)).AddModels(url=model_url(f"objects/{name}.sdf"))
    plant.Finalize()
    assert plant.GetModelInstanceName(instance) == name
    body = plant.GetBodyByName("object", instance)
    shape_type, dims, mass = EXPECTED[name]
    assert body.default_mass() == pytest.approx(mass)
    assert 0.020 <= mass <= 0.300
    (geometry_id,) = plant.GetCollisionGeometriesForBody(body)
    inspector = scene_graph.model_inspector()
    shape = inspector.GetShape(geometry_id)
    assert isinstance(shape, shape_type)
    assert _dimensions(shape) == pytest.approx(dims)
    assert inspector.GetPoseInFrame(geometry_id).IsExactlyIdentity()  # frame at the centre
    friction = inspector.GetProximityProperties(geometry_id).GetProperty("material", "coulomb_friction")
    assert 0.8 <= friction.static_friction() <= 1.0
    inertia = body.default_rotational_inertia()
    moments = np.linalg.eigvalsh(inertia.CopyToFullMatrix3())
    assert np.all(moments > 0) and inertia.CouldBePhysicallyValid()
    np.testing.assert_allclose(body.default_com(), 0.0)
    if shape_type is Cylinder:  # +z is the principal (symmetry) axis
        I = inertia.CopyToFullMatrix3()
        assert I[0, 0] == pytest.approx(I[1, 1]) and I[2, 2] != pytest.approx(I[0, 0])
