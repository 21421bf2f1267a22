"""The LeafSystems of both papers, one a file, each docstring opening with its
port diagram; re-exported here as pydrake.systems.primitives does its systems.

Salvietti et al.: SynergySource (or SynergySliders) → VirtualSphereMapper →
SphereToSipcReference → SipcController; the eq. (5) baseline
JointReferenceIntegrator → JointImpedanceController. Ficuciello et al.:
S5fhSynergyClik (configured by S5fhClikConfig) → ReferenceRamp →
S5fhMotorServo / S5fhLinearMotorServo (configured by S5fhServoConfig).
Shared: ActuationCut, ContactNormalPower, FingertipPull, JointSensorNoise,
ObjectSupport (configured by ObjectSupportConfig), SignalRecorder,
PoseToVector, ReplayOverlay.
"""

from pydrake.systems.framework import LeafSystem

from drake_synergy.systems.actuation_cut import ActuationCut
from drake_synergy.systems.fingertip_pull import FingertipPull
from drake_synergy.systems.joint_impedance import (
    JointImpedanceController,
    JointReferenceIntegrator,
)
from drake_synergy.systems.joint_noise import JointSensorNoise
from drake_synergy.systems.monitors import (
    ContactNormalPower,
    FingerForces,
    PoseToVector,
)
from drake_synergy.systems.object_support import ObjectSupport
from drake_synergy.systems.object_support_config import (
    Disturbance,
    ObjectSupportConfig,
)
from drake_synergy.systems.recorder import SignalRecorder
from drake_synergy.systems.reference_ramp import ReferenceRamp
from drake_synergy.systems.replay_overlay import ReplayOverlay
from drake_synergy.systems.s5fh_clik_config import S5fhClikConfig
from drake_synergy.systems.s5fh_motor_servo import (
    S5fhLinearMotorServo,
    S5fhMotorServo,
)
from drake_synergy.systems.s5fh_servo_config import S5fhServoConfig
from drake_synergy.systems.s5fh_synergy_clik import S5fhSynergyClik
from drake_synergy.systems.sipc_controller import SipcController
from drake_synergy.systems.sphere_to_sipc_reference import SphereToSipcReference
from drake_synergy.systems.synergy_sliders import SynergySliders
from drake_synergy.systems.synergy_source import SynergySource
from drake_synergy.systems.virtual_sphere_mapper import VirtualSphereMapper

__all__ = [
    "ActuationCut",
    "ContactNormalPower",
    "Disturbance",
    "FingerForces",
    "FingertipPull",
    "JointImpedanceController",
    "JointReferenceIntegrator",
    "JointSensorNoise",
    "ObjectSupport",
    "ObjectSupportConfig",
    "PoseToVector",
    "ReferenceRamp",
    "ReplayOverlay",
    "S5fhClikConfig",
    "S5fhLinearMotorServo",
    "S5fhMotorServo",
    "S5fhServoConfig",
    "S5fhSynergyClik",
    "SignalRecorder",
    "SipcController",
    "SphereToSipcReference",
    "SynergySliders",
    "SynergySource",
    "VirtualSphereMapper",
]


def _skip_python_witness_lookup(system_class) -> None:
    """Lets Drake's (empty) witness functions of a Python system run without
    a Python lookup.

    After every unrestricted update (each step of a discrete plant) the
    Simulator asks every system for its witness functions; pydrake's
    LeafSystem looks for a Python override ``DoGetWitnessFunctions`` on the
    object, and since pydrake binds no such method that pybind11 could
    remember as "not overridden", the lookup fails anew every time (about
    1 µs per Python system per step). A C function under that name is what
    pybind11 remembers as not overridden: Drake's own implementation (no
    witness functions) then runs at once. A subclass that declares witness
    functions by defining ``DoGetWitnessFunctions`` is unaffected.
    """
    if "DoGetWitnessFunctions" not in vars(system_class):
        system_class.DoGetWitnessFunctions = len


for _name in __all__:
    _class = globals()[_name]
    if isinstance(_class, type) and issubclass(_class, LeafSystem):
        _skip_python_witness_lookup(_class)
