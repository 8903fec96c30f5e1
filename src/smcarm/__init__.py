"""smcarm: robust control of uncertain robot manipulators.

Sliding-mode, super-twisting and adaptive-fuzzy controllers for any serial arm
(planar, from a URDF, or a shipped UR5 / Panda model), a compiled closed-loop
simulator, a deployable discrete-time controller, and a reproduction of the 2022
AF-STSMC thesis.

The names below are imported on first use (PEP 562), so that a process that only
draws figures or reads saved runs never imports the compiled kernels.
"""

from smcarm._cache import configure as _configure_cache

_configure_cache()  # before any kernel module is imported

#: Public name → (the module that defines it, its name there).
_EXPORTS = {
    "AFSMC": "smcarm.control.afsmc", "AFSTSMC": "smcarm.control.afstsmc",
    "CTC": "smcarm.control.ctc", "FuzzyBasis": "smcarm.control.fuzzy",
    "PID": "smcarm.control.pid", "CartesianCircle": "smcarm.control.references",
    "CartesianLine": "smcarm.control.references", "Quintic": "smcarm.control.references",
    "Sinusoid": "smcarm.control.references", "Step": "smcarm.control.references",
    "CONTROLLERS": "smcarm.control.registry", "SMC": "smcarm.control.smc",
    "STSMC": "smcarm.control.stsmc", "ISMC": "smcarm.control.ismc",
    "NFTSMC": "smcarm.control.nftsmc", "AGSTA": "smcarm.control.agsta",
    "Arm": "smcarm.model.arm", "InertiaWarning": "smcarm.model.chain",
    "XacroWarning": "smcarm.model.xacro_expand",
    "Disturbance": "smcarm.model.disturbance", "Friction": "smcarm.model.friction",
    "Result": "smcarm.simulation.result", "SolverWarning": "smcarm.simulation.run",
    "simulate_scenario": "smcarm.experiment", "plot": "smcarm.report.figures",
    "simulate": "smcarm.simulation.run", "simulate_batch": "smcarm.simulation.run",
    "Continuous": "smcarm.simulation.settings", "MeasurementNoise": "smcarm.simulation.settings",
    "Sampled": "smcarm.simulation.settings", "DiscreteController": "smcarm.deploy",
    "Motors": "smcarm.simulation.drive", "Motor": "smcarm.model.motor",
    "load_scenario": ("smcarm.scenario.schema", "load"),
    # controllers written outside the package (smcarm.control.api, smcarm.plugins)
    "Controller": "smcarm.control.base",
    "register_controller": ("smcarm.control.registry", "register"),
    "load_plugin": "smcarm.plugins",
    "suggest_gains": "smcarm.control.suggest",
    # sweeps and tuning run on Dask and Optuna: imported on first use, not with smcarm
    "sweep": "smcarm.studies", "tune": "smcarm.studies",
}

#: Subpackages and modules reachable as attributes (``smcarm.scenario.SETTINGS``,
#: ``smcarm.metrics.chatter``), imported on first use like the names above.
_SUBMODULES = ("backends", "control", "deploy", "estimator_comparison", "experiment", "metrics",
               "model", "report", "scenario", "simulation", "output_folder", "studies", "study",
               "thesis", "validate")

#: The package's layers that add controllers, or variants of them, to the registry when
#: imported: `smcarm.plugins` imports them the first time a controller name is looked
#: up, as it loads the installed entry points of ``smcarm.controllers``.
_CONTROLLER_LAYERS = ("smcarm.thesis.quirks",)

__all__ = sorted(_EXPORTS)
__version__ = "0.1.0"


def __getattr__(name):
    where = _EXPORTS.get(name)
    if where is None:
        if name in _SUBMODULES:
            import importlib
            return importlib.import_module(f"smcarm.{name}")  # binds smcarm.<name>
        raise AttributeError(f"module 'smcarm' has no attribute {name!r}")
    module, attribute = where if isinstance(where, tuple) else (where, name)
    import importlib
    value = getattr(importlib.import_module(module), attribute)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__) | set(_SUBMODULES))
