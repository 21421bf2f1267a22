"""The package's systems have no witness functions, and Drake asks their
C++ side for them without a Python lookup; a subclass can still declare
some."""

from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem

import drake_synergy.systems
from drake_synergy.hands import models
from drake_synergy.systems import ActuationCut

DLR = models.hand_spec("dlr_hand_ii")


def _systems():
    for name in drake_synergy.systems.__all__:
        value = getattr(drake_synergy.systems, name)
        if isinstance(value, type) and issubclass(value, LeafSystem):
            yield value


def test_every_system_skips_the_python_witness_lookup():
    for system_class in _systems():
        # A C function: pybind11 remembers the name as not overridden.
        assert type(system_class.DoGetWitnessFunctions).__name__ == (
            "builtin_function_or_method"
        ), system_class


def _simulate(system, seconds=0.01):
    """``system`` beside a discrete plant (one unrestricted update a step,
    after each of which the Simulator asks every system for witnesses)."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, 1e-3)
    plant.Finalize()
    builder.AddSystem(system)
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(seconds)
    return simulator


def test_a_system_has_no_witness_functions():
    cut = ActuationCut(hand=DLR, finger="index", cut_time=0.0)
    simulator = _simulate(cut)
    context = cut.GetMyContextFromRoot(simulator.get_context())
    assert cut.GetWitnessFunctions(context) == []


def test_a_subclass_can_still_declare_witness_functions():
    class Watched(ActuationCut):
        calls = 0

        def DoGetWitnessFunctions(self, context):
            Watched.calls += 1
            return []

    _simulate(Watched(hand=DLR, finger="index", cut_time=0.0))
    assert Watched.calls >= 10
