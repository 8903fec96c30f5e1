"""Name → controller class: the one list the CLI, the scenario schema, the figures and
the docs read.

The built-in controllers are here from the start; controllers written outside the
package join through `register` (`smcarm.plugins` calls it for ``--plugin`` modules and
for the entry points of the group ``smcarm.controllers``; `smcarm.plugins.known` and
`smcarm.plugins.get` look names up after loading those).

A *variant* of a registered controller (`register_variant`) is a subclass of it with a
law of its own and fields the controller lacks; it keeps the controller's name, label
and presets, and a scenario's table of that controller's type that sets one of those
fields builds the variant instead (`smcarm.plugins.variant`). That is how a layer above
the core changes a law without the core knowing of it.
"""

from __future__ import annotations

import re

from smcarm.control.afsmc import AFSMC
from smcarm.control.afstsmc import AFSTSMC
from smcarm.control.agsta import AGSTA
from smcarm.control.ctc import CTC
from smcarm.control.ismc import ISMC
from smcarm.control.nftsmc import NFTSMC
from smcarm.control.pid import PID
from smcarm.control.smc import SMC
from smcarm.control.stsmc import STSMC

#: the thesis's laws and the baselines are branches of the compiled dispatch; the wider
#: sliding-mode family (ISMC, NFTSMC, AG-STA) is written through `smcarm.control.api`
CONTROLLERS = {cls.name: cls for cls in (SMC, STSMC, AFSMC, AFSTSMC, PID, CTC, ISMC, NFTSMC,
                                         AGSTA)}
BUILT_IN = tuple(CONTROLLERS)

#: The thesis's four controllers, in its order.
THESIS_CONTROLLERS = ("smc", "stsmc", "afsmc", "afstsmc")

#: A controller's registry name: what a scenario's ``type = "..."`` may say.
NAME = re.compile(r"^[a-z][a-z0-9_\-]{0,47}$")

#: Where each registered controller came from (a plugin's path or module, "built-in").
SOURCES = {name: "built-in" for name in CONTROLLERS}
#: Controller name → its registered variants (`register_variant`), in order.
VARIANTS: dict[str, list[type]] = {}


class RegistryError(ValueError):
    """A controller class that cannot be registered; the message is one line."""


def register(cls, source: str = "the Python API") -> type:
    """Add controller class ``cls`` under ``cls.name``; returns ``cls`` (so it can be a
    class decorator). Registering the same class again is a no-op; another class under
    a taken name is refused, naming both sources."""
    from dataclasses import is_dataclass

    from smcarm.control.base import Controller

    where = f"{source}: {getattr(cls, '__qualname__', cls)!s}"
    if not (isinstance(cls, type) and issubclass(cls, Controller)):
        raise RegistryError(f"{where}: a controller must subclass smcarm.Controller")
    name = cls.__dict__.get("name")
    if not isinstance(name, str) or not NAME.match(name):
        raise RegistryError(f"{where}.name: a controller's name is 1-48 characters of a-z, 0-9, "
                            f"'-' and '_', starting with a letter; got {name!r}")
    if not is_dataclass(cls) or not cls.__dataclass_params__.frozen:
        raise RegistryError(f"{where}: decorate it with @dataclass(frozen=True, kw_only=True), "
                            f"as smcarm.Controller is")
    if cls.law is None and name not in BUILT_IN:
        raise RegistryError(f"{where}.law: a controller written outside smcarm sets law to its "
                            f"step(cp, t, q, dq, ref, z, dz, u, w)")
    old = CONTROLLERS.get(name)
    if old is not None and old is not cls:
        if old.__qualname__ == cls.__qualname__ and _file(old) == _file(cls):
            pass  # the same source imported again (a worker given the file as a module)
        else:
            raise RegistryError(f"{where}.name: {name!r} is already registered by "
                                f"{SOURCES.get(name, '?')}; choose another name")
    try:
        cls()  # its defaults must make a valid controller
    except (TypeError, ValueError) as exc:
        raise RegistryError(f"{where}: its default gains are invalid: {exc}") from None
    if cls.law is not None:
        from smcarm.control.law import LawError
        try:
            cls.compiled_law()  # a law that does not compile stops here, before any run
        except LawError as exc:
            raise RegistryError(f"{source}: {exc}") from None
    CONTROLLERS[name] = cls
    SOURCES[name] = source
    return cls


def register_variant(cls, source: str = "the Python API") -> type:
    """Add ``cls`` as a variant of the registered controller it subclasses (see the
    module's notes); returns ``cls``. Its law is compiled when it is first packed, not
    here, so that registering costs nothing to a process that never runs it."""
    from dataclasses import fields, is_dataclass

    where = f"{source}: {getattr(cls, '__qualname__', cls)!s}"
    base = CONTROLLERS.get(getattr(cls, "name", None))
    if base is None or not isinstance(cls, type) or not issubclass(cls, base) or cls is base:
        raise RegistryError(f"{where}: a variant subclasses a registered controller")
    if "name" in cls.__dict__:
        raise RegistryError(f"{where}.name: a variant keeps its controller's name "
                            f"({base.name!r}); a new name is a controller of its own (register)")
    if not is_dataclass(cls) or not cls.__dataclass_params__.frozen:
        raise RegistryError(f"{where}: decorate it with @dataclass(frozen=True, kw_only=True), "
                            f"as smcarm.Controller is")
    if "law" not in cls.__dict__ or cls.law is None:
        raise RegistryError(f"{where}.law: a variant sets law to its own step")
    if not {f.name for f in fields(cls)} - {f.name for f in fields(base)}:
        raise RegistryError(f"{where}: a variant adds fields to {base.name}'s (a scenario "
                            f"chooses it by setting them)")
    try:
        cls()
    except (TypeError, ValueError) as exc:
        raise RegistryError(f"{where}: its default gains are invalid: {exc}") from None
    known = VARIANTS.setdefault(base.name, [])
    if cls not in known:
        known.append(cls)
    return cls


def _file(cls) -> str | None:
    import inspect
    import os
    try:
        return os.path.realpath(inspect.getfile(cls))
    except (TypeError, OSError):
        return None


def label(name: str) -> str:
    """The display name of controller ``name`` (e.g. "AF-STSMC")."""
    cls = CONTROLLERS.get(name)
    return cls.label if cls is not None and cls.label else name.upper()


def colour(name: str) -> str | None:
    """The colour of controller ``name``'s lines, or None where it has none."""
    cls = CONTROLLERS.get(name)
    return None if cls is None else cls.colour
