"""Bad input: a clear error naming the field and the allowed values, raised
before any simulation, and no output file left behind."""

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant

from drake_synergy.apps import main as cli
from drake_synergy.experiments.salvietti import scenarios
from drake_synergy.hands import kinematics, models
from drake_synergy.synergies.basis import load_synergies

# (id, extra CLI arguments of `drake-synergy run`, expected words).
RUN_CASES = [
    ("unknown scenario", ["no_such_run"], ["unknown scenario", "sipc_ball_grasp"]),
    ("unknown key", ["--set", "controller.gain=2"], ["unknown key", "preload"]),
    ("unknown top key", ["--set", "speed=2"], ["unknown key", "duration"]),
    ("wrong type", ["--set", "duration=fast"], ["duration", "expected a value"]),
    ("negative mass", ["--set", "object.mass=-0.1"], ["object.mass", "> 0"]),
    ("negative radius", ["--set", "object.scale=-1"], ["object.scale", "> 0"]),
    ("negative stiffness", ["--set", "controller.params.K_t=[-1,1,1]"], ["K_t", "> 0"]),
    (
        "negative time step",
        ["--set", "plant_config.time_step=-0.001"],
        ["time_step", "> 0"],
    ),
    ("xi <= 0", ["--set", "controller.params.xi=0"], ["xi", "> 0"]),
    ("too many synergies", ["--set", "num_synergies=40"], ["num_synergies", "<= 16"]),
    ("unknown hand", ["--set", "hand=shadow_hand"], ["hand", "dlr_hand_ii"]),
    ("duration <= 0", ["--duration", "0"], ["duration", "> 0"]),
    (
        "loss finger not in hand",
        ["sipc_ball_grasp_contact_loss", "--set", "contact_loss.finger=little"],
        ["contact_loss.finger", "'ring'"],
    ),
    (
        "object inside the hand",
        ["--set", "object.position_in_palm=[0,0.07,0.074]"],
        ["object.position_in_palm", "inside the hand"],
    ),
    ("unknown object", ["--set", "object.name=teapot"], ["object.name", "ball"]),
    ("bad synergy file", ["--set", "synergies=/no/such.csv"], ["synergies", "CSV"]),
]


@pytest.mark.parametrize(
    "args, words", [c[1:] for c in RUN_CASES], ids=[c[0] for c in RUN_CASES]
)
def test_run_rejects_bad_input_before_simulating(args, words, tmp_path, capsys):
    if not args or args[0].startswith("-"):
        args = ["sipc_ball_grasp", *args]
    metrics = tmp_path / "metrics.json"
    html = tmp_path / "replay.html"
    code = cli.main(
        ["run", *args, "--quiet", "--metrics", str(metrics), "--html", str(html)]
    )
    assert code == 2
    err = capsys.readouterr().err
    for word in words:
        assert word in err, err
    assert list(tmp_path.iterdir()) == []  # nothing written, not even partly


def test_unwritable_output_path(tmp_path, capsys):
    target = tmp_path / "missing" / "metrics.json"
    assert cli.main(["run", "sipc_ball_grasp", "--metrics", str(target)]) == 2
    assert "--metrics" in capsys.readouterr().err and not target.parent.exists()


def test_unknown_yaml_key_in_a_scenario_file():
    text = "mine:\n  hand: dlr_hand_ii\n  stiffness: 3\n"
    with pytest.raises(ValueError, match="stiffness"):
        scenarios.load_scenario("mine", text=text)


def test_synergy_matrix_of_wrong_shape_or_with_nan(tmp_path):
    wrong = tmp_path / "wrong.csv"
    np.savetxt(wrong, np.ones((19, 2)), delimiter=",")
    with pytest.raises(ValueError, match="20"):
        load_synergies(wrong)
    nan = tmp_path / "nan.csv"
    data = np.ones((20, 2))
    data[3, 1] = np.nan
    np.savetxt(nan, data, delimiter=",")
    with pytest.raises(ValueError, match="(?i)nan|finite"):
        load_synergies(nan)
    ok = tmp_path / "ok.csv"
    np.savetxt(ok, np.ones((20, 2)), delimiter=",")
    with pytest.raises(ValueError, match=r"\bn\b"):
        load_synergies(ok, n=3)


def test_clik_gain_above_the_stability_bound():
    from drake_synergy.systems.s5fh_synergy_clik import S5fhSynergyClik

    S_s = np.linalg.qr(np.random.default_rng(0).normal(size=(9, 3)))[0]
    with pytest.raises(ValueError, match="k"):
        S5fhSynergyClik(
            synergies_S_s=S_s, motor_mean=np.full(9, 0.3), x_d=np.zeros(15), k=1e9
        )


def test_unknown_finger_and_frame_names():
    spec = models.hand_spec("dlr_hand_ii")
    with pytest.raises(ValueError, match="finger must be one of"):
        spec.finger_index("pinky")
    plant = MultibodyPlant(0.0)
    instance = models.add_hand(plant, "dlr_hand_ii")
    plant.Finalize()
    import dataclasses

    wrong = dataclasses.replace(
        spec, tip_frames=("thumb_tip", "nail", "middle_tip", "ring_tip")
    )
    with pytest.raises(ValueError, match="'nail'.*index_tip"):
        kinematics.fingertip_positions(
            plant, plant.CreateDefaultContext(), wrong, instance
        )


def test_meshcat_binds_localhost_and_warns_when_exposed():
    from drake_synergy import replay

    meshcat = replay.make_meshcat()
    assert "localhost" in meshcat.web_url()
    with pytest.warns(UserWarning, match="binds to 0.0.0.0"):
        replay.make_meshcat("0.0.0.0")


@pytest.mark.parametrize("which", ["sipc", "joint_impedance", "s5fh_servo"])
def test_controllers_refuse_to_command_nan(which):
    from pydrake.math import RigidTransform

    from drake_synergy.systems.finite_guard import NonFiniteCommandError
    from drake_synergy.systems.joint_impedance import JointImpedanceController
    from drake_synergy.systems.s5fh_motor_servo import S5fhMotorServo
    from drake_synergy.systems.sipc_controller import SipcController

    if which == "s5fh_servo":
        dut = S5fhMotorServo()
        n_x, n_ref = 40, 9
    elif which == "sipc":
        dut = SipcController(models.hand_spec("dlr_hand_ii"))
        n_x = 32
    else:
        dut = JointImpedanceController(
            hand=models.hand_spec("dlr_hand_ii"), kp=1.0, kd=0.1
        )
        n_x, n_ref = 32, 12
    dut.set_name(f"my_{which}")
    context = dut.CreateDefaultContext()
    state = np.full(n_x, 0.2)
    state[5] = np.nan  # a broken joint sensor
    dut.GetInputPort("hand_state").FixValue(context, state)
    if which == "sipc":
        dut.GetInputPort("X_WO_desired").FixValue(context, RigidTransform())
        dut.GetInputPort("rest_lengths").FixValue(context, np.full(4, 0.05))
    else:
        name = "motor_references" if which == "s5fh_servo" else "joint_references"
        dut.GetInputPort(name).FixValue(context, np.zeros(n_ref))
    context.SetTime(0.25)
    pattern = rf"my_{which}\.(actuation|hand_state).*t = 0\.2500"
    with pytest.raises(NonFiniteCommandError, match=pattern):
        dut.GetOutputPort("actuation").Eval(context)


def test_s5fh_clik_refuses_a_non_finite_motor_reading():
    """The S5FH's C++ servos pass their inputs on; the CLIK that feeds them
    stops the run on a broken motor reading."""
    from drake_synergy.s5fh import grasp_library
    from drake_synergy.systems.finite_guard import NonFiniteCommandError
    from drake_synergy.systems.s5fh_synergy_clik import S5fhSynergyClik

    S_s, m_bar, _ = grasp_library.load_s5fh_synergies()
    dut = S5fhSynergyClik(
        synergies_S_s=S_s,
        motor_mean=m_bar,
        x_d=np.zeros(15),
        employed=[True] * 5,
        k=100.0,
        alpha_c=0.01,
        alpha_q=0.0,
        period=1e-3,
    )
    dut.set_name("my_clik")
    context = dut.CreateDefaultContext()
    m = np.full(9, 0.1)
    m[2] = np.inf
    dut.GetInputPort("motor_positions").FixValue(context, m)
    dut.GetInputPort("motor_currents").FixValue(context, np.zeros(9))
    context.SetTime(0.5)
    with pytest.raises(
        NonFiniteCommandError, match=r"my_clik\.motor_positions.*t = 0\.5000"
    ):
        dut.EvalUniquePeriodicDiscreteUpdate(context)
