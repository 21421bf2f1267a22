"""What an SipcController computes once per input change (its cache
entry's value): kinematics, spring and gravity terms."""

from __future__ import annotations

import numpy as np

from drake_synergy.object_mapping.sipc_frame import ObjectFrame, pose_vector_kernel


def telemetry_layout(n_fingers):
    """((name, size), ...) of the s-IPC's ``telemetry`` vector, in order."""
    return (
        ("X_WO", 7),
        ("object_wrench", 6),
        ("connection_forces", n_fingers),
        ("potential_energy", 1),
    )


class Evaluation:
    """Everything that depends on the inputs only, computed once per change.

    Attributes:
        q: Hand positions (n_q,), rad.
        v_ind: Velocities of the independent joints (n_ind,), rad/s.
        tips: Fingertip positions in world (n, 3), m.
        J_ind: Stacked fingertip Jacobians (3n, n_ind) w.r.t. the
            independent joints, J C.
        gravity_ind: Gravity compensation C^T (-tau_g) (n_ind,), N·m.
        spring_ind: -(dV_d/dtheta)^T on the independent joints (n_ind,), N·m.
        frame: The sipc.ObjectFrame of the tips (on R, x, singular and
            W_omega below), built when read (the control ticks do not).
        R, x, W_omega: The virtual object frame and its tip derivative.
        singular: Whether the frame rule is singular at the tips.
        R_des: Desired object rotation in world (3, 3).
        object_wrench: [torque; force] of the spatial spring (6,).
        connection_forces: (n,), N.
        potential_energy: V_d, J.
    """

    __slots__ = (
        "q",
        "v_ind",
        "tips",
        "J_ind",
        "gravity_ind",
        "spring_ind",
        "singular",
        "R",
        "x",
        "W_omega",
        "R_des",
        "object_wrench",
        "connection_forces",
        "potential_energy",
    )

    def __init__(self, n_fingers, n_q, n_v, n_ind):
        self.q = np.zeros(n_q)
        self.v_ind = np.zeros(n_ind)
        self.tips = np.zeros((n_fingers, 3))
        self.J_ind = np.zeros((3 * n_fingers, n_ind))
        self.gravity_ind = np.zeros(n_ind)
        self.spring_ind = np.zeros(n_ind)
        self.singular = False
        self.R = np.eye(3)
        self.x = np.zeros(3)
        self.W_omega = np.zeros((3, 3 * n_fingers))
        self.R_des = np.eye(3)
        self.object_wrench = np.zeros(6)
        self.connection_forces = np.zeros(n_fingers)
        self.potential_energy = 0.0

    @property
    def frame(self) -> ObjectFrame:
        return ObjectFrame(
            R=self.R, x=self.x, singular=self.singular, W_omega=self.W_omega
        )

    def write_telemetry(self, out):
        """Writes the telemetry vector (telemetry_layout's order) into out:
        X_WO as [x, y, z, qw, qx, qy, qz], the wrench, the connection
        forces and V_d."""
        pose_vector_kernel(self.R, self.x, out)
        out[7:13] = self.object_wrench
        out[13:-1] = self.connection_forces
        out[-1] = self.potential_energy
