"""A user's own law at the boundary (flexarm.control.laws.user_law, the registry, cli.main).

Issue 30: ``controller = "math:sqrt"`` or a factory with the wrong signature,
a controller returning strings or a dict, and a law that raises were
tracebacks. Each is one line naming the law (or ``controller``) and the
exception; ``--debug`` adds the traceback after the line.
"""

from __future__ import annotations

import sys
import textwrap
from pathlib import Path

import pytest

from flexarm.cli import main
from flexarm.control.scenario.experiment import Experiment
from flexarm.control.scenario.run import run_experiment
from flexarm.exceptions import ControllerError, InvalidInputError

ADAM_PAIR = Path(__file__).resolve().parents[1] / "examples" / "adam_pair.toml"
SHORT = Experiment(duration=0.06)

LAWS = textwrap.dedent(
    '''
    """Users' laws for tests/test_user_law.py."""
    import numpy as np

    class Broken:
        control_period = 0.015
        def command(self, sample):
            return 1 / 0

    class Wordy:
        control_period = 0.015
        def command(self, sample):
            return ["fast"] * sample.theta.size

    class Mapping:
        control_period = 0.015
        def command(self, sample):
            return {"velocity": np.zeros(sample.theta.size)}

    def broken(system, servo_gain, experiment, law):
        return Broken()

    def two_arguments(system, servo_gain):
        return Broken()
    '''
)


@pytest.fixture
def laws(tmp_path, monkeypatch):
    (tmp_path / "my_laws.py").write_text(LAWS)
    monkeypatch.syspath_prepend(str(tmp_path))
    yield sys.modules.setdefault("my_laws", __import__("my_laws"))
    sys.modules.pop("my_laws", None)


@pytest.fixture(scope="module")
def adam():
    from flexarm.adam.system import adam_system

    return adam_system()


def test_a_law_that_raises_is_one_error_naming_it(adam, laws):
    with pytest.raises(ControllerError) as err:
        run_experiment(adam, "paper", SHORT, controller=laws.Broken())
    message = str(err.value)
    assert "my_laws.Broken raised ZeroDivisionError: division by zero" in message
    assert "at t = " in message and "--debug" in message
    assert isinstance(err.value.__cause__, ZeroDivisionError)


@pytest.mark.parametrize(
    ("spec", "says"),
    [
        ("math:sqrt", "calling it raised TypeError"),
        ("my_laws:two_arguments", "calling it raised TypeError"),
        ("my_laws:nothing", "an importable"),
        ("no_such_module_xyz:f", "an importable"),
        ("my_laws:np", "a control law, a factory or a name"),  # a module: not callable
    ],
)
def test_a_factory_that_fails_names_controller(adam, laws, spec, says):
    with pytest.raises(InvalidInputError) as err:
        run_experiment(adam, "paper", SHORT, controller=spec)
    assert err.value.field == "controller" and says in str(err.value), str(err.value)


@pytest.mark.parametrize("law", ["Wordy", "Mapping"])
def test_a_law_returning_text_or_a_dict_names_its_command(adam, laws, law):
    with pytest.raises(InvalidInputError) as err:
        run_experiment(adam, "paper", SHORT, controller=getattr(laws, law)())
    assert err.value.field == "controller.command"


def _config(tmp_path, controller: str) -> Path:
    text = ADAM_PAIR.read_text().replace("duration = 6.0 ", "duration = 0.06 ", 1)
    text = text.replace("[task]\n", f'[task]\ncontroller = "{controller}"\n', 1)
    path = tmp_path / "pair.toml"
    path.write_text(text)
    return path


def test_the_cli_says_it_in_one_line_and_debug_adds_the_traceback(tmp_path, laws, capsys):
    cfg = _config(tmp_path, "my_laws:broken")
    assert main(["run", str(cfg), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("flexarm: error: controller my_laws.Broken raised ZeroDivisionError")
    assert "\n" not in err and "Traceback" not in err
    assert main(["run", str(cfg), "--out", str(tmp_path / "o"), "--quiet", "--debug"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("flexarm: error: controller my_laws.Broken") and "Traceback" in err
    assert "ZeroDivisionError: division by zero" in err and "my_laws.py" in err
