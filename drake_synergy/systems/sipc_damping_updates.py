"""The s-IPC's damping design as Drake state: eq. (8)'s D, held and refreshed.

A mixin of systems.SipcController (it reads the controller's plant,
gains and evaluation cache entry): D is designed at the initialization
event and every ``params.damping_period`` from the current configuration
and ``X_WO_desired`` into discrete state; with ``damping_period = 0`` it is
designed anew at every evaluation instead.
"""

from __future__ import annotations

from drake_synergy.object_mapping.sipc_damping import (
    sipc_damping_kernel,
    stiffness_block,
)
from drake_synergy.object_mapping.sipc_frame import object_frame


class SipcDampingUpdates:
    """The damping state's declaration, design and refresh (see the module
    docstring)."""

    def _declare_damping(self):
        period = self._params.damping_period
        if period == 0.0:
            self._damping_state = None
            return
        q0 = self._plant.GetPositions(self._plant.CreateDefaultContext())
        tips0 = self._control.tip_positions(q0)
        frame0 = object_frame(tips0)
        D0 = self._damping_matrix(q0, tips0, frame0, frame0.R)
        self._damping_state = self.DeclareDiscreteState(D0.reshape(-1))
        self.DeclareInitializationDiscreteUpdateEvent(self._update_damping)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update_damping)

    def _damping_matrix(self, q, tips, frame, R_des, J_ind=None):
        """D of eq. (8) at positions q (tips, their frame and J_ind at q)."""
        plant, context = self._plant, self._plant_context
        self._control.set_positions(q)
        if J_ind is None:
            J_ind = self._control.tips_and_independent_jacobian(q)[1].copy()
        M = plant.CalcMassMatrix(context)
        M_ind = self._C_v.T @ M @ self._C_v
        K_x = self._fixed_K_x
        if K_x is None:
            K_x = stiffness_block(self._K_t, self._K_r, self._K_hc, R_des)
        return sipc_damping_kernel(
            tips,
            frame.x,
            frame.W_omega,
            J_ind,
            M_ind,
            K_x,
            self._xi,
            float(self._params.joint_damping),
        )

    def _current_damping(self, context, ev):
        if self._damping_state is None:
            return self._damping_matrix(ev.q, ev.tips, ev.frame, ev.R_des, ev.J_ind)
        flat = context.get_discrete_state(self._damping_state).value()
        return flat.reshape(self._n_ind, self._n_ind)

    def _update_damping(self, context, discrete_state):
        ev = self._evaluation.Eval(context)
        D = self._damping_matrix(ev.q, ev.tips, ev.frame, ev.R_des, ev.J_ind)
        discrete_state.get_mutable_vector(self._damping_state).SetFromVector(
            D.reshape(-1)
        )

    def GetDampingMatrix(self, context):
        """The damping matrix D (n_ind x n_ind) that ``actuation`` uses now.

        Rows and columns follow ``hand.independent_joint_names``.
        """
        return self._current_damping(context, self._evaluation.Eval(context)).copy()
