"""The force-closure cost V along a recorded S5FH grasp run (Fig. 7's V(t)).

At every logged sample (thinned to ``period``): Table II's measure V* (the
SynGrasp-style one of syngrasp_measure: one contact per employed finger at
its closest point to the object model at the logged object pose, E_s =
E S_m S_s, w = 0) and the proprioceptive pads model's V* (s5fh.pad_quality,
the same E_s and w at the logged motors), beside the controller's own V (its
``quality`` output, refreshed every quality_period; NaN under the centroid
law, which computes none). A law descends the measured V when the two
curves fall together.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform, RotationMatrix

from drake_synergy.s5fh import object_quality, pad_quality
from drake_synergy.s5fh.grasp_quality import GraspQualityModel
from drake_synergy.s5fh.synergy_clik import S5fhKinematics

# Fig. 7's V(t) sampling period (s).
TRACE_PERIOD = 0.02


def v_traces(scenario, start, logs, period: float = TRACE_PERIOD) -> dict:
    """{"measured": (t, V*), "pads": (t, V*), "controller": (t, V)} of a
    run's logs (grasp_run.GraspRun.logs) and its GraspStart."""
    kinematics = S5fhKinematics()
    model = GraspQualityModel()
    contacts = object_quality.ObjectContactModel(kinematics)
    pads = pad_quality.PadQualityModel(kinematics, start.S_s, start.employed, model)
    S = kinematics.S_m @ start.S_s
    fingers = np.flatnonzero(start.employed)
    X_PW = scenario.X_WP.GetDeterministicValue().inverse()
    t_m, motors = logs["motor_positions"]
    t_o, states = logs["object_state"]
    chosen = _thinned(t_m, period)
    free = np.ones(motors.shape[1], dtype=bool)
    measured, padded = [], []
    for k in chosen:
        state = states[min(int(np.searchsorted(t_o, t_m[k])), len(t_o) - 1)]
        X_WO = RigidTransform(
            Quaternion(state[:4] / np.linalg.norm(state[:4])), state[4:7]
        )
        X_PO = X_PW @ X_WO
        obj = dataclasses.replace(
            start.object,
            p_PO=X_PO.translation(),
            R_PO=RotationMatrix(X_PO.rotation()).matrix(),
        )
        found = contacts.contacts(motors[k], obj, fingers)
        measured.append(
            object_quality.grasp_quality(found, obj.p_PO, S, np.zeros(6), model).v_star
        )
        padded.append(pads.quality(motors[k], free).v_star)
    t_q, quality = logs["quality"]
    return {
        "measured": (t_m[chosen], np.array(measured)),
        "pads": (t_m[chosen], np.array(padded)),
        "controller": (t_q, np.asarray(quality).reshape(-1)),
    }


def _thinned(times, period) -> np.ndarray:
    """Indices of ``times`` at least ``period`` apart, the last included."""
    chosen, last = [], -np.inf
    for k, t in enumerate(times):
        if t - last >= period - 1e-9:
            chosen.append(k)
            last = t
    if chosen[-1] != len(times) - 1:
        chosen.append(len(times) - 1)
    return np.array(chosen, dtype=int)
