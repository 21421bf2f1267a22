"""The paper's measurement of the final grasp, SynGrasp style, and the
grasp-shape measures of §V (Table II, Figs. 9-12).

Table II was computed in SynGrasp from the final hand configuration with one
contact per finger on the object model. Here, at the final measured motors
and the final object pose:

* one contact per employed finger, at its closest point to the object
  (s5fh.object_quality.ObjectContactModel: the finger's link geometry);
  normals from the object's surface; G about the object's centre;
* E_s the synergy-limited internal forces (S = S_m S_s, every motor);
* μ, f_min, f_max and k of s5fh.grasp_quality.GraspQualityModel (unchanged);
* V* with w = 0 (SynGrasp's own examples) and with the object's weight;
* beside it, V* over the employed fingers that touch the object model
  (gap <= TOUCH_GAP) only, with the same constants and w = 0
  (``v_star_touching``; None with fewer than two), and those fingers;
* the worst constraint margin -max_ij sigma_ij (N; > 0: every constraint
  holds with that much to spare) and the branch (feasible / violated);
* shapes: tripod triangle area (mm²), bipodal distance from the object
  centre to the thumb–index line (mm), five-finger polygon area (mm², in
  the contacts' best-fit plane) and its smallest interior angle (deg),
  lateral pinch offset (mm: the thumb's and the index's contacts' distance
  along the plate's faces, shape_measures.pinch_offset; two point contacts
  hold a plate of thickness t only if it is <= mu t), None unless both
  fingers are within PINCH_GAP_TOLERANCE of the plate (a dropped plate has
  no pinch).
"""

from __future__ import annotations

import math

import numpy as np

from drake_synergy.grasp import shape_measures
from drake_synergy.s5fh import object_quality as quality
from drake_synergy.s5fh.grasp_quality import GraspQualityModel
from drake_synergy.s5fh.object_geometry import ObjectModel
from drake_synergy.s5fh.synergy_clik import S5fhKinematics

# The lateral pinch is measured only with both fingers this close to the
# plate model (m).
PINCH_GAP_TOLERANCE = 1e-3
# An employed finger touches the object model when its closest point's gap
# is at most this (m; < 0 inside).
TOUCH_GAP = 5e-4


def syngrasp_measure(
    m,
    obj: ObjectModel,
    employed,
    S_s,
    grasp_type: str,
    weight=(0.0, 0.0, 0.0),
    model: GraspQualityModel | None = None,
    kinematics: S5fhKinematics | None = None,
    max_iter: int = 200,
) -> dict:
    """The measures of one final grasp (SI in, the JSON's units out)."""
    model = model if model is not None else GraspQualityModel()
    kinematics = kinematics or S5fhKinematics()
    fingers = np.flatnonzero(np.asarray(employed, dtype=bool))
    contacts = quality.ObjectContactModel(kinematics).contacts(m, obj, fingers)
    S = kinematics.S_m @ np.asarray(S_s, dtype=float)
    out = {}
    for key, w in (("", np.zeros(3)), ("_weight", np.asarray(weight, dtype=float))):
        wrench = np.concatenate([w, np.zeros(3)])
        q = quality.grasp_quality(
            contacts, obj.p_PO, S, wrench, model, max_iter=max_iter
        )
        out["v_star" + key] = q.v_star
        out["margin_n" + key] = float(-q.terms.max())
        out["branch" + key] = "feasible" if q.terms.max() < 0 else "violated"
    touching = [c for c in contacts if c.distance <= TOUCH_GAP]
    out["v_star_touching"] = None
    if len(touching) >= 2:
        q = quality.grasp_quality(
            touching, obj.p_PO, S, np.zeros(6), model, max_iter=max_iter
        )
        out["v_star_touching"] = q.v_star
    out["fingers_touching_model"] = [int(c.finger) for c in touching]
    gaps = {int(c.finger): c.distance for c in contacts}
    out["contact_gaps_mm"] = {f: 1e3 * d for f, d in gaps.items()}
    out["contact_bodies"] = {int(c.finger): c.body for c in contacts}
    points = {int(c.finger): c.object_point for c in contacts}
    normals = {int(c.finger): c.normal for c in contacts}
    out["area_mm2"] = None
    out["line_distance_mm"] = None
    out["polygon_area_mm2"] = None
    out["polygon_min_angle_deg"] = None
    out["pinch_offset_mm"] = None
    if grasp_type == "tripodal":
        out["area_mm2"] = 1e6 * float(
            shape_measures.contact_polygon_area(
                np.array([points[f] for f in (0, 1, 2)])
            )
        )
    if grasp_type == "bipodal":
        out["line_distance_mm"] = 1e3 * float(
            shape_measures.distance_point_to_line(obj.p_PO, points[0], points[1])
        )
    if grasp_type == "lateral" and max(gaps[0], gaps[1]) <= PINCH_GAP_TOLERANCE:
        out["pinch_offset_mm"] = 1e3 * shape_measures.pinch_offset(
            points[0], normals[0], points[1]
        )
    if len(points) >= 5:
        area, angle = shape_measures.polygon_area_and_min_angle(
            np.array(list(points.values()))
        )
        out["polygon_area_mm2"] = 1e6 * area
        out["polygon_min_angle_deg"] = math.degrees(angle)
    return out
