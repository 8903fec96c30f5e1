"""Shipped arms by name: ``shipped("panda")`` and the `SHIPPED` names.

========== ============================================================= ======
name       what                                                          joints
========== ============================================================= ======
thesis     the thesis's two-link arm, Table 5.2: m = (1, 1.5) kg,           2
           l = (1, 0.8) m, I = (12, 26) kg m^2, g = 9.8 (`Chain.planar`)
planar3    a lab-sized three-link planar arm defined here (`PLANAR3`)       3
ur5        Universal Robots UR5, base_link -> tool0 (data/ur5.urdf)         6
panda      Franka Emika Panda, panda_link0 -> panda_link8, the hand and     7
           fingers kept where they hang, finger joints locked at 0
           (data/panda.urdf)
========== ============================================================= ======

The two URDFs carry only the inertial and kinematic data of example-robot-data's
models; the comment at the top of each file gives its source and licence.

`shipped` also builds the arms of the example-robot-data catalogue
(`smcarm.model.catalogue`: ``ur10``, ``kinova``, ``xarm7``, ...), read from that
package's URDFs when it is installed (``pip install 'smcarm[robots]'``); `NAMES` is
both lists.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

from smcarm.model import catalogue
from smcarm.model.chain import Chain

DATA = Path(__file__).parent / "data"

#: The three-link planar arm: a lab-sized arm of our own, not from a publication --
#: masses (kg), lengths (m) and inertias about the mass points (kg m^2).
PLANAR3 = dict(masses=(2.0, 1.5, 1.0), lengths=(0.5, 0.4, 0.3), inertias=(0.05, 0.03, 0.01),
               gravity=9.81)

#: The two-link arm of the 2022 thesis smcarm began by reproducing (its Table 5.2):
#: masses (kg), lengths (m), inertias about the mass points (kg m^2), gravity (m/s^2).
THESIS = dict(masses=(1.0, 1.5), lengths=(1.0, 0.8), inertias=(12.0, 26.0), gravity=9.8)

_BUILDERS = {
    "thesis": lambda: Chain.planar(**THESIS),
    "planar3": lambda: Chain.planar(**PLANAR3),
    "ur5": lambda: _urdf(DATA / "ur5.urdf", base="base_link", tip="tool0"),
    "panda": lambda: _urdf(DATA / "panda.urdf", base="panda_link0", tip="panda_link8"),
}

#: The models shipped with smcarm.
SHIPPED = tuple(_BUILDERS)
assert not set(SHIPPED) & set(catalogue.NAMES), "a catalogued name shadows a shipped one"

#: Names `shipped` accepts: the shipped models, then the example-robot-data catalogue.
NAMES = SHIPPED + catalogue.NAMES


def _urdf(path, base, tip):
    from smcarm.model.urdf import chain_from_urdf
    return chain_from_urdf(path, base=base, tip=tip)


@cache
def shipped(name: str) -> Chain:
    """The `Chain` called ``name`` (one of `NAMES`); built once, then shared (a Chain is
    immutable). A catalogued arm without example-robot-data installed raises
    `smcarm.model.catalogue.MissingExtra` (a ValueError) saying what to install."""
    if name in catalogue.CATALOGUE:
        return catalogue.chain(name)
    if name not in _BUILDERS:
        raise ValueError(f"name must be one of {', '.join(map(repr, NAMES))}, got {name!r}")
    return _BUILDERS[name]()


def urdf_path(name: str) -> Path | None:
    """The URDF file a shipped or catalogued model is read from (None for the planar
    ones)."""
    if name in catalogue.CATALOGUE:
        return catalogue.urdf_path(name)
    return DATA / f"{name}.urdf" if name in ("ur5", "panda") else None
