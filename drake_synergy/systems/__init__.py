"""The LeafSystems of both papers, one a file, each docstring opening with its
port diagram; re-exported here as pydrake.systems.primitives does its systems.

Salvietti et al.: SynergySource (or SynergySliders) → VirtualSphereMapper →
SphereToSipcReference → SipcController; the eq. (5) baseline
JointReferenceIntegrator → JointImpedanceController. Ficuciello et al.:
S5fhSynergyClik → ReferenceRamp → S5fhMotorServo / S5fhLinearMotorServo.
Shared: ActuationCut, JointSensorNoise, ObjectSupport, SignalRecorder,
PoseToVector, ReplayOverlay.
"""

from drake_synergy.systems.actuation_cut import ActuationCut
from drake_synergy.systems.joint_impedance import (
    JointImpedanceController,
    JointReferenceIntegrator,
)
from drake_synergy.systems.joint_noise import JointSensorNoise
from drake_synergy.systems.monitors import FingerForces, PoseToVector
from drake_synergy.systems.object_support import ObjectSupport
from drake_synergy.systems.recorder import SignalRecorder
from drake_synergy.systems.reference_ramp import ReferenceRamp
from drake_synergy.systems.replay_overlay import ReplayOverlay
from drake_synergy.systems.s5fh_motor_servo import (
    S5fhLinearMotorServo,
    S5fhMotorServo,
)
from drake_synergy.systems.s5fh_synergy_clik import S5fhSynergyClik
from drake_synergy.systems.sipc_controller import SipcController
from drake_synergy.systems.sphere_to_sipc_reference import SphereToSipcReference
from drake_synergy.systems.synergy_sliders import SynergySliders
from drake_synergy.systems.synergy_source import SynergySource
from drake_synergy.systems.virtual_sphere_mapper import VirtualSphereMapper

__all__ = [
    "ActuationCut",
    "FingerForces",
    "JointImpedanceController",
    "JointReferenceIntegrator",
    "JointSensorNoise",
    "ObjectSupport",
    "PoseToVector",
    "ReferenceRamp",
    "ReplayOverlay",
    "S5fhLinearMotorServo",
    "S5fhMotorServo",
    "S5fhSynergyClik",
    "SignalRecorder",
    "SipcController",
    "SphereToSipcReference",
    "SynergySliders",
    "SynergySource",
    "VirtualSphereMapper",
]
