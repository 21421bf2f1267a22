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
    from drake_synergy.systems import S5fhClikConfig, S5fhSynergyClik

    S_s = np.linalg.qr(np.random.default_rng(0).normal(size=(9, 3)))[0]
    with pytest.raises(ValueError, match="k"):
        S5fhSynergyClik(
            S5fhClikConfig(k=1e9),
            synergies_S_s=S_s,
            motor_mean=np.full(9, 0.3),
            x_d=np.zeros(15),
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
    from drake_synergy.systems import S5fhClikConfig, S5fhSynergyClik
    from drake_synergy.systems.finite_guard import NonFiniteCommandError

    S_s, m_bar, _ = grasp_library.load_s5fh_synergies()
    dut = S5fhSynergyClik(
        S5fhClikConfig(k=100.0, alpha_c=0.01, alpha_q=0.0, period=1e-3),
        synergies_S_s=S_s,
        motor_mean=m_bar,
        x_d=np.zeros(15),
        employed=[True] * 5,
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


# --- Scenario files: every bad input one line naming the file, the scenario
# and the field, before any simulation.

# A scenario of one's own (the README's), with one line to spoil.
GOOD_SCENARIO = """\
mine:
  hand: dlr_hand_ii
  initial_positions: [0.0, 0.061, 0.567, 0.138, 0.231, 1.094,
                      0.0, -0.048, 0.679, -0.138, 0.231, 1.094]
  object: { name: ball, position_in_palm: [0.0, 0.0924, 0.074] }
  duration: 0.1
"""


@pytest.fixture
def no_simulation(monkeypatch):
    """Fails a test whose command reaches a simulation."""
    from drake_synergy.experiments.ficuciello import grasp_run
    from drake_synergy.experiments.salvietti import runs

    def simulated(*args, **kwargs):
        raise AssertionError("simulated despite a bad input")

    monkeypatch.setattr(runs, "run_scenario", simulated)
    monkeypatch.setattr(grasp_run, "run_grasp", simulated)


def _one_line_error(argv, capsys) -> str:
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err


@pytest.mark.parametrize(
    "old, new, field, value",
    [
        ("0.061, 0.567", ".nan, 0.567", "initial_positions[1]", "nan"),
        ("0.0924, 0.074]", "0.0924, .inf]", "object.position_in_palm[2]", "inf"),
        ("duration: 0.1", "duration: 0.1\n  log_period: .nan", "log_period", "nan"),
        (
            "duration: 0.1",
            "duration: 0.1\n  X_WP: { translation: [0, -.inf, 0.3] }",
            "X_WP.translation[1]",
            "-inf",
        ),
        (
            "duration: 0.1",
            "duration: 0.1\n  controller: !Sipc { params: { K_t: [1, .nan, 1] } }",
            "controller.params.K_t[1]",
            "nan",
        ),
        (
            "duration: 0.1",
            "duration: 0.1\n  disturbances: [{ force: [0, 0, .nan], end: 1.0 }]",
            "disturbances[0].force[2]",
            "nan",
        ),
    ],
    ids=["initial_positions", "position", "log_period", "X_WP", "K_t", "disturbance"],
)
def test_non_finite_field_in_a_file(
    old, new, field, value, tmp_path, capsys, no_simulation
):
    path = tmp_path / "mine.yaml"
    path.write_text(GOOD_SCENARIO.replace(old, new, 1))
    err = _one_line_error(["run", str(path), "--quiet"], capsys)
    assert f"{path}: scenario 'mine': scenario field {field} must be a finite" in err
    assert f"got {value}" in err


def test_non_finite_value_of_set_names_the_shipped_file(capsys, no_simulation):
    argv = ["run", "sipc_ball_grasp", "--set", "profile.end=[.nan, 0]"]
    err = _one_line_error(argv, capsys)
    assert "sipc.scenarios.yaml: scenario 'sipc_ball_grasp': " in err
    assert "scenario field profile.end[0] must be a finite number" in err


@pytest.mark.parametrize("value", ["inf", "nan"])
def test_duration_inf_has_its_own_message(value, capsys, no_simulation):
    err = _one_line_error(["run", "sipc_ball_grasp", "--duration", value], capsys)
    # The flag the user typed, not the scenario's field.
    assert err.startswith(
        f"drake-synergy run: error: --duration must be a finite time (s), got {value}"
    )
    assert "--interactive" in err and "> 0" not in err


def test_field_errors_name_the_file_and_the_scenario(tmp_path, capsys, no_simulation):
    path = tmp_path / "x.yaml"
    path.write_text("foo:\n  object: { name: ball, mass: -1.0 }\n")
    err = _one_line_error(["run", str(path)], capsys)
    assert err == (
        f"drake-synergy run: error: {path}: scenario 'foo': scenario field "
        "object.mass must be > 0 (kg), got -1.0\n"
    )
    # A bare scenario (the file is the scenario): the file alone.
    path.write_text("duration: -1.0\n")
    err = _one_line_error(["run", str(path)], capsys)
    assert f"error: {path}: scenario field duration must be > 0" in err


@pytest.mark.parametrize(
    "text, key, lines",
    [
        ("mine:\n  duration: 0.1\nmine:\n  duration: 0.2\n", "mine", (1, 3)),
        (
            "mine:\n  hand: dlr_hand_ii\n  duration: 0.1\n  duration: 0.2\n",
            "mine.duration",
            (3, 4),
        ),
        (
            "mine:\n  object:\n    name: ball\n    mass: 1\n    mass: 2\n",
            "mine.object.mass",
            (4, 5),
        ),
    ],
    ids=["top level", "in a scenario", "nested"],
)
def test_duplicate_key_names_both_lines(
    text, key, lines, tmp_path, capsys, no_simulation
):
    path = tmp_path / "dup.yaml"
    path.write_text(text)
    err = _one_line_error(["run", f"{path}:mine"], capsys)
    first, again = lines
    assert f"{path}:{again}: duplicate key {key} (first at line {first})" in err


def test_merge_keys_are_no_duplicates(tmp_path):
    # YAML's way to reuse a scenario (the shipped files do it) is no repeat.
    path = tmp_path / "anchors.yaml"
    path.write_text(
        GOOD_SCENARIO.replace("mine:", "mine: &mine", 1)
        + "longer:\n  <<: *mine\n  duration: 0.2\n"
    )
    assert scenarios.load_scenario(f"{path}:longer").duration == pytest.approx(0.2)


@pytest.mark.parametrize(
    "text", ["", "\n# only a comment\n"], ids=["empty", "comments"]
)
def test_empty_scenario_file(text, tmp_path, capsys, no_simulation):
    path = tmp_path / "empty.yaml"
    path.write_text(text)
    err = _one_line_error(["run", str(path)], capsys)
    assert f"{path} is empty: a scenario file holds named scenarios" in err
    assert "0 scenarios" not in err


def test_a_file_of_shared_settings_only(tmp_path, capsys, no_simulation):
    path = tmp_path / "base.yaml"
    path.write_text("_base: &base\n  duration: 0.1\n")
    err = _one_line_error(["run", str(path)], capsys)
    assert f"{path} holds no scenario, only shared settings (_base" in err


@pytest.mark.parametrize("name", ["folder", "folder.yaml"])
def test_a_directory_given_as_scenario_file(name, tmp_path, capsys, no_simulation):
    folder = tmp_path / name
    folder.mkdir()
    (folder / "mine.yaml").write_text(GOOD_SCENARIO)
    err = _one_line_error(["run", str(folder)], capsys)
    assert f"scenario file {folder} is a directory, not a file" in err
    assert "the YAML files in it: mine.yaml" in err and "unknown scenario" not in err


S5FH_GRASP = "g:\n  grasp_type: tripodal\n  object: { name: sphere }\n"


@pytest.mark.parametrize(
    "text, words",
    [
        (
            S5FH_GRASP.replace("sphere }", "sphere, position_offset: [0, .inf, 0] }"),
            ["scenario 'g': scenario field object.position_offset[1] must be a finite"],
        ),
        (
            S5FH_GRASP + "  clik: { k: .nan }\n",
            ["scenario 'g': scenario field clik.k must be a finite", "got nan"],
        ),
        (
            S5FH_GRASP + "  law: centroid\n  law: centroid_quality\n",
            [":5: duplicate key g.law (first at line 4)"],
        ),
        (S5FH_GRASP + "  duration: -1\n", ["scenario 'g': scenario field"]),
        ("", ["is empty"]),
    ],
    ids=["inf", "nan", "duplicate", "field", "empty"],
)
def test_table2_scenario_files(text, words, tmp_path, capsys, no_simulation):
    path = tmp_path / "grasps.yaml"
    path.write_text(text)
    err = _one_line_error(["table2", "--scenarios", str(path), "--quiet"], capsys)
    assert str(path) in err
    for word in words:
        assert word in err, err


def test_table2_scenarios_directory(tmp_path, capsys, no_simulation):
    err = _one_line_error(["table2", "--scenarios", str(tmp_path)], capsys)
    assert f"--scenarios: scenario file {tmp_path} is a directory" in err


def test_table2_field_error_of_set_names_the_shipped_file(capsys, no_simulation):
    argv = ["table2", "--grasps", "bipodal", "--set", "object.scale=-1"]
    err = _one_line_error(argv, capsys)
    assert "s5fh.scenarios.yaml: scenario 'bipodal': scenario field object.scale" in err


def test_a_start_error_names_the_grasp_file_and_scenario(tmp_path, capsys):
    """An S5FH grasp whose object starts inside the open hand is refused
    in one line naming the scenario's file and name, before it runs."""
    path = tmp_path / "inside.yaml"
    path.write_text(
        "inside:\n  grasp_type: bipodal\n  object: { name: small_sphere, "
        "scale: 0.9174, position_in_palm: [0.025, 0.199, 0.006] }\n"
    )
    argv = ["table2", "--scenarios", str(path), "--workers", "1", "--quiet"]
    err = _one_line_error(argv, capsys)
    assert err.startswith(f"drake-synergy table2: error: {path}: scenario 'inside': ")
    assert "inside the hand's index_dip_link" in err


def test_a_field_moved_into_the_clik_config_says_where_it_went(tmp_path, capsys):
    path = tmp_path / "old.yaml"
    path.write_text("x:\n  grasp_type: bipodal\n  quality_model: pads\n")
    err = _one_line_error(["table2", "--scenarios", str(path)], capsys)
    assert "quality_model is now clik.quality_contacts" in err
    argv = ["table2", "--grasps", "bipodal", "--set", "ramp_feedback=measured"]
    err = _one_line_error(argv, capsys)
    assert "ramp_feedback is now clik.set_point_feedback" in err
