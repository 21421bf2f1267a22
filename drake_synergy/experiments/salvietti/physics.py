"""The physics of a Salvietti et al. scenario: the SAP plant with the robot hand
and the object, the object's support and disturbances."""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant

from drake_synergy.experiments.salvietti.scenarios import Scenario
from drake_synergy.hands import kinematics, models
from drake_synergy.systems.object_support import ObjectSupport


def object_start_pose(scenario: Scenario) -> RigidTransform:
    """X_WO of the object at t = 0."""
    X_WP = scenario.X_WP.GetDeterministicValue()
    return X_WP @ RigidTransform(
        np.asarray(scenario.object.position_in_palm, dtype=float)
    )


@dataclasses.dataclass
class ScenarioPhysics:
    """What add_scenario_physics adds."""

    plant: MultibodyPlant
    scene_graph: object
    hand_instance: object
    object_body: object


def add_scenario_physics(builder, scenario: Scenario) -> ScenarioPhysics:
    """The scenario's physics, everything of make_diagram but the pipeline:
    the SAP plant (coupled joints need it) and its SceneGraph, the robot hand
    welded at X_WP at its initial positions, the object at its start pose,
    and the object's support and disturbances wired to the plant. The
    plant's actuation input is left for the caller."""
    spec = models.hand_spec(scenario.hand)
    plant, scene_graph = AddMultibodyPlant(scenario.plant_config, builder)
    hand = models.add_hand(plant, scenario.hand, scenario.X_WP.GetDeterministicValue())
    obj = scenario.object
    object_instance = models.add_object(
        plant,
        obj.name,
        object_start_pose(scenario),
        scale=obj.scale,
        friction=obj.friction,
        mass=obj.mass,
        # Checked at the scenario's start posture by check_object_clear_of_hand.
        check_clear=False,
    )
    plant.Finalize()
    object_body = plant.GetBodyByName(obj.name, object_instance)
    q0 = np.asarray(
        scenario.initial_positions or np.zeros(len(spec.independent_joint_names))
    )
    kinematics.set_default_hand_positions(plant, spec, hand, q0)
    # The support (gravity cancelled until release) and the disturbances.
    support = builder.AddNamedSystem(
        "object_support",
        ObjectSupport(
            plant=plant,
            body_index=object_body.index(),
            release_time=scenario.support_release_time,
            disturbances=[(d.force, d.start, d.end) for d in scenario.disturbances],
        ),
    )
    builder.Connect(
        support.GetOutputPort("spatial_forces"),
        plant.get_applied_spatial_force_input_port(),
    )
    return ScenarioPhysics(plant, scene_graph, hand, object_body)


def check_object_clear_of_hand(diagram, plant, scene_graph, scenario) -> None:
    """Raises before any simulation if the object starts inside the hand."""
    context = diagram.CreateDefaultContext()
    query = scene_graph.get_query_output_port().Eval(
        scene_graph.GetMyContextFromRoot(context)
    )
    inspector = query.inspector()
    for pair in query.ComputePointPairPenetration():
        names = [
            plant.GetBodyFromFrameId(inspector.GetFrameId(g)).name()
            for g in (pair.id_A, pair.id_B)
        ]
        if scenario.object.name in names and pair.depth > 1e-4:
            raise ValueError(
                f"scenario field object.position_in_palm: the {scenario.object.name} "
                f"starts {1e3 * pair.depth:.1f} mm inside the hand ({names}); "
                "move it or open the hand (initial_positions)"
            )
