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
