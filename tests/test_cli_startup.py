"""The command line answers at once and refuses bad output paths and a
missing cluster extra in one line, before any work: --help, list and a
mistyped option import neither pydrake nor scipy (nor the experiments);
list reads the scenario files alone and says what the experiments say."""

import json
import subprocess
import sys
import tempfile

import pytest

from drake_synergy.apps import main as cli
from drake_synergy.experiments import catalogue

# Prints the modules that main(argv) imported, as JSON, whatever it returns.
_PROGRAM = """
import json, sys
from drake_synergy.apps import main
try:
    main.main(sys.argv[1:])
except SystemExit:
    pass
print(json.dumps(sorted(sys.modules)))
"""


def _imported_by(*argv: str) -> set[str]:
    # Run outside the checkout: `python -c` puts the working directory first
    # on sys.path, where the source tree's drake_synergy (without the
    # installed apps) would shadow the installed package.
    result = subprocess.run(
        [sys.executable, "-c", _PROGRAM, *argv],
        capture_output=True,
        text=True,
        check=True,
        cwd=tempfile.gettempdir(),
    )
    return set(json.loads(result.stdout.strip().splitlines()[-1]))


def _tops(modules: set[str]) -> set[str]:
    return {name.split(".")[0] for name in modules}


@pytest.mark.parametrize(
    "argv",
    [
        ["--help"],
        ["list"],
        ["run", "--no-such-option"],
        ["table2", "--no-such-option"],
        ["trials"],
        ["models", "--help"],
        ["synergies"],
        ["bench", "--no-such-option"],
        ["import-hand"],
    ],
)
def test_help_list_and_argument_errors_import_neither_pydrake_nor_scipy(argv):
    modules = _imported_by(*argv)
    assert not {"pydrake", "scipy", "numba"} & _tops(modules), argv
    assert not any(m.startswith("drake_synergy.experiments.salvietti") for m in modules)


def test_help_imports_no_command_and_no_numpy():
    modules = _imported_by("--help")
    assert "numpy" not in _tops(modules)
    assert not [m for m in modules if m.endswith("_app")], modules


def test_list_says_what_the_experiments_say():
    from drake_synergy.experiments.ficuciello import scenarios as s5fh
    from drake_synergy.experiments.salvietti import scenarios

    assert catalogue.salvietti_descriptions() == scenarios.scenario_descriptions()
    assert catalogue.s5fh_descriptions() == s5fh.scenario_descriptions()
    assert catalogue.S5FH_LAWS == s5fh.LAWS


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "sipc_ball_grasp", "--html", "/proc/forbidden.html"],
        ["run", "sipc_ball_grasp", "--metrics", "/proc/forbidden.json"],
        ["run", "sipc_ball_grasp", "--plots", "/proc/forbidden"],
        ["trials", "sipc_ball_grasp", "--n", "1", "--json", "/proc/forbidden.json"],
        ["trials", "sipc_ball_grasp", "--n", "1", "--out", "/proc/forbidden.jsonl"],
        ["table2", "--grasps", "bipodal", "--json", "/proc/forbidden.json"],
        ["table2", "--grasps", "bipodal", "--html", "/proc/forbidden"],
        ["models", "--html", "/proc/forbidden.html"],
        ["bench", "--json", "/proc/forbidden.json"],
        ["robustness", "--trials", "1", "--json", "/proc/forbidden.json"],
    ],
)
def test_an_unwritable_output_path_is_one_line_before_any_work(argv, capsys):
    # A folder that exists but where no file can be made (/proc), caught by
    # making and removing a temporary file there first.
    flag = argv[-2]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert err.startswith(f"drake-synergy {argv[0]}: error: {flag}: "), err
    assert "/proc" in err


@pytest.mark.parametrize(
    "argv",
    [
        ["trials", "sipc_ball_grasp", "--n", "1"],
        ["table2", "--grasps", "bipodal"],
        ["robustness", "--trials", "1"],
    ],
)
def test_scheduler_without_dask_names_the_extra_even_for_a_closed_port(
    argv, capsys, monkeypatch
):
    # As after a plain `pip install .`: no dask, no distributed.
    monkeypatch.setitem(sys.modules, "dask", None)
    monkeypatch.setitem(sys.modules, "distributed", None)
    # Port 9 (discard) is closed here: the missing extra is said first.
    assert cli.main([*argv, "--scheduler", "127.0.0.1:9"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert err.endswith(
        "install the cluster extra: pip install 'drake_synergy[cluster]'\n"
    ), err
