"""The public API of ``import tarek``: every name it exports resolves (imported on first use), and
type checkers see the same names (the TYPE_CHECKING imports of tarek/__init__.py agree with its
table of lazy names, module for module)."""

import ast
import inspect
from pathlib import Path

import tarek


def test_every_public_name_resolves_to_its_module():
    for name, module in tarek._API.items():
        value = getattr(tarek, name)
        assert (
            getattr(value, "__module__", f"tarek.{module}").startswith(f"tarek.{module}") or name == "PARAMETRIZATIONS"
        )
    assert set(tarek.__all__) >= set(tarek._API) and set(dir(tarek)) >= set(tarek.__all__)


def test_type_checkers_see_the_same_names():
    tree = ast.parse(Path(tarek.__file__).read_text())
    (block,) = [n for n in tree.body if isinstance(n, ast.If) and getattr(n.test, "id", "") == "TYPE_CHECKING"]
    seen = {alias.name: node.module.removeprefix("tarek.") for node in block.body for alias in node.names}
    assert seen == tarek._API


def test_public_functions_say_what_they_return():
    """Every public function and method of the public names declares its return type."""
    missing = []
    for name in tarek.__all__:
        value = getattr(tarek, name)
        members = (
            [value]
            if inspect.isfunction(value)
            else [m for n, m in vars(value).items() if inspect.isfunction(m) and not n.startswith("_")]
            if inspect.isclass(value)
            else []
        )
        missing += [f"{name}.{m.__name__}" for m in members if "return" not in m.__annotations__]
    assert missing == []


def test_the_module_paths_of_before_the_layers_still_import_with_a_warning():
    """``from tarek.experiment import load_experiment`` and the like (the flat layout's paths) give
    the same objects as their new homes, each old path warning once (FutureWarning naming the new
    modules); a name that never was there is still an ImportError."""
    import subprocess
    import sys

    code = """
import warnings
warnings.simplefilter("always")
with warnings.catch_warnings(record=True) as caught:
    from tarek.experiment import Experiment, load_experiment
    from tarek.model import RobotModel, resolve_urdf
    from tarek.controllers.smfc import SlidingModeFuzzyController
    from tarek.results import summarize, format_summary
    from tarek.model import PARAMETER_NAMES
import tarek, tarek.config.build, tarek.dynamics.urdf, tarek.outputs.terminal
assert load_experiment is tarek.config.build.load_experiment and Experiment is tarek.Experiment
assert RobotModel is tarek.RobotModel and resolve_urdf is tarek.dynamics.urdf.resolve_urdf
assert SlidingModeFuzzyController is tarek.SlidingModeFuzzyController
assert format_summary is tarek.outputs.terminal.format_summary and summarize is tarek.summarize
messages = [str(w.message) for w in caught if issubclass(w.category, FutureWarning)]
assert len(messages) == 5, messages  # experiment, model, controllers, controllers.smfc, results: once each
assert "tarek.experiment is deprecated" in messages[0] and "tarek.config.build" in messages[0]
try:
    from tarek.experiment import no_such_name
except ImportError:
    pass
else:
    raise AssertionError("an unknown name imported")
print("ok")
"""
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert run.returncode == 0 and run.stdout.strip() == "ok", run.stderr[-2000:]
