"""Why the five-finger V* of Table II stays on the violated branch: the
dimension of the synergy-limited internal forces E_s.

Quoted by benchmarks/ficuciello_table2_results.md (the physics caps).

For the final grasp of each grasp (trial 0, gradient law), the SynGrasp-style
V* (w = 0, one contact per employed finger on the object model at the final
motors and object pose) with the internal forces allowed by the 3 synergies
(S = S_m S_s: what Table II measures), by the 9 motors (S = S_m) and by the
20 joints (S = I): dim E, V*, the worst constraint margin (N) and branch.

    python benchmarks/investigations/ficuciello_physics_cap.py [grasp ...]
"""

from __future__ import annotations

import dataclasses
import sys

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform

from drake_synergy.experiments.ficuciello import grasp_plant, grasp_run, scenarios
from drake_synergy.grasp import grasp_matrix
from drake_synergy.s5fh import object_quality
from drake_synergy.s5fh.grasp_quality import (
    GraspQualityModel,
    synergy_internal_force_basis,
)
from drake_synergy.s5fh.synergy_clik import S5fhKinematics

GRASPS = ("tripodal", "sphere_five_finger", "cylinder_five_finger")


def main(names=GRASPS) -> None:
    kinematics = S5fhKinematics()
    model = GraspQualityModel()
    for name in names:
        scenario = scenarios.load_grasp_scenario(name, "centroid_quality")
        start = grasp_plant.grasp_start(scenario)
        run = grasp_run.run_grasp(scenario)
        m = run.logs["motor_positions"][1][-1]
        state = run.logs["object_state"][1][-1]
        X_WO = RigidTransform(
            Quaternion(state[:4] / np.linalg.norm(state[:4])), state[4:7]
        )
        X_PO = scenario.X_WP.GetDeterministicValue().inverse() @ X_WO
        # The placed object model, moved to where the run left the object.
        obj = dataclasses.replace(
            start.object, R_PO=X_PO.rotation().matrix(), p_PO=X_PO.translation()
        )
        fingers = np.flatnonzero(start.employed)
        contacts = object_quality.ObjectContactModel(kinematics).contacts(
            m, obj, fingers
        )
        points = np.array([c.object_point for c in contacts])
        G = grasp_matrix.grasp_matrix(points, obj.p_PO)
        J = np.vstack([c.jacobian for c in contacts])
        for label, S in (
            ("E_s, 3 synergies", kinematics.S_m @ start.S_s),
            ("E_m, 9 motors", kinematics.S_m),
            ("E, 20 joints", np.eye(20)),
        ):
            E = synergy_internal_force_basis(
                G, J, S, model.contact_stiffness, model.joint_stiffness
            )
            q = object_quality.grasp_quality(
                contacts, obj.p_PO, S, np.zeros(6), model, max_iter=200
            )
            margin = -q.terms.max()
            branch = "feasible" if margin > 0 else "violated"
            print(
                f"{name:22s} {label:17s} dim E = {E.shape[1]:2d}  V* = "
                f"{q.v_star:9.3g}  margin = {margin:6.2f} N  {branch}"
            )


if __name__ == "__main__":
    main(sys.argv[1:] or GRASPS)
