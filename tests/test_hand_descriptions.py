"""Hand descriptions: the shipped hands' match their URDFs, a third-party
URDF's couplings (an offset, a chain) match the plant's coupler constraints,
the generic plant path equals the shipped hands' closed forms, every layer
takes a description file, and bad descriptions fail in one line."""

import dataclasses
import textwrap
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from hand_fixtures import (
    THUMB_DIST_MULTIPLIER,
    THUMB_MED_OFFSET,
    three_finger_description,
    write_three_finger_urdf,
)
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    MultibodyPlant,
    MultibodyPlantConfig,
)
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from drake_synergy.hands import kinematics, models
from drake_synergy.hands.dh_chains import TIP_RADII
from drake_synergy.systems.hand_control_plant import HandControlPlant

X_WP = RigidTransform(RollPitchYaw(0.3, -0.5, 1.1), [0.1, -0.2, 0.3])


@pytest.fixture
def three_finger(tmp_path):
    """The tests' 3-finger URDF and its description (no actuators)."""
    write_three_finger_urdf(tmp_path)
    path = tmp_path / "three_finger_hand.yaml"
    path.write_text(three_finger_description())
    return path


@pytest.mark.parametrize("name", models.HAND_NAMES)
def test_shipped_descriptions_match_their_urdfs(name):
    spec = models.hand_spec(name)
    root = ET.parse(models.model_path(name)).getroot()
    moving = [j for j in root.findall("joint") if j.get("type") != "fixed"]
    assert spec.joint_names == tuple(j.get("name") for j in moving)
    mimics = {
        j.get("name"): j.find("mimic") for j in moving if j.find("mimic") is not None
    }
    assert {m.follower for m in spec.mimics} == set(mimics)
    assert spec.model_followers == set(mimics)
    for m in spec.mimics:
        assert m.leader == mimics[m.follower].get("joint")
    frames = {f.get("name"): f for f in root.findall("frame")}
    for k, finger in enumerate(spec.fingers):
        frame = frames[f"{finger}_tip"]
        assert spec.tip_bodies[k] == frame.get("link")
        np.testing.assert_array_equal(
            spec.tip_offsets[k], [float(v) for v in frame.get("xyz").split()]
        )
    np.testing.assert_array_equal(spec.tip_radii, TIP_RADII[name])
    # add_hand accepts the model's own tip frames (they sit where the
    # description says) and adds none.
    plant = MultibodyPlant(0.0)
    models.add_hand(plant, name)
    assert plant.num_frames() == MultibodyPlant(0.0).num_frames() + len(
        list(root.iter("frame"))
    ) + len(root.findall("link")) + (len(root.findall("joint")))


def test_palm_axes_give_the_former_palm_alignments():
    # R_rh before hand descriptions: tabulated per hand.
    former = {
        "dlr_hand_ii": RotationMatrix.MakeXRotation(np.pi / 2),
        "schunk_s5fh": RotationMatrix.MakeYRotation(np.pi),
        "paradigmatic_hand": RotationMatrix(),
    }
    for name, R in former.items():
        np.testing.assert_allclose(
            models.hand_spec(name).R_robot_human.matrix(), R.matrix(), atol=1e-15
        )


@pytest.mark.parametrize("name", models.HAND_NAMES)
def test_finger_topology_matches_the_shipped_link_names(name):
    # The shipped hands name every link and joint <finger>_...; the tree
    # (the bodies between the palm and a tip that move that finger alone)
    # gives the same fingers.
    spec = models.hand_spec(name)
    plant = MultibodyPlant(0.0)
    instance = models.add_hand(plant, name)
    plant.Finalize()

    def by_prefix(item):
        for k, finger in enumerate(spec.fingers):
            if item.startswith(f"{finger}_"):
                return k
        return None

    for index in plant.GetBodyIndices(instance):
        body = plant.get_body(index).name()
        assert spec.finger_of_body(body) == by_prefix(body), body
    for joint in spec.independent_joint_names:
        assert spec.finger_of_joint(joint) == by_prefix(joint), joint


def test_coupling_offset_and_chain_match_the_plants_coupler_constraints(
    three_finger,
):
    spec = models.load_hand(three_finger)
    # thumb_med = thumb_prox + offset; thumb_dist = m thumb_med, resolved to
    # thumb_prox: m thumb_prox + m offset.
    chain = {m.follower: m for m in spec.mimics}
    assert chain["thumb_dist"].leader == "thumb_prox"
    assert chain["thumb_dist"].multiplier == pytest.approx(THUMB_DIST_MULTIPLIER)
    assert chain["thumb_dist"].offset == pytest.approx(
        THUMB_DIST_MULTIPLIER * THUMB_MED_OFFSET
    )
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=1e-3, discrete_contact_approximation="sap"),
        builder,
    )
    instance = models.add_hand(plant, spec)
    plant.Finalize()
    simulator = Simulator(builder.Build())
    context = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    q_ind = np.array([0.3, 0.2, 0.4, 0.1, 0.5])
    kinematics.set_hand_positions(plant, context, spec, instance, q_ind)
    # The hand falls limp under gravity (it has no actuators); the plant's
    # coupler constraints hold the followers where the couplings put them.
    simulator.AdvanceTo(0.05)
    by_name = {
        n: plant.GetJointByName(n, instance).get_angle(context)
        for n in spec.joint_names
    }
    assert abs(by_name["thumb_prox"] - q_ind[0]) > 0.01  # it moved
    assert by_name["thumb_med"] == pytest.approx(
        by_name["thumb_prox"] + THUMB_MED_OFFSET, abs=1e-5
    )
    assert by_name["thumb_dist"] == pytest.approx(
        THUMB_DIST_MULTIPLIER * by_name["thumb_med"], abs=1e-5
    )
    np.testing.assert_allclose(
        [by_name[n] for n in spec.joint_names],
        kinematics.all_positions(
            spec, [by_name[n] for n in spec.independent_joint_names]
        ),
        atol=1e-5,
    )


@pytest.mark.parametrize("name", ["dlr_hand_ii", "schunk_s5fh"])
def test_plant_path_equals_the_closed_form(name):
    shipped = models.hand_spec(name)
    # The same description under another name: not shipped, so every term
    # comes from the plant (CalcPoseInWorld, Jacobians, gravity).
    generic = dataclasses.replace(shipped, name=f"{name}_copy")
    assert shipped.shipped and not generic.shipped
    closed = HandControlPlant(shipped, X_WP)
    plant_path = HandControlPlant(generic, X_WP)
    assert closed.closed_form_gravity and not plant_path.closed_form_gravity
    rng = np.random.default_rng(0)
    for _ in range(10):
        q = rng.uniform(-0.7, 0.7, closed.n_q)
        tips_c, J_c = closed.tips_and_independent_jacobian(q)
        tips_c, J_c = tips_c.copy(), J_c.copy()
        g_c = closed.gravity_compensation(q).copy()
        tips_p, J_p = plant_path.tips_and_independent_jacobian(q)
        g_p = plant_path.gravity_compensation(q)
        np.testing.assert_allclose(tips_c, tips_p, rtol=0, atol=1e-12)
        np.testing.assert_allclose(J_c, J_p, rtol=0, atol=1e-12)
        np.testing.assert_allclose(
            g_c, g_p, rtol=0, atol=1e-12 * max(1, abs(g_p).max())
        )


def test_every_layer_takes_a_description_file(three_finger, tmp_path):
    from drake_synergy.synergies import basis
    from drake_synergy.systems import (
        ActuationCut,
        JointReferenceIntegrator,
        SphereToSipcReference,
        VirtualSphereMapper,
    )

    spec = models.load_hand(three_finger)
    tips = kinematics.fingertip_positions_at(three_finger, np.zeros(5), X_WP)
    np.testing.assert_allclose(
        tips, kinematics.fingertip_positions_at(spec, np.zeros(5), X_WP), atol=0
    )
    mapper = VirtualSphereMapper(
        synergies=basis.default_paradigmatic(2), robot=three_finger
    )
    assert mapper.GetOutputPort("robot_joint_velocities").size() == 5
    reference = SphereToSipcReference(hand=three_finger, X_WP=X_WP)
    assert reference.GetOutputPort("rest_lengths").size() == 3
    integrator = JointReferenceIntegrator(hand=three_finger, offset=np.zeros(5))
    assert integrator.GetOutputPort("joint_references").size() == 5
    with pytest.raises(ValueError, match="has no actuator"):
        ActuationCut(hand=three_finger, finger="index", cut_time=1.0)
    # A hand without actuators cannot be controlled: one line says so.
    from drake_synergy.systems import SipcController

    with pytest.raises(ValueError, match="import-hand adds them"):
        SipcController(three_finger)
    # add_object's clearance check knows the hand: a ball in the palm fails.
    plant = MultibodyPlant(0.0)
    models.add_hand(plant, three_finger, X_WP)
    with pytest.raises(ValueError, match="inside the three_finger_hand's base"):
        models.add_object(plant, "ball", X_WP)


def _description(tmp_path, **changes) -> str:
    write_three_finger_urdf(tmp_path)
    text = three_finger_description()
    for old, new in changes.items():
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    "old, new, message",
    [
        ("model: three_finger_hand.urdf", "model: missing.urdf", "does not exist"),
        ("palm: base", "palm: wrist", "field palm: no body or frame 'wrist'"),
        ("palm: base", "palm: thumb_prox_link", "the palm must be the root"),
        (
            "tip_body: index_dist_link",
            "tip_body: index_nail",
            r"fingers\[1\].tip_body: no body 'index_nail'",
        ),
        ("contact_radius: 0.01}", "contact_radius: -0.01}", "must be > 0"),
        (
            "follower: thumb_dist, leader: thumb_med",
            "follower: thumb_med, leader: thumb_dist",
            "is a follower twice",
        ),  # fmt: skip
        ("palm_normal: [0.0, 1.0, 0.0]", "palm_normal: [0.0, 0.0, 2.0]", "orthogonal"),
        ("flexion_joints: [", "flexion_joints: [thumb_med, ", "not independent"),
        ("name: three_finger_hand", "name: Three Finger", "field name must be"),
        ("palm: base", "palm: base\nwrist: 0", "wrist"),
    ],
)
def test_bad_descriptions_fail_in_one_line(tmp_path, old, new, message):
    path = _description(tmp_path, **{old: new})
    with pytest.raises(ValueError, match=message) as error:
        models.load_hand(path)
    assert "\n" not in str(error.value)
    assert str(path) in str(error.value)


def test_fewer_than_three_fingers_fail(tmp_path):
    write_three_finger_urdf(tmp_path)
    text = three_finger_description()
    start = text.index("  - {name: middle")
    end = text.index("couplings:")
    path = tmp_path / "two.yaml"
    path.write_text(text[:start] + text[end:])
    with pytest.raises(ValueError, match="at least 3 fingers, got 2"):
        models.load_hand(path)


def test_resolve_hand_names_what_it_takes():
    with pytest.raises(ValueError, match="a hand description file"):
        models.resolve_hand("allegro")
    assert models.resolve_hand("dlr_hand_ii") is models.hand_spec("dlr_hand_ii")


def test_a_scenario_names_its_hand_relative_to_its_file(three_finger, tmp_path):
    from drake_synergy.experiments.salvietti import scenarios

    folder = tmp_path / "scenarios"
    folder.mkdir()
    (folder / "mine.yaml").write_text(
        textwrap.dedent(
            """\
            grasp:
              hand: ../three_finger_hand.yaml
            """
        )
    )
    # The 3-finger test hand has no actuators: the scenario refuses it.
    with pytest.raises(ValueError, match="scenario field hand: .*no actuator|none"):
        scenarios.load_scenario_file(folder / "mine.yaml", "grasp")
