"""Old spellings of the public API, kept for one release: each warns once per process
(``FutureWarning``, which Python shows by default) naming what to write instead.

Besides the deprecated methods and arguments (each calls :func:`deprecated`), the module paths
of the flat layout before the layers (``tarek.model``, ``tarek.experiment``, ``tarek.controllers``,
...) still import: :data:`OLD_MODULES` maps each to the modules that hold its names now, and an
import hook (:class:`OldModules`, installed by ``import tarek``) makes ``import tarek.model`` or
``from tarek.experiment import load_experiment`` give a module whose names come from there.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import types
import warnings

__all__ = ["deprecated", "OLD_MODULES", "OldModules"]

_warned: set[str] = set()

#: module paths of before the layers -> the modules that hold their names now (first match wins)
OLD_MODULES: dict[str, tuple[str, ...]] = {
    "tarek.model": ("tarek.dynamics.model", "tarek.dynamics.urdf"),
    "tarek.base_parameters": ("tarek.dynamics.base_parameters",),
    "tarek.closed_form": ("tarek.dynamics.closed_form",),
    "tarek.inertia": ("tarek.dynamics.inertia",),
    "tarek.layout": ("tarek.blocks.layout", "tarek.blocks.status", "tarek.codegen.emit", "tarek.fmu.variables"),
    "tarek.context": ("tarek.simulation.context",),
    "tarek.pipeline": ("tarek.simulation.pipeline",),
    "tarek.trajectories": ("tarek.blocks.trajectories",),
    "tarek.controllers": ("tarek.control",),
    "tarek.fuzzy": ("tarek.control.fuzzy",),
    "tarek.simulate": ("tarek.simulation.simulate", "tarek.simulation.plant", "tarek.simulation.result"),
    "tarek.experiment": ("tarek.simulation.experiment", "tarek.config.build"),
    "tarek.config_docs": ("tarek.config.docs",),
    "tarek.summary": ("tarek.outputs.summary",),
    "tarek.results": (
        "tarek.outputs.results",
        "tarek.outputs.metrics",
        "tarek.outputs.warnings",
        "tarek.outputs.timeseries",
        "tarek.outputs.terminal",
        "tarek.outputs.plots",
    ),
    "tarek.run_folder": ("tarek.outputs.run_folder",),
    "tarek.memo": ("tarek.store.memo",),
    "tarek.codegen.cache": ("tarek.store.cache",),
    "tarek.codegen.build_context": ("tarek.store.build_context",),
    "tarek.cli": ("tarek.apps.cli",),
    "tarek.identification.cli": ("tarek.apps.identify",),
    "tarek.animation": ("tarek.apps.animation",),
    "tarek.reproduction": ("tarek.apps.reproduction",),
    "tarek.dissertation": ("tarek.apps.dissertation",),
}
#: old packages whose submodules moved with them
_OLD_PACKAGES = {"tarek.controllers": "tarek.control"}


def deprecated(old: str, new: str) -> None:
    """Warn, the first time ``old`` is used in this process, that it is deprecated for ``new``."""
    if old in _warned:
        return
    _warned.add(old)
    message = f"{old} is deprecated and will be removed in the next release: use {new}"
    warnings.warn(message, FutureWarning, stacklevel=3)


def _targets(name: str) -> tuple[str, ...] | None:
    if name in OLD_MODULES:
        return OLD_MODULES[name]
    for old, new in _OLD_PACKAGES.items():
        if name.startswith(old + "."):
            return (new + name[len(old) :],)
    return None


class _OldModule(types.ModuleType):
    """A module of an old path: its names are looked up in the modules that hold them now."""

    def __init__(self, name: str, targets: tuple[str, ...]):
        super().__init__(name, f"deprecated: now {', '.join(targets)}")
        self._targets = targets
        if name in _OLD_PACKAGES:
            self.__path__: list[str] = []  # a package: its old submodules import through the hook too

    def __getattr__(self, attr: str):
        if attr.startswith("__"):
            raise AttributeError(attr)
        for target in self._targets:
            module = importlib.import_module(target)
            if hasattr(module, attr):
                return getattr(module, attr)
        raise AttributeError(f"module {self.__name__!r} (now {', '.join(self._targets)}) has no attribute {attr!r}")

    def __dir__(self) -> list[str]:
        return sorted({n for t in self._targets for n in dir(importlib.import_module(t))})


class OldModules(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """The import hook of :data:`OLD_MODULES` (last on ``sys.meta_path``: a real module wins)."""

    def find_spec(self, fullname, path=None, target=None):
        targets = _targets(fullname)
        if targets is None:
            return None
        return importlib.machinery.ModuleSpec(fullname, self, is_package=fullname in _OLD_PACKAGES)

    def create_module(self, spec):
        targets = _targets(spec.name)
        assert targets is not None
        deprecated(f"the module path {spec.name}", " or ".join(targets))
        return _OldModule(spec.name, targets)

    def exec_module(self, module) -> None:
        pass
