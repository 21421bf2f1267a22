"""A Drake system that plays a synergy activation profile."""

from pydrake.systems.framework import LeafSystem

from drake_synergy.synergies.profiles import make_evaluator


class SynergySource(LeafSystem):
    """Outputs the synergy activations z(t) of a profile and their rate.

    .. pydrake_system::

        name: SynergySource
        output_ports:
        - z
        - zdot

    Both outputs depend on the context time only; zdot is the exact time
    derivative of z (see `drake_synergy.synergies.profiles.evaluate`).

    Args:
        n_z: Number of synergies (size of both outputs), >= 1.
        profile: A Knots, Ramp or Sinusoid profile of n_z values.
    """

    def __init__(self, *, n_z, profile):
        super().__init__()
        # Immutable calculator built from the parameters (no state).
        self._evaluate = make_evaluator(profile, n_z)
        time_only = {self.time_ticket()}
        self._z_port = self.DeclareVectorOutputPort(
            "z", n_z, self._calc_z, prerequisites_of_calc=time_only
        )
        self._zdot_port = self.DeclareVectorOutputPort(
            "zdot", n_z, self._calc_zdot, prerequisites_of_calc=time_only
        )

    def _calc_z(self, context, output):
        z, _ = self._evaluate(context.get_time())
        output.SetFromVector(z)

    def _calc_zdot(self, context, output):
        _, zdot = self._evaluate(context.get_time())
        output.SetFromVector(zdot)

    @staticmethod
    def AddToBuilder(*, builder, n_z, profile, name="synergy_source"):
        """Adds a SynergySource named `name` to `builder` and returns it."""
        return builder.AddNamedSystem(name, SynergySource(n_z=n_z, profile=profile))
