"""Name → controller class: the one list the CLI, the scenario schema and the docs use."""

from __future__ import annotations

from smcarm.control.afsmc import AFSMC
from smcarm.control.afstsmc import AFSTSMC
from smcarm.control.ctc import CTC
from smcarm.control.pid import PID
from smcarm.control.smc import SMC
from smcarm.control.stsmc import STSMC

CONTROLLERS = {cls.name: cls for cls in (SMC, STSMC, AFSMC, AFSTSMC, PID, CTC)}

#: The thesis's four controllers, in its order.
THESIS_CONTROLLERS = ("smc", "stsmc", "afsmc", "afstsmc")


def get(name: str):
    """The controller class registered under ``name``."""
    if name not in CONTROLLERS:
        import difflib
        close = difflib.get_close_matches(name, CONTROLLERS, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ValueError(f"controller must be one of {', '.join(CONTROLLERS)}, got {name!r}{hint}")
    return CONTROLLERS[name]
