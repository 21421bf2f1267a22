"""Table II's measurement of a final S5FH grasp: contacts, V* and shape measures.

Table II's V* (``v_star``) is the paper's SynGrasp-style measure
(``syngrasp_measure``): at the final measured motors and object pose, one
contact per employed finger on the object model, w = 0 (and
``v_star_weight`` with the object's weight). Beside it, V* at the actual
contacts of the simulation (``v_star_contacts``, ``contact_quality``): the
hand-object contact points and normals, their Jacobians at the final
posture, the soft-synergy internal forces through S_m S_s and the object's
weight; and the fingertip-centroid model (``v_star_model``,
``fingertip_model_quality``). All with the controller's quality parameters.
"""

import dataclasses

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.tree import JacobianWrtVariable

from drake_synergy.experiments.ficuciello.scenarios import HAND_NAME
from drake_synergy.experiments.ficuciello.syngrasp_measure import syngrasp_measure
from drake_synergy.grasp import grasp_matrix, quality_index, shape_measures
from drake_synergy.hands import models
from drake_synergy.s5fh import grasp_quality, synergy_clik
from drake_synergy.systems.monitors import finger_of_body

# A finger touches the object when its contact force exceeds this (N).
_TOUCH_FORCE = 0.05


# Point pairs of one hand body closer than this (m) are one contact.
CONTACT_MERGE_DISTANCE = 0.005


# Newton steps of the final V* solves (converged: ~10-30 are needed).
_QUALITY_ITERATIONS = 200


@dataclasses.dataclass
class _FinalGrasp:
    """The simulation's plant and context at the end of a run."""

    plant: object
    plant_context: object
    hand: object
    body: object
    X_WP: RigidTransform
    weight_P: np.ndarray


@dataclasses.dataclass(frozen=True)
class GraspContact:
    """One hand-object contact, palm frame."""

    # The hand body and its finger index (spec.fingers; None for the palm).
    body: str
    finger: int | None
    # Contact point (m), unit normal into the object, and the force the hand
    # applies to the object (N).
    point: np.ndarray
    normal: np.ndarray
    force: np.ndarray
    # Translational Jacobian of the hand point at the contact w.r.t. the
    # hand's joint velocities (3, 20), spec.joint_names order.
    jacobian: np.ndarray


def hand_object_contacts(final: _FinalGrasp) -> list[GraspContact]:
    """The hand-object contacts in the final state, one hard-finger contact
    per patch: the point pairs of one hand body closer than
    CONTACT_MERGE_DISTANCE (a fingertip's capsule end and tip sphere touch
    at nearly the same place) merge into one, at their normal-force-weighted
    mean point and normal, carrying their summed force."""
    plant, context, body = final.plant, final.plant_context, final.body
    results = plant.get_contact_results_output_port().Eval(context)
    hand_bodies = set(plant.GetBodyIndices(final.hand))
    pairs = {}  # hand body index -> [(p_WC, n_W, f_W)]
    for i in range(results.num_point_pair_contacts()):
        info = results.point_pair_contact_info(i)
        a, b = info.bodyA_index(), info.bodyB_index()
        if body.index() not in (a, b):
            continue
        other = b if a == body.index() else a
        if other not in hand_bodies:
            continue
        # nhat_BA_W points from B into A: into the object when it is A;
        # contact_force is the force on B.
        sign = 1.0 if a == body.index() else -1.0
        pairs.setdefault(other, []).append(
            (
                info.contact_point(),
                sign * info.point_pair().nhat_BA_W,
                -sign * info.contact_force(),
            )
        )
    contacts = []
    for index, body_pairs in pairs.items():
        for patch in _patches(body_pairs):
            contacts.append(_merged_contact(final, plant.get_body(index), patch))
    return contacts


def _patches(pairs):
    """Greedy clusters of (point, normal, force) closer than
    CONTACT_MERGE_DISTANCE to their cluster's first point."""
    patches = []
    for pair in pairs:
        for patch in patches:
            if np.linalg.norm(pair[0] - patch[0][0]) < CONTACT_MERGE_DISTANCE:
                patch.append(pair)
                break
        else:
            patches.append([pair])
    return patches


def _merged_contact(final, hand_body, patch) -> GraspContact:
    plant, context = final.plant, final.plant_context
    spec = models.hand_spec(HAND_NAME)
    points = np.array([p for p, _, _ in patch])
    normals = np.array([n for _, n, _ in patch])
    forces = np.array([f for _, _, f in patch])
    weights = np.maximum(np.einsum("ij,ij->i", forces, normals), 0.0) + 1e-12
    p_WC = weights @ points / weights.sum()
    n_W = weights @ normals
    n_W /= np.linalg.norm(n_W)
    p_BC = plant.EvalBodyPoseInWorld(context, hand_body).inverse() @ p_WC
    J_W = plant.CalcJacobianTranslationalVelocity(
        context,
        JacobianWrtVariable.kV,
        hand_body.body_frame(),
        p_BC,
        plant.world_frame(),
        plant.world_frame(),
    )
    columns = [
        plant.GetJointByName(n, final.hand).velocity_start() for n in spec.joint_names
    ]
    R_PW = final.X_WP.rotation().inverse()
    return GraspContact(
        body=hand_body.name(),
        finger=finger_of_body(hand_body.name(), spec),
        point=final.X_WP.inverse() @ p_WC,
        normal=R_PW @ n_W,
        force=R_PW @ forces.sum(axis=0),
        jacobian=R_PW.matrix() @ J_W[:, columns],
    )


def contact_quality(
    contacts: list[GraspContact], center, weight, S, model=None
) -> quality_index.ForceClosureQuality | None:
    """V* of eq. (4) at the actual contacts (palm frame).

    G of the contact points about the object's centre of mass, E the
    soft-synergy internal forces of the contact Jacobians through the
    synergies S (grasp_quality.synergy_internal_force_basis), w = [weight; 0],
    and the friction, force bounds and margin of ``model`` (the controller's
    grasp_quality.GraspQualityModel).

    Args:
        contacts: The hand-object contacts.
        center: Object centre of mass (3,), m.
        weight: Object weight (3,), N.
        S: Joint synergies S_m S_s (20, n_s).
        model: Quality parameters (default GraspQualityModel()).

    Returns:
        The ForceClosureQuality, or None with fewer than two contacts.
    """
    if len(contacts) < 2:
        return None
    points = np.array([c.point for c in contacts])
    normals = np.array([c.normal for c in contacts])
    J = np.vstack([c.jacobian for c in contacts])
    return _quality(points, center, normals, J, S, weight, model)


def fingertip_model_quality(m, employed, S_s, weight, model=None):
    """V* of the controller's model at motors m (the ForceClosureQuality):
    the employed fingertips as contacts, normals towards their centroid, the
    object centred there (grasp_quality.synergy_quality's conventions), at
    the measured posture q = S_m m instead of a synergy posture."""
    employed = np.asarray(employed, dtype=bool)
    kinematics = synergy_clik.S5fhKinematics(models.hand_spec(HAND_NAME))
    kinematics.set_motors(m)
    points = kinematics.tips()[employed].copy()
    J = kinematics.joint_jacobian()[np.repeat(employed, 3)].copy()
    center = points.mean(axis=0)
    normals = grasp_matrix.default_normals(points, center)
    return _quality(points, center, normals, J, kinematics.S_m @ S_s, weight, model)


def _quality(points, center, normals, J, S, weight, model):
    model = model if model is not None else grasp_quality.GraspQualityModel()
    G = grasp_matrix.grasp_matrix(points, center)
    E = grasp_quality.synergy_internal_force_basis(
        G, J, S, model.contact_stiffness, model.joint_stiffness
    )
    return quality_index.force_closure_quality(
        G,
        E,
        normals,
        np.concatenate([np.asarray(weight, dtype=float), np.zeros(3)]),
        mu=model.mu,
        f_min=model.f_min,
        f_max=model.f_max,
        k=model.margin,
        tol=model.tol,
        max_iter=_QUALITY_ITERATIONS,
    )


def _finite(value):
    return float(value) if value is not None and np.isfinite(value) else None


def grasp_metrics(scenario, final: _FinalGrasp, start, data, release_time=None) -> dict:
    """``start`` is the run's grasp_plant.GraspStart (the pre-shape, the
        synergies, the employed fingers and the placed object model).

    Table II's columns for one finished run (SI units, palm frame, but
        the *_mm, *_mm2 and *_n keys).

        * held: after the release (``release_time``, default the scenario's
          support_release_time) the object moves less than held_tolerance and
          at least two fingers touch it at the end; closing_displacement_mm:
          how far the object moved before the release;
        * quality_model: the model the controller's V used;
        * v_star_touching and fingers_touching_model (the employed fingers
          within syngrasp_measure.TOUCH_GAP of the object model),
          fingers_touching_employed (how many);
        * v_star, v_star_weight, margin_n, branch, area_mm2 (tripodal),
          line_distance_mm (bipodal), pinch_offset_mm (lateral: the thumb's
          and the index's contacts' offset across the plate, to compare with
          mu t; shape_measures.pinch_offset), polygon_area_mm2 and
          polygon_min_angle_deg (five fingers): syngrasp_measure at the final
          motors and object pose;
        * v_star_contacts: V* at the actual contacts that press on the object
          with a normal force over _TOUCH_FORCE (contact_quality), None with
          fewer than two; v_star_model: the fingertip-centroid model at the
          final measured motors;
        * fingers_in_contact: the fingers pressing on the object at the end
          (force over _TOUCH_FORCE), employed_in_contact those employed;
          employed_in_contact_at_release: the employed fingers pressing at the
          last sample before the release (what the closing made, before the
          hold);
        * contact_polygon_area_m2 (tripodal): the triangle of the thumb, index
          and middle contacts (each finger's mean contact point; 0 if one of
          them does not touch);
        * center_to_thumb_index_line_m (bipodal): distance from the object's
          centre to the line through the thumb and index contacts.
    """
    spec = models.hand_spec(HAND_NAME)
    employed, S_s = start.employed, start.S_s
    times, state = data["object_state"]
    p_WO = state[:, 4:7]
    if release_time is None:
        release_time = scenario.support_release_time
    release = min(int(np.searchsorted(times, release_time)), len(times) - 1)
    displacement = float(np.linalg.norm(p_WO[release:] - p_WO[release], axis=1).max())
    # The closing: every sample up to the release (not the first one after).
    before = times <= release_time + 1e-9
    closing = float(np.linalg.norm(p_WO[before] - p_WO[0], axis=1).max())
    t_forces, forces = data["finger_forces"]
    touching = int((forces[-1] > _TOUCH_FORCE).sum())
    # The last sample at or before the release: the grasp the closing made,
    # before the hold.
    at_release = max(int(np.searchsorted(t_forces, release_time + 1e-9)) - 1, 0)
    held = displacement < scenario.held_tolerance and touching >= 2
    # What the hand itself did during the hold: the motors' largest travel
    # from the release to the end (the CLIK's motors not yet frozen go on
    # following sigma; a frozen motor moves with its servo's compliance).
    t_motors, motor_log = data["motor_positions"]
    hold_start = min(int(np.searchsorted(t_motors, release_time)), len(t_motors) - 1)
    hold_travel = float(np.abs(motor_log[hold_start:] - motor_log[hold_start]).max())

    plant, context = final.plant, final.plant_context
    X_WO = plant.EvalBodyPoseInWorld(context, final.body)
    p_WBcm = X_WO @ final.body.default_spatial_inertia().get_com()
    center_P = final.X_WP.inverse() @ p_WBcm
    # The grasp's contacts: those that press on the object (a grazing pair
    # with no force is no contact of the grasp).
    contacts = [
        c for c in hand_object_contacts(final) if c.force @ c.normal > _TOUCH_FORCE
    ]
    quality = contact_quality(contacts, center_P, final.weight_P, spec.S_m @ S_s)
    _, motors = data["motor_positions"]
    model_quality = fingertip_model_quality(motors[-1], employed, S_s, final.weight_P)

    finger_points = {}
    for contact in contacts:
        if contact.finger is not None:
            finger_points.setdefault(contact.finger, []).append(contact.point)
    finger_points = {f: np.mean(p, axis=0) for f, p in finger_points.items()}
    area = None
    if scenario.grasp_type == "tripodal":
        triangle = [finger_points[f] for f in (0, 1, 2) if f in finger_points]
        area = (
            shape_measures.contact_polygon_area(np.array(triangle))
            if len(triangle) == 3
            else 0.0
        )
    line_distance = None
    if scenario.grasp_type == "bipodal" and 0 in finger_points and 1 in finger_points:
        line_distance = float(
            shape_measures.distance_point_to_line(
                center_P, finger_points[0], finger_points[1]
            )
        )
    t_frozen, frozen = data["frozen"]
    freeze_times = [
        float(t_frozen[np.argmax(column > 0.5)]) if column.any() else None
        for column in frozen.T
    ]
    if "held_at_release" in data:
        # Frozen by the hold at the release (scenario.hold "references"),
        # not by their currents: no freeze time.
        freeze_times = [
            None if held else t
            for t, held in zip(freeze_times, data["held_at_release"], strict=True)
        ]
    X_PO = final.X_WP.inverse() @ X_WO
    measure = syngrasp_measure(
        motors[-1],
        dataclasses.replace(start.object, p_PO=center_P, R_PO=X_PO.rotation().matrix()),
        employed,
        S_s,
        scenario.grasp_type,
        weight=final.weight_P,
    )
    employed_names = [f for f, e in zip(spec.fingers, employed, strict=True) if e]
    # The employed fingers touching the object model (gap <= 0.5 mm).
    measure["fingers_touching_model"] = [
        spec.fingers[f] for f in measure["fingers_touching_model"]
    ]
    touching_names = [
        f
        for f, force in zip(spec.fingers, forces[-1], strict=True)
        if force > _TOUCH_FORCE
    ]
    return {
        "grasp": scenario.grasp_type,
        "law": scenario.law,
        "quality_model": scenario.clik.quality_contacts,
        **measure,
        "fingers_touching_employed": len(measure["fingers_touching_model"]),
        "v_star_contacts": _finite(quality.v_star) if quality is not None else None,
        "feasible_contacts": bool(quality.feasible) if quality is not None else False,
        "v_star_model": _finite(model_quality.v_star),
        "held": bool(held),
        "max_object_displacement_m": displacement,
        "hold_motor_travel_rad": hold_travel,
        "closing_displacement_mm": 1e3 * closing,
        "employed": employed_names,
        "fingers_in_contact": touching_names,
        "employed_in_contact": [f for f in touching_names if f in employed_names],
        "employed_in_contact_at_release": [
            f
            for f, force in zip(spec.fingers, forces[at_release], strict=True)
            if f in employed_names and force > _TOUCH_FORCE
        ],
        "num_contacts": len(contacts),
        "contact_polygon_area_m2": area,
        "center_to_thumb_index_line_m": line_distance,
        "final_sigma": data["sigma"][1][-1].tolist(),
        "freeze_times_s": freeze_times,
        "preshape": start.entry.task,
    }
