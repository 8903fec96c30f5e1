"""What a command costs to start: `import smcarm`, reading a scenario and
``smcarm --help`` import none of the heavy libraries (python-control and scipy.signal
under it, matplotlib, Dask, Optuna, pandas, pyarrow) and no numba (``--help`` not even
NumPy); the subpackages the docs use are reachable as attributes of `smcarm`."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import smcarm

SRC = str(Path(smcarm.__file__).resolve().parents[1])
HEAVY = ("control", "scipy.signal", "matplotlib", "dask", "distributed", "optuna", "pandas",
         "pyarrow", "numba",
         # not heavy, but importing it changes xml.dom.minidom's printing: only for a .xacro
         "xacro")


def fresh(code: str, *args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    return subprocess.run([sys.executable, *args, "-c", code], env=env, capture_output=True,
                          text=True, timeout=120)


def imported(code: str, modules=HEAVY) -> list[str]:
    """The ``modules`` in ``sys.modules`` after running ``code`` in a fresh process."""
    p = fresh(code + "\nimport json, sys\n"
              f"print(json.dumps([m for m in {list(modules)!r} if m in sys.modules]))")
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout.splitlines()[-1])


@pytest.mark.parametrize("preset", ["thesis-corrected", "physical-motors", "panda"])
def test_reading_a_scenario_imports_nothing_heavy(preset):
    code = f"import smcarm\nsc = smcarm.load_scenario({preset!r})\nassert sc.controllers"
    assert imported(code) == []


def test_import_smcarm_alone_imports_nothing_heavy():
    assert imported("import smcarm") == []


def test_help_imports_nothing_heavy():
    code = ("import sys\nfrom smcarm import cli\nsys.argv = ['smcarm', '--help']\n"
            "try:\n    cli.main(['--help'])\nexcept SystemExit as exc:\n    assert exc.code == 0\n")
    assert imported(code, HEAVY + ("numpy",)) == []  # not even NumPy
    for sub in (["--help"], ["validate", "--help"], ["sweep", "--help"]):
        p = subprocess.run([sys.executable, "-m", "smcarm", *sub], capture_output=True, text=True,
                           env={**os.environ, "PYTHONPATH": SRC}, timeout=120)
        assert p.returncode == 0 and "usage: smcarm" in p.stdout, p.stderr


def test_kernels_are_deferred_until_used():
    """Reading a scenario makes no numba dispatcher; simulating does, and compiles."""
    code = ("import smcarm, sys\nfrom smcarm import _jit\n"
            "sc = smcarm.load_scenario('thesis-corrected')\n"
            "from smcarm.control import surface\n"
            "assert isinstance(surface.sat, _jit.Deferred) and _jit._PENDING\n"
            "assert 'numba' not in sys.modules\n"
            "assert surface.sat(0.5, 1.0) == 0.5\n"  # the first call makes the dispatchers
            "from numba.core.registry import CPUDispatcher\n"
            "assert isinstance(surface.sat, CPUDispatcher) and not _jit._PENDING\n"
            "print('ok')")
    p = fresh(code)
    assert p.returncode == 0 and p.stdout.strip().endswith("ok"), p.stderr


def test_subpackages_are_attributes():
    """As the docs write them: ``smcarm.scenario.SETTINGS`` after ``import smcarm``."""
    code = ("import smcarm\nassert 'converged' in smcarm.scenario.SETTINGS\n"
            "assert callable(smcarm.metrics.chatter) and smcarm.model.arm.Arm is smcarm.Arm\n"
            "assert smcarm.simulation.settings.Sampled is smcarm.Sampled\n"
            "assert {'scenario', 'metrics', 'study', 'report'} <= set(dir(smcarm))\n"
            "print('ok')")
    p = fresh(code)
    assert p.returncode == 0 and p.stdout.strip() == "ok", p.stderr
    assert smcarm.scenario.SETTINGS is smcarm.scenario.schema.SETTINGS
    with pytest.raises(AttributeError, match="no attribute 'scenarios'"):
        smcarm.scenarios  # noqa: B018
