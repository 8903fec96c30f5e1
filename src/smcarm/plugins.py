"""Controllers written outside the package: plugins.

A plugin is a Python module -- a module name or a path to a ``.py`` file -- that
defines controller classes (subclasses of `smcarm.Controller` with a ``law``; see the
docs page "Writing a controller"). It enters through

* ``--plugin MODULE`` on the command line (repeatable, every command);
* ``plugins=[...]`` in Python: `smcarm.load_scenario`, or `load_plugin` itself, after
  which `smcarm.simulate` and `smcarm.simulate_batch` take its controllers as any other;
* an installed package's entry point in the group ``smcarm.controllers`` (a module or
  a class), loaded the first time a controller name is looked up.

The package's own layers that add controllers or variants of them are named by the
package root (``smcarm._CONTROLLER_LAYERS``) and imported at that same first look-up,
as an entry point is: a source checkout run from its ``src`` folder, or a worker given only
the package, has no installed entry points, and the core imports no layer above it.

A scenario file by itself never imports code: it can only name controllers that a
plugin or an entry point registered. Every class of a plugin module that sets its own
``name`` is registered; its law is compiled when the module is imported, so a law
that does not compile is one error line naming the plugin and the class
(`PluginError`) before anything runs.

The plugins loaded in this process are remembered (`loaded`), with the controllers
each defines, so that a sweep's or a tune's workers load those a scenario needs
(`needed`) before they build it (`load_all`).
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import sys
from pathlib import Path

#: The plugins loaded in this process, as `load_plugin` was given them (a path made
#: absolute), in order.
_LOADED: list[str] = []
#: controller name → the plugin (as in `_LOADED`) that registered it
_PROVIDES: dict[str, str] = {}
_ENTRY_POINTS: list[bool] = []
GROUP = "smcarm.controllers"


class PluginError(ValueError):
    """A plugin that cannot be loaded; the message is one line."""


def loaded() -> tuple[str, ...]:
    return tuple(_LOADED)


def _is_path(spec: str) -> bool:
    return spec.endswith(".py") or "/" in spec or "\\" in spec


def load_plugin(spec: str | Path) -> list[type]:
    """Import plugin ``spec`` (a module name, or a path to a .py file) and register its
    controllers; returns their classes. Loading the same plugin again returns them
    without importing it twice."""
    from smcarm.control import registry

    text = str(spec)
    if not text.strip():
        raise PluginError("--plugin: give a module name or a path to a .py file")
    try:
        if _is_path(text):
            path = Path(text).expanduser().resolve()
            key = str(path)
            module = _import_file(path, text)
        else:
            key = text
            module = importlib.import_module(text)
    except (PluginError, registry.RegistryError) as exc:  # the module's own register()
        raise PluginError(f"--plugin {text}: {exc}") from None
    except ModuleNotFoundError as exc:
        if exc.name == text or text.startswith(f"{exc.name}."):
            raise PluginError(f"--plugin {text}: no module of that name (give a module "
                              f"importable here, or a path to a .py file)") from None
        raise PluginError(f"--plugin {text}: importing it failed: {exc}") from None
    except Exception as exc:  # the plugin's own code raised: one line, its words
        raise PluginError(f"--plugin {text}: importing it raised {type(exc).__name__}: "
                          f"{exc}") from None
    classes = _controllers_of(module)
    if not classes:
        raise PluginError(f"--plugin {text}: defines no controller (a subclass of "
                          f"smcarm.Controller with its own name and law)")
    for cls in classes:
        try:
            registry.register(cls, source=f"--plugin {text}")
        except registry.RegistryError as exc:
            raise PluginError(str(exc)) from None
    if key not in _LOADED:
        _LOADED.append(key)
    for cls in classes:
        _PROVIDES[cls.name] = key
    return classes


def needed(scenario) -> tuple[str, ...]:
    """The loaded plugins that define ``scenario``'s controllers (what a worker must
    load to build it), in load order; entry points are found by the worker itself."""
    names = {c.name for c in scenario.controllers.values()}
    keys = {_PROVIDES[name] for name in names if name in _PROVIDES}
    return tuple(k for k in _LOADED if k in keys)


def load_all(specs) -> None:
    """Load each of ``specs`` (what `loaded` gave in another process)."""
    for spec in specs:
        if spec not in _LOADED:
            load_plugin(spec if Path(spec).exists() or not _is_path(spec)
                        else Path(spec).stem)  # a file shipped to a worker as a module


def _import_file(path: Path, text: str):
    if not path.is_file():
        raise PluginError("no such file" if not path.exists() else "not a file")
    if path.suffix != ".py":
        raise PluginError("a plugin file is a Python module (.py)")
    digest = hashlib.sha256(str(path).encode()).hexdigest()[:12]
    name = f"smcarm_plugin_{path.stem.replace('-', '_')}_{digest}"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise
    return module


def _controllers_of(module) -> list[type]:
    from smcarm.control.base import Controller

    return [obj for obj in vars(module).values()
            if isinstance(obj, type) and issubclass(obj, Controller)
            and obj.__module__ == module.__name__ and "name" in obj.__dict__]


def load_entry_points() -> None:
    """Register the controllers of the package's own layers (``smcarm._CONTROLLER_LAYERS``:
    importing each registers its classes) and of the installed entry points (group
    ``smcarm.controllers``), once per process."""
    if _ENTRY_POINTS:
        return
    _ENTRY_POINTS.append(True)
    from importlib.metadata import entry_points

    import smcarm

    for layer in smcarm._CONTROLLER_LAYERS:
        importlib.import_module(layer)

    from smcarm.control import registry
    from smcarm.control.base import Controller

    for ep in entry_points(group=GROUP):
        where = f"entry point {ep.name} ({ep.value})"
        try:
            obj = ep.load()
        except Exception as exc:
            raise PluginError(f"{where}: importing it raised {type(exc).__name__}: {exc}") from None
        classes = ([obj] if isinstance(obj, type) and issubclass(obj, Controller)
                   else _controllers_of(obj))
        for cls in classes:
            try:
                registry.register(cls, source=where)
            except registry.RegistryError as exc:
                raise PluginError(str(exc)) from None


def known() -> dict:
    """Every registered controller, after loading the installed entry points (once)."""
    from smcarm.control.registry import CONTROLLERS
    load_entry_points()
    return CONTROLLERS


def variant(name: str, fields) -> type | None:
    """The registered variant of controller ``name`` that has every one of ``fields``
    (`smcarm.control.registry.register_variant`), or None."""
    import dataclasses

    from smcarm.control.registry import VARIANTS
    known()
    for cls in VARIANTS.get(name, ()):
        if set(fields) <= {f.name for f in dataclasses.fields(cls) if f.init}:
            return cls
    return None


def get(name: str):
    """The controller class registered under ``name``."""
    controllers = known()
    if name not in controllers:
        import difflib
        close = difflib.get_close_matches(name, controllers, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ValueError(f"controller must be one of {', '.join(controllers)}, got {name!r}{hint}"
                         f"; a controller of your own joins with --plugin MODULE")
    return controllers[name]
