"""Scenario files: one TOML file describes a whole experiment.

The schema is read off the parameter classes themselves -- a section's keys are
the fields of the class it builds (`Arm`, `Friction`, a controller, ...) -- so
there is no second list of names to keep in sync. Errors name the file, the
field, and the line where it stands::

    physical.toml:12: arm.masses[0] must be a finite number > 0, got -1.0

Sections::

    name, description           strings; name is a name (`NAME_RULE`), as are the
                                controller labels: they become file names
    [arm]                       smcarm.Arm fields (the nominal plant): planar masses,
                                lengths, inertias; or urdf (path relative to the
                                scenario file, kept absolute; a .xacro file is
                                expanded, with xacro_args), base, tip; or robot (a
                                shipped model);
                                armature (rotor inertia per joint) for any of them
    [friction]                  smcarm.Friction fields
    [disturbance]               smcarm.Disturbance fields
    [noise]                     smcarm.MeasurementNoise fields (sampled mode)
    [mismatch]                  controller model = nominal × scales; payload on the plant
    [initial]                   q, dq at t = 0 (per joint; default rest at zero)
    [reference]                 kind = "sinusoid" | "step" | ...; that class's fields
    [simulation]                preset (named setting), mode, t_final, that mode's fields
    [metrics]                   grid, transient, threshold, tracking_bound
    [outputs]                   figures, formats, animation
    [controllers.LABEL]         type (registry name, default LABEL), preset, gains
    [plant]                     smcarm.backends.engine.PlantOptions fields: engine
                                ("smcarm" | "mujoco"), MuJoCo's timestep, integrator
    [sensors]                   smcarm.simulation.sensors.Sensors fields: encoder,
                                velocity estimate, delay, jitter (sampled mode)
    [motors]                    smcarm.simulation.drive.Motors fields: a motor on
                                every joint and its drive (sampled mode); absent: the
                                controllers' torque is applied directly
    [sweep], [tune]             read and validated by smcarm.study
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import math
import os
import re
import stat
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any


from smcarm import _checks as v
from smcarm.backends.engine import PlantOptions
from smcarm.control.base import Controller
from smcarm.control.fuzzy import FuzzyBasis
from smcarm.control.references import REFERENCES, Reference
from smcarm import plugins
from smcarm.control.registry import CONTROLLERS
from smcarm.model.arm import Arm
from smcarm.model.disturbance import Disturbance
from smcarm.model.friction import Friction
from smcarm.simulation.drive import Motors
from smcarm.simulation.sensors import Sensors
from smcarm.simulation.settings import Continuous, MeasurementNoise, Sampled

PRESETS_DIR = Path(__file__).parent / "presets"

#: Named simulation settings.
SETTINGS: dict[str, Continuous | Sampled] = {
    # converged for the continuous controllers (ST-SMC, AF-STSMC) to well under 1 %
    "converged": Sampled(rate=10_000.0, output_every=10),
    # what the thesis ran: ode45 at its default tolerances
    "ode45": Continuous(rtol=1e-3, atol=1e-6, max_steps=20_000_000),
    # a typical hardware loop
    "hardware-1k": Sampled(rate=1_000.0),
}
MODES = {"sampled": Sampled, "continuous": Continuous}
#: Tables read by `smcarm.study` (sweeps, tuning), which validates them; ignored here.
STUDY_TABLES = ("sweep", "tune")
BASIS_NAMES = {"text": FuzzyBasis.text, "code": FuzzyBasis.code}


#: A scenario's ``name`` and a controller's label become file and folder names
#: (``smcarm-out/NAME``, ``runs/LABEL.npz``): they are names, never paths.
NAME_MAX = 64
#: The largest URDF file a scenario may name (bytes).
URDF_MAX_BYTES = 64 * 2**20
NAME_RULE = (f"letters, digits, '-', '_', '.' and '+', not starting with '.', at most "
             f"{NAME_MAX} characters")
_NAME = re.compile(r"[A-Za-z0-9_+\-][A-Za-z0-9_+.\-]*")


class ScenarioError(ValueError):
    """A scenario that cannot be built; the message is one line for the user."""


def name_problem(text) -> str | None:
    """Why ``text`` is not a name (`NAME_RULE`), or None when it is one."""
    if not isinstance(text, str):
        return f"it must be a string, got {text!r}"
    shown = repr(text if len(text) <= 70 else text[:70] + "...")
    if not text:
        return "it is empty"
    if len(text) > NAME_MAX:
        return f"it has {len(text)} characters: {shown}"
    if "\0" in text:
        return f"it holds a NUL character: {shown}"
    if "/" in text or "\\" in text:
        return f"it holds a path separator: {shown}"
    if text.startswith("."):
        return f"it starts with '.': {shown}"
    if ".." in text:
        return f"it holds '..': {shown}"
    if not _NAME.fullmatch(text):
        bad = next(c for c in text if not re.fullmatch(r"[A-Za-z0-9_+.\-]", c))
        return f"it holds {bad!r}: {shown}"
    return None


def derived_name(base: str, suffix: str) -> str:
    """``base + suffix`` cut to a name's length (`NAME_MAX`): a scenario smcarm writes
    from another (``physical-tuned``), which must load back."""
    return (base[:max(1, NAME_MAX - len(suffix))] + suffix)[:NAME_MAX]


def default_name(stem: str) -> str:
    """A name (`NAME_RULE`) made of a file's stem: what a scenario without ``name`` gets."""
    name = re.sub(r"[^A-Za-z0-9_+.\-]+", "-", stem).replace("..", "-").strip(".-")
    return name[:NAME_MAX] or "scenario"


@dataclass(frozen=True, kw_only=True)
class MetricsOptions:
    """``tracking_bound``: the bound on |e_j| after ``transient`` beyond which a
    completed run is "lost-tracking" (one number or one per joint, rad or m, > 0;
    ``inf``: no bound); None: 1 rad for a revolute joint, 0.5 m for a prismatic one
    (`smcarm.simulation.result.DEFAULT_TRACKING_BOUND`)."""

    grid: float = 0.05
    transient: float = 2.0
    threshold: float = 0.01
    tracking_bound: float | tuple[float, ...] | None = v.per_joint_field(None)

    def __post_init__(self):
        v.positive("grid", self.grid)
        v.nonnegative("transient", self.transient)
        v.positive("threshold", self.threshold)
        if self.tracking_bound is not None:
            object.__setattr__(self, "tracking_bound",
                               v.per_joint("tracking_bound", self.tracking_bound, _bound))


def _bound(name: str, value) -> float:
    """A number > 0, infinity allowed (no bound)."""
    x = v.finite(name, value) if not (isinstance(value, float) and math.isinf(value)) else value
    if not x > 0:
        raise ValueError(f"{name} must be a number > 0 (inf: no bound), got {value!r}")
    return float(x)


@dataclass(frozen=True, kw_only=True)
class Outputs:
    figures: bool = True
    formats: tuple[str, ...] = ("png",)
    animation: bool = False

    def __post_init__(self):
        for name in ("figures", "animation"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be true or false, got {getattr(self, name)!r}")
        formats = tuple(self.formats)
        for f in formats:
            v.choice("formats", f, ("png", "svg", "pdf"))
        object.__setattr__(self, "formats", formats)


@dataclass(frozen=True, kw_only=True)
class Mismatch:
    """The controller's model is the nominal arm scaled by these per-joint factors
    (lengths: planar arms only); the plant carries an extra ``payload`` (kg) at its
    tip that the model does not know."""

    mass_scale: float | tuple[float, ...] = v.per_joint_field(1.0)
    length_scale: float | tuple[float, ...] = v.per_joint_field(1.0)
    inertia_scale: float | tuple[float, ...] = v.per_joint_field(1.0)
    payload: float = 0.0

    def __post_init__(self):
        for name in ("mass_scale", "length_scale", "inertia_scale"):
            object.__setattr__(self, name, v.per_joint(name, getattr(self, name), v.positive))
        object.__setattr__(self, "payload", v.nonnegative("payload", self.payload))


@dataclass(frozen=True, kw_only=True)
class Initial:
    """The plant's state at t = 0: joint positions q (rad) and velocities dq (rad/s)."""

    q: float | tuple[float, ...] = v.per_joint_field(0.0)
    dq: float | tuple[float, ...] = v.per_joint_field(0.0)

    def __post_init__(self):
        object.__setattr__(self, "q", v.per_joint("q", self.q))
        object.__setattr__(self, "dq", v.per_joint("dq", self.dq))

    def state(self, n: int) -> list[float]:
        """(q, dq) as the 2n numbers the simulator starts from."""
        return [*v.broadcast("initial.q", self.q, n), *v.broadcast("initial.dq", self.dq, n)]


@dataclass(frozen=True, kw_only=True)
class Scenario:
    """A validated experiment; build one with `load` or `from_dict`, run one of its
    controllers with `smcarm.simulate_scenario` (`smcarm.experiment`)."""

    name: str
    description: str
    arm: Arm                   # the nominal arm
    plant: Arm                 # the nominal arm with the payload
    model: Arm                 # what the controllers believe
    friction: Friction
    disturbance: Disturbance
    noise: MeasurementNoise
    mismatch: Mismatch
    reference: Reference
    controllers: dict[str, Controller]
    settings: Continuous | Sampled
    setting_name: str
    t_final: float
    metrics: MetricsOptions
    outputs: Outputs
    initial: Initial = field(default_factory=Initial)
    engine: PlantOptions = field(default_factory=PlantOptions)  # the [plant] table
    sensors: Sensors = field(default_factory=Sensors)
    motors: Motors | None = None  # the [motors] table; None: torque applied directly
    task: object | None = None    # the [task] table (smcarm.task.spec.Task), or None
    plan: object | None = None    # the planned task (smcarm.task.plan.Plan): its reference
    source: str = "<dict>"
    raw: dict = field(default_factory=dict, repr=False)
    #: SHA-256 of each file the scenario reads, by field (``{"arm.urdf": ...}``)
    files: dict = field(default_factory=dict, repr=False, compare=False)

    def with_settings(self, settings: Continuous | Sampled, name: str) -> "Scenario":
        return dataclasses.replace(self, settings=settings, setting_name=name)

    @property
    def n_joints(self) -> int:
        return self.plant.n_joints

    def resolved(self, per_joint_lists: bool = False) -> dict:
        """The whole scenario with every default filled in, as TOML-ready data.

        With ``per_joint_lists`` every per-joint field is written as a list of n (a
        single number repeated), so that one joint's entry has a path (``c[1]``): what
        studies address."""
        # every field is written out, so the named base plus them loads back the same
        base = self.setting_name.split("+")[0]
        if base != "custom" and SETTINGS[base].mode != self.settings.mode:
            base = "custom"
        sim = {"preset": base, "mode": self.settings.mode, "t_final": self.t_final,
               **_fields(self.settings)}
        out = {
            "name": self.name, "description": self.description,
            "arm": _fields(self.arm, skip=("chain",) if self.arm.masses else ("chain", "inertias")),
            "friction": _fields(self.friction),
            "disturbance": _fields(self.disturbance), "noise": _fields(self.noise),
            "mismatch": _fields(self.mismatch), "initial": _fields(self.initial),
            **({"task": self.raw["task"]} if self.task is not None else
               {"reference": {"kind": _reference_kind(self.reference), **_fields(self.reference)}}),
            "simulation": sim, "metrics": _fields(self.metrics), "outputs": _fields(self.outputs),
            "plant": _fields(self.engine), "sensors": _fields(self.sensors),
            **({"motors": _fields(self.motors)} if self.motors is not None else {}),
            "controllers": {label: {"type": c.name, **_fields(c, skip=("model",))}
                            for label, c in self.controllers.items()},
        }
        # tables that only say "the default" (rest at zero, smcarm's own plant, no
        # measurement chain) are left out: they load back the same
        for name, obj in (("initial", self.initial), ("plant", self.engine),
                          ("sensors", self.sensors)):
            if obj == type(obj)() and not per_joint_lists:
                del out[name]
        if per_joint_lists:
            n = self.n_joints
            tables = [(out[name], getattr(self, attr)) for name, attr in
                      (("arm", "arm"), ("friction", "friction"), ("disturbance", "disturbance"),
                       ("mismatch", "mismatch"), ("initial", "initial"),
                       ("reference", "reference"), ("sensors", "sensors"), ("motors", "motors"))
                      if name in out]
            tables += [(out["controllers"][label], c) for label, c in self.controllers.items()]
            for table, obj in tables:
                for f in dataclasses.fields(obj):
                    value = table.get(f.name)
                    if f.metadata.get("per_joint") and isinstance(value, (int, float)) \
                            and not isinstance(value, bool):
                        table[f.name] = [value] * n
        return out


def to_toml(scenario: Scenario, width: int = 88, *, studies: bool = False) -> str:
    """The resolved scenario as TOML: one line per field, lists and nested tables
    inline, the description wrapped at ``width`` columns. ``studies`` adds the
    scenario's ``[sweep]`` and ``[tune]`` tables as written (what `smcarm show`
    prints, so that the shown file sweeps and tunes the same)."""
    head = f"# resolved scenario {scenario.name!r} (from {scenario.source})\n"
    data = scenario.resolved()
    if studies:
        data.update({k: scenario.raw[k] for k in STUDY_TABLES
                     if isinstance(scenario.raw.get(k), dict)})
    return head + _dumps(data, width)


def _dumps(data: dict, width: int) -> str:
    lines: list[str] = []

    def table(prefix: str, body: dict, depth: int):
        # sections and controllers are [tables]; anything deeper (a basis) is inline
        sub = {k: x for k, x in body.items() if isinstance(x, dict) and depth < 2}
        plain = {k: x for k, x in body.items() if k not in sub}
        if prefix and plain:
            lines.extend(["", f"[{prefix}]"])
        for k, x in plain.items():
            lines.append(f"{_key(k)} = {_value(x, width - len(_key(k)) - 3)}")
        for k, x in sub.items():
            table(f"{prefix}.{_key(k)}" if prefix else _key(k), x, depth + 1)

    table("", data, 0)
    return "\n".join(lines).lstrip("\n") + "\n"


def _key(k: str) -> str:
    import json
    return k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else json.dumps(k)


def _value(x, room: int = 80) -> str:
    import json
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, int):
        return str(x)
    if isinstance(x, float):
        return ("nan" if x != x else "inf" if x == math.inf else "-inf" if x == -math.inf
                else repr(x))
    if isinstance(x, str):
        if len(x) > room and " " in x.strip() and "  " not in x and x == x.strip():
            # a long text: wrapped at single spaces; each line ends "word \" and TOML
            # drops the newline after the backslash, so the text reads back the same
            parts, line = [], ""
            for word in x.split(" "):
                if line and len(line) + 1 + len(word) > max(40, room):
                    parts.append(line)
                    line = word
                else:
                    line = f"{line} {word}" if line else word
            parts.append(line)
            body = " \\\n".join(json.dumps(part, ensure_ascii=False)[1:-1] for part in parts)
            return f'"""\\\n{body}"""'
        return json.dumps(x, ensure_ascii=False)
    if isinstance(x, (list, tuple)):
        return "[" + ", ".join(_value(v) for v in x) + "]"
    if isinstance(x, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(v)}" for k, v in x.items()) + "}"
    raise ValueError(f"cannot write {type(x).__name__} to TOML: {x!r}")


# -- loading ----------------------------------------------------------------------------

def preset_names() -> list[str]:
    return sorted(p.stem for p in PRESETS_DIR.glob("*.toml"))


def load_adding(name_or_path: str, overrides: list[str] = (),
                controllers=()) -> tuple[Scenario, list[str]]:
    """`load`, with each name of ``controllers`` that is no label of the scenario but
    a registered controller added under that label with its default gains (what
    ``--controller NAME`` does on every command); returns the scenario and the names
    added. A name that is neither is left for the command to refuse."""
    sc = load(name_or_path, overrides)
    known = plugins.known()
    added = [c for c in dict.fromkeys(controllers or ()) if c not in sc.controllers and c in known]
    if added:
        sc = load(name_or_path, [*overrides, *(f"controllers.{c}.type={c}" for c in added)])
    return sc, added


def adding_note(sc, added, scenario) -> str | None:
    """The note that ``--controller`` added registered controllers to the scenario."""
    if not added:
        return None
    sets = " ".join(f"--set controllers.{c}.type={c}" for c in added)
    return (f"smcarm: note: scenario {sc.name} has no controller {', '.join(map(repr, added))}; "
            f"added the registry's {', '.join(added)} with its default gains (smcarm show "
            f"{scenario} {sets} shows them)")


def locate(name_or_path: str) -> Path:
    """A shipped preset by name, or a path to a TOML file."""
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        if not path.is_file():
            raise ScenarioError(f"scenario file {name_or_path} does not exist")
        return path
    if name_or_path in preset_names():
        return PRESETS_DIR / f"{name_or_path}.toml"
    close = difflib.get_close_matches(name_or_path, preset_names(), n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    raise ScenarioError(f"scenario must be a preset ({', '.join(preset_names())}) or a .toml "
                        f"file, got {name_or_path!r}{hint}")


def load(name_or_path: str, overrides: list[str] = (), *, plugins=()) -> Scenario:
    """Read, override (``KEY=VALUE`` strings, as ``--set``) and validate a scenario:
    a shipped preset by name or a TOML file. ``plugins``: modules or .py paths whose
    controllers the scenario may name (`smcarm.plugins.load_plugin`), loaded first."""
    if plugins:
        from smcarm.plugins import load_plugin
        for spec in plugins:
            load_plugin(spec)
    path = locate(name_or_path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ScenarioError(f"{path.name}: cannot be read ({exc.strerror or exc})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{path.name}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at "
                            f"offset {exc.start}); save the scenario as UTF-8") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path.name}: invalid TOML: {exc}") from None
    except RecursionError:  # tomllib parses nested lists and tables recursively
        raise ScenarioError(f"{path.name}: lists or tables nested too deep to read (a scenario "
                            f"nests a few levels)") from None
    for item in overrides:
        apply_override(data, item)
    keys = {item.partition("=")[0].strip() for item in overrides}
    return from_dict(data, source=path.name, text=text, overridden=keys,
                     base_dir=path.parent.absolute())


def apply_override(data: dict, item: str) -> None:
    """Apply one ``KEY=VALUE`` (dotted key; VALUE in TOML syntax, bare words as strings).
    A table of an array of tables is addressed by its index: ``task.waypoints[1].dwell``."""
    key, sep, value = item.partition("=")
    key = key.strip()
    part_rule = r"[A-Za-z0-9_\-]+(\[\d+\])?"
    if not sep or not key or not re.fullmatch(rf"{part_rule}(\.{part_rule})*", key) \
            or key.endswith("]"):
        raise ScenarioError(f"--set needs KEY=VALUE with a dotted KEY such as arm.masses=[1, 1.5], "
                            f"got {item!r}")
    try:
        parsed = tomllib.loads(f"v = {value}")["v"]
    except RecursionError:
        raise ScenarioError(f"--set {key}: value nested too deep to read") from None
    except tomllib.TOMLDecodeError:
        if not re.fullmatch(r"[A-Za-z0-9_.\-+]+", value.strip()):
            raise ScenarioError(f"--set {key}: value {value!r} is not valid TOML "
                                f"(quote strings, write lists as [1, 2])") from None
        parsed = value.strip()
    node = data
    parts = key.split(".")
    for part in parts[:-1]:
        name, _, index = part.partition("[")
        node = node.setdefault(name, {} if not index else [])
        if index:
            i = int(index[:-1])
            if not isinstance(node, list) or not i < len(node):
                have = len(node) if isinstance(node, list) else 0
                raise ScenarioError(f"--set {key}: {name} has {have} table(s) ([[{name}]]), "
                                    f"no [{i}]")
            node = node[i]
        if not isinstance(node, dict):
            raise ScenarioError(f"--set {key}: {part} is not a table")
    node[parts[-1]] = parsed


def from_dict(data: dict, *, source: str = "<dict>", text: str = "",
              overridden=frozenset(), base_dir: Path | None = None) -> Scenario:
    """Validate raw scenario data (as parsed from TOML) into a `Scenario`.

    ``overridden``: dotted keys set by ``--set``; errors in them name the option, not
    a line of the file. ``base_dir``: where a relative ``arm.urdf`` path starts (the
    scenario file's folder; default the working directory); the scenario keeps it
    absolute, in its fields and in ``raw``. ``name`` and the controller labels must
    be names (`NAME_RULE`): they become file and folder names."""
    ctx = _Context(source, text, overridden)
    top = {"name", "description", "arm", "friction", "disturbance", "noise", "mismatch",
           "initial", "reference", "simulation", "metrics", "outputs", "controllers", "plant",
           "sensors", "motors", "task", *STUDY_TABLES}
    ctx.unknown(data, top, "")
    name = ctx.typed(data, "name", str, "", default=default_name(Path(source).stem))
    problem = name_problem(name)
    if problem:
        raise ctx.error("name", f"name: a scenario name is a name, not a path ({NAME_RULE}); "
                        f"{problem}")
    description = ctx.typed(data, "description", str, "", default="")
    arm_raw = dict(ctx.section(data, "arm"))
    files = {}
    if isinstance(arm_raw.get("urdf"), str):
        # relative to the scenario file, made absolute here and in the data the scenario
        # keeps (``raw``), so that every rebuild of it -- a sweep's samples, on any
        # worker, from any working directory -- reads the same file
        if "\0" in arm_raw["urdf"] or not arm_raw["urdf"].strip():
            raise ctx.error("arm.urdf", f"arm.urdf must be a path to a URDF file, got "
                            f"{arm_raw['urdf']!r}")
        here = Path(base_dir) if base_dir is not None else Path.cwd()
        arm_raw["urdf"] = os.path.abspath(here / Path(arm_raw["urdf"]).expanduser())
        data = {**data, "arm": {**data["arm"], "urdf": arm_raw["urdf"]}}
        try:
            st = os.stat(arm_raw["urdf"])
        except OSError:
            st = None  # the arm says why ("no such file")
        if st is not None and not stat.S_ISREG(st.st_mode):
            raise ctx.error("arm.urdf", f"arm.urdf ({arm_raw['urdf']}): not a regular file")
        if st is not None and st.st_size > URDF_MAX_BYTES:
            raise ctx.error("arm.urdf", f"arm.urdf ({arm_raw['urdf']}): {st.st_size:,} bytes; a "
                            f"URDF read by smcarm is at most {URDF_MAX_BYTES:,}")
    planar = not ({"urdf", "robot"} & set(arm_raw))
    arm = ctx.build(Arm, arm_raw, "arm", raw=ctx.section(data, "arm"),
                    defaults=dict(masses=(1.0, 1.5), lengths=(1.0, 0.8)) if planar else None)
    if arm.urdf is not None:
        files.update(_urdf_digests(ctx, arm))
    n = arm.n_joints
    friction = ctx.build(Friction, ctx.section(data, "friction"), "friction")
    disturbance = ctx.build(Disturbance, ctx.section(data, "disturbance"), "disturbance")
    noise = ctx.build(MeasurementNoise, ctx.section(data, "noise"), "noise")
    mismatch = ctx.build(Mismatch, ctx.section(data, "mismatch"), "mismatch")
    initial = ctx.build(Initial, ctx.section(data, "initial"), "initial")
    for obj, prefix in ((friction, "friction"), (disturbance, "disturbance"),
                        (mismatch, "mismatch"), (initial, "initial")):
        ctx.joint_lengths(obj, prefix, n)
    try:
        plant = arm.with_payload(mismatch.payload)
        model = arm.scaled(mass=mismatch.mass_scale, length=mismatch.length_scale,
                           inertia=mismatch.inertia_scale)
    except ValueError as exc:
        raise ctx.error("mismatch", str(exc)) from None
    motors = None
    if "motors" in data:
        motors = ctx.build(Motors, ctx.section(data, "motors"), "motors")
        ctx.joint_lengths(motors, "motors", n)
        if arm.model != "physical":
            raise ctx.error("motors", f"motors: the rotors' inertia adds to a rigid-body arm; "
                            f"they need arm.model = \"physical\", got {arm.model!r}")
        if motors.model_rotors:
            model = motors.with_rotors(model)

    task = None
    if "task" in data:
        if "reference" in data:
            raise ctx.error("task", "task: a task is the reference: give [task] or [reference], "
                            "not both")
        task = _task(ctx, data, n, base_dir)
        if task.csv is not None:
            data = {**data, "task": {**data["task"], "csv": task.csv}}
            try:
                files["task.csv"] = hashlib.sha256(Path(task.csv).read_bytes()).hexdigest()
            except OSError as exc:
                raise ctx.error("task.csv", f"task.csv ({task.csv}): cannot be read "
                                f"({exc.strerror or exc})") from None
        reference = None
    else:
        ref_raw = dict(ctx.section(data, "reference"))
        kind = ctx.choice(ref_raw.pop("kind", "sinusoid"), tuple(REFERENCES), "reference.kind")
        reference = ctx.build(REFERENCES[kind], ref_raw, "reference", extra={"kind"})
        ctx.joint_lengths(reference, "reference", n)
        try:
            reference.pack(plant)
        except ValueError as exc:
            raise ctx.error("reference", f"reference: {exc}") from None

    sim = dict(ctx.section(data, "simulation"))
    setting_name = ctx.choice(sim.pop("preset", "converged"), tuple(SETTINGS) + ("custom",),
                              "simulation.preset")
    base = SETTINGS.get(setting_name, SETTINGS["converged"])
    mode = ctx.choice(sim.pop("mode", base.mode), tuple(MODES), "simulation.mode")
    t_final = ctx.number(sim.pop("t_final", 10.0), "simulation.t_final", low=0.0, low_open=True)
    cls = MODES[mode]
    start = _fields(base) if isinstance(base, cls) else {}
    settings = ctx.build(cls, {**start, **sim}, "simulation", raw=sim,
                         extra={"preset", "mode", "t_final"})
    changed = mode != base.mode or any(start.get(k) != x for k, x in sim.items())
    if setting_name != "custom" and changed:
        setting_name = f"{setting_name}+overrides"

    plan = None
    if task is not None:
        plan, reference, initial, t_final = _plan_task(ctx, task, plant, initial, settings,
                                                       t_final,
                                                       "t_final" in ctx.section(data, "simulation"))
    metrics = ctx.build(MetricsOptions, ctx.section(data, "metrics"), "metrics")
    ctx.joint_lengths(metrics, "metrics", n)
    engine = ctx.build(PlantOptions, ctx.section(data, "plant"), "plant")
    if engine.mujoco and mode != "sampled":
        raise ctx.error("plant.engine", "plant.engine = \"mujoco\" runs the sampled-data loop: "
                        "it needs simulation.mode = \"sampled\"")
    if engine.mujoco and plant.model != "physical":
        raise ctx.error("plant.engine", f"plant.engine = \"mujoco\" integrates rigid bodies: it "
                        f"needs arm.model = \"physical\", got {plant.model!r}")
    sensors = ctx.build(Sensors, ctx.section(data, "sensors"), "sensors")
    ctx.joint_lengths(sensors, "sensors", n)
    if motors is not None and sensors.encoder_side == "motor":
        # an encoder on the motor turns with the motors' gear
        if "gear_ratio" not in ctx.section(data, "sensors"):
            sensors = dataclasses.replace(sensors, gear_ratio=motors.gear_ratio)
        elif (v.broadcast("gear_ratio", sensors.gear_ratio, n)
              != v.broadcast("gear_ratio", motors.gear_ratio, n)):
            raise ctx.error("sensors.gear_ratio", "sensors.gear_ratio must equal motors.gear_ratio "
                            "for an encoder on the motor (leave it out to take the motors')")
    if sensors.active:
        if mode != "sampled":
            raise ctx.error("sensors", "sensors: the measurement chain needs simulation.mode = "
                            "\"sampled\"")
        for key, check in (("jitter", lambda: sensors.check(settings.period)),
                           ("ekf_measurement_std", lambda: sensors.estimator(n, noise.q_std))):
            try:
                check()
            except ValueError as exc:
                raise ctx.error(f"sensors.{key}", f"sensors.{exc}") from None
    if motors is not None:
        if mode != "sampled":
            raise ctx.error("motors", "motors: the drive runs at the controller's samples; it needs "
                            "simulation.mode = \"sampled\"")
        if engine.mujoco:
            raise ctx.error("motors", "motors: the motors' electrical dynamics run on smcarm's plant "
                            "only; set plant.engine = \"smcarm\" or remove [motors]")
        try:
            motors.pack(n, settings.rate, settings.substeps)
        except ValueError as exc:
            first = str(exc).split(" ", 1)[0]
            raise ctx.error(f"motors.{first}", f"motors.{exc}") from None
    if engine.mujoco and not _divides(engine.timestep, settings.period):
        raise ctx.error("plant.timestep", f"plant.timestep must divide the controller period "
                        f"(1/rate = {v.number(settings.period)} s), got {v.number(engine.timestep)}")
    outputs = ctx.build(Outputs, ctx.section(data, "outputs"), "outputs")

    ctrl_raw = ctx.section(data, "controllers")
    if not ctrl_raw:
        raise ctx.error("controllers", "the scenario needs at least one [controllers.NAME] table "
                        f"(NAME one of {', '.join(CONTROLLERS)})")
    for label in ctrl_raw:
        problem = name_problem(label)
        if problem:
            raise ctx.error(f"controllers.{label}", f"controllers.{_key(label)}: a controller "
                            f"label is a name, not a path ({NAME_RULE}); {problem}")
    controllers = {label: ctx.controller(label, body, model, initial.q)
                   for label, body in ctrl_raw.items()}
    effort = plant.limits_on_every_joint("effort")
    if effort is not None:  # the actuators' limits: a controller cannot ask for more
        controllers = {label: c if c.torque_limit is not None
                       else dataclasses.replace(c, torque_limit=effort)
                       for label, c in controllers.items()}
    for label, c in controllers.items():
        ctx.joint_lengths(c, f"controllers.{label}", n)
        try:
            # the packing's checks (lengths, the model's joint count) hold in either unit
            # (the pose's length is joint_lengths'): mapping acceleration-unit gains needs
            # M̂(pose), which the runs compute
            c.pack(plant, law=False)  # compiles nothing
        except ValueError as exc:
            raise ctx.error(f"controllers.{label}", f"controllers.{label}: {exc}") from None
    scenario = Scenario(name=name, description=description, arm=arm, plant=plant, model=model,
                        friction=friction, disturbance=disturbance, noise=noise, mismatch=mismatch,
                        reference=reference, controllers=controllers, settings=settings,
                        setting_name=setting_name, t_final=t_final, metrics=metrics,
                        outputs=outputs, initial=initial, engine=engine, sensors=sensors, motors=motors,
                        task=task, plan=plan, source=source, raw=data, files=files)
    if isinstance(settings, Continuous) and noise.active:
        raise ctx.error("noise", "measurement noise needs simulation.mode = \"sampled\"")
    if isinstance(settings, Sampled) and not math.isclose(round(t_final * settings.rate),
                                                          t_final * settings.rate, rel_tol=1e-9):
        raise ctx.error("simulation.t_final", f"simulation.t_final must be a whole number of controller periods "
                        f"(1/rate = {v.number(1 / settings.rate)} s), got {v.number(t_final)}")
    if isinstance(settings, Sampled) and round(t_final * settings.rate) % settings.output_every:
        raise ctx.error("simulation.output_every", f"simulation.output_every must divide the number "
                        f"of samples ({round(t_final * settings.rate)}), got {settings.output_every}")
    return scenario


# -- the task ---------------------------------------------------------------------------

def _task(ctx, data, n, base_dir):
    from smcarm.task.spec import TaskError, from_table
    try:
        return from_table(ctx.section(data, "task"), n, base_dir=base_dir)
    except TaskError as exc:
        raise ctx.error(exc.field, str(exc)) from None


def _plan_task(ctx, task, plant, initial, settings, t_final, t_final_given):
    """The planned task, its reference, the initial state at rest on its first
    waypoint (``initial.q`` seeds the first waypoint's inverse kinematics) and the
    run's length (the task's plus ``task.settle`` unless the scenario gives one)."""
    from smcarm.control.references import Trajectory
    from smcarm.task.plan import plan as plan_task
    from smcarm.task.plan import run_length
    from smcarm.task.spec import TaskError

    n = plant.n_joints
    if any(v.broadcast("initial.dq", initial.dq, n)):
        raise ctx.error("initial.dq", "initial.dq: a task starts at rest on its first waypoint")
    period = settings.period if isinstance(settings, Sampled) else 1e-3
    try:
        planned = plan_task(task, plant, v.broadcast("initial.q", initial.q, n), period)
    except TaskError as exc:
        raise ctx.error(exc.field, str(exc)) from None
    end = planned.duration + task.settle
    if not t_final_given:
        t_final = run_length(end, settings)
    elif t_final < planned.duration:
        raise ctx.error("simulation.t_final", f"simulation.t_final ({v.number(t_final)} s) ends "
                        f"before the task ({v.number(planned.duration)} s): leave it out to take "
                        f"the task's length plus task.settle")
    try:
        planned.schedule.check(t_final, settings.period if isinstance(settings, Sampled) else None)
    except ValueError as exc:
        raise ctx.error("task.waypoints", f"task.waypoints: {exc}") from None
    q0 = tuple(float(x) for x in planned.joint_waypoints[0])
    return planned, Trajectory(trajectory=planned.trajectory), Initial(q=q0, dq=0.0), t_final


# -- validation helpers -----------------------------------------------------------------

class _Context:
    def __init__(self, source: str, text: str, overridden=frozenset()):
        self.source = source
        self.lines = text.splitlines()
        self.overridden = set(overridden)

    def error(self, dotted: str, message: str) -> ScenarioError:
        base = re.sub(r"\[\d+\]$", "", dotted)
        setting = next((k for k in self.overridden
                        if base == k or base.startswith(k + ".") or k.startswith(base + ".")), None)
        if setting is not None:
            return ScenarioError(f"{self.source} (--set {setting}): {message}")
        line = self._line(dotted)
        where = f"{self.source}:{line}" if line else self.source
        return ScenarioError(f"{where}: {message}")

    def _line(self, dotted: str) -> int | None:
        """Line of ``key`` under its table header, or of the header (best effort)."""
        parts = dotted.split(".")
        key = re.sub(r"\[\d+\]$", "", parts[-1])
        table = ".".join(parts[:-1])
        current = ""
        header_line = table_line = None
        for no, raw in enumerate(self.lines, 1):
            s = raw.strip()
            m = re.match(r"^\[+\s*([^\]]+?)\s*\]+", s)
            if m:
                current = m.group(1).replace('"', "").replace(" ", "")
                if current == dotted:
                    header_line = no
                if current == table and table_line is None:
                    table_line = no
                continue
            if current == table and re.match(rf"^{re.escape(key)}\s*=", s):
                return no
        if header_line is None and len(parts) > 2:  # a key inside an inline table
            return self._line(".".join(parts[:-1]))
        # a key the file does not write (a default): the line of its table
        return header_line if header_line is not None else table_line

    def unknown(self, raw: dict, allowed, prefix: str) -> None:
        for key in raw:
            if key not in allowed:
                close = _suggest(key, allowed)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                dotted = f"{prefix}.{key}" if prefix else key
                raise self.error(dotted, f"{dotted}: unknown key{hint}; allowed: "
                                 f"{', '.join(sorted(allowed))}")

    def section(self, data: dict, name: str) -> dict:
        value = data.get(name, {})
        if not isinstance(value, dict):
            raise self.error(name, f"{name} must be a table ([{name}]), got {value!r}")
        return value

    def typed(self, data, key, kind, prefix, default):
        value = data.get(key, default)
        if not isinstance(value, kind):
            raise self.error(key, f"{key} must be a {kind.__name__}, got {value!r}")
        return value

    def choice(self, value, allowed, dotted):
        if value not in allowed:
            close = _suggest(value, allowed)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise self.error(dotted, f"{dotted} must be one of {', '.join(map(repr, allowed))}, "
                             f"got {value!r}{hint}")
        return value

    def number(self, value, dotted, **kw):
        if isinstance(value, bool):
            raise self.error(dotted, f"{dotted} must be a number, got {value!r}")
        try:
            return v.finite(dotted, value, **kw)
        except ValueError as exc:
            raise self.error(dotted, str(exc)) from None

    def build(self, cls, body: dict, prefix: str, *, defaults=None, extra=(), raw=None):
        """``cls(**body)`` after checking keys and value types against its fields."""
        names = {f.name: f for f in dataclasses.fields(cls) if f.init and not f.name.startswith("_")}
        names.pop("model", None) if issubclass(cls, Controller) else None
        names.pop("chain", None)
        self.unknown(raw if raw is not None else body, set(names) | set(extra), prefix)
        kwargs = dict(defaults or {})
        for key, value in body.items():
            if key in extra:
                continue
            kwargs[key] = self.convert(value, names[key], f"{prefix}.{key}")
        try:
            return cls(**kwargs)
        except ValueError as exc:
            first = re.sub(r"\[\d+\]$", "", str(exc).split(" ", 1)[0])
            dotted = f"{prefix}.{first}"
            raise self.error(dotted, f"{prefix}.{exc}") from None

    def joint_lengths(self, obj, prefix: str, n: int) -> None:
        """Every per-joint field of ``obj`` given as a list must have n entries."""
        for f in dataclasses.fields(obj):
            value = getattr(obj, f.name)
            if f.metadata.get("per_joint") and isinstance(value, tuple) and len(value) != n:
                dotted = f"{prefix}.{f.name}"
                raise self.error(dotted, f"{dotted} must hold one number per joint ({n} for this "
                                 f"arm) or a single number for all, got {len(value)}: "
                                 f"{list(value)!r}")

    def convert(self, value, f: dataclasses.Field, dotted: str) -> Any:
        """Check ``value`` against the field's annotation; lists become tuples."""
        kind = str(f.type).replace(" ", "")
        if f.metadata.get("per_joint") or kind.startswith("tuple[float,...]|None"):
            if isinstance(value, (list, tuple)):
                for i, x in enumerate(value):
                    if isinstance(x, bool) or not isinstance(x, (int, float)):
                        raise self.error(dotted, f"{dotted}[{i}] must be a number, got {x!r}")
                return tuple(float(x) for x in value)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise self.error(dotted, f"{dotted} must be a number or a list of numbers "
                                 f"(one per joint), got {value!r}")
            return float(value)
        if kind == "float|tuple[float,float,float]":  # a magnitude, or a vector of 3
            if isinstance(value, (list, tuple)):
                if len(value) != 3 or any(isinstance(x, bool) or not isinstance(x, (int, float))
                                          for x in value):
                    raise self.error(dotted, f"{dotted} must be a number or a list of 3 numbers "
                                     f"(a vector), got {value!r}")
                return tuple(float(x) for x in value)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise self.error(dotted, f"{dotted} must be a number or a list of 3 numbers, "
                                 f"got {value!r}")
            return float(value)
        if kind == "str|None":
            if not isinstance(value, str):
                raise self.error(dotted, f"{dotted} must be a string, got {value!r}")
            return value
        if isinstance(value, FuzzyBasis):  # from a controller preset
            return value
        if kind == "FuzzyBasis":
            if isinstance(value, str):
                return BASIS_NAMES[self.choice(value, tuple(BASIS_NAMES), dotted)]()
            if not isinstance(value, dict):
                raise self.error(dotted, f"{dotted} must be \"text\", \"code\" or a table with "
                                 f"centres, width, epsilon; got {value!r}")
            return self.build(FuzzyBasis, value, dotted)
        if kind.startswith("tuple[str"):
            if not isinstance(value, (list, tuple)) or not all(isinstance(x, str) for x in value):
                raise self.error(dotted, f"{dotted} must be a list of names, got {value!r}")
            for q in value:  # a field that names its allowed values (metadata "choices")
                if "choices" in f.metadata:
                    self.choice(q, tuple(f.metadata["choices"]), dotted)
            return tuple(value)
        if kind.startswith("tuple["):
            if not isinstance(value, (list, tuple)):
                raise self.error(dotted, f"{dotted} must be a list such as [1.0, 2.0], got {value!r}")
            for i, x in enumerate(value):
                if isinstance(x, bool) or not isinstance(x, (int, float)):
                    raise self.error(dotted, f"{dotted}[{i}] must be a number, got {x!r}")
            return tuple(float(x) for x in value)
        if kind == "bool":
            if not isinstance(value, bool):
                raise self.error(dotted, f"{dotted} must be true or false, got {value!r}")
            return value
        if kind == "str":
            if not isinstance(value, str):
                raise self.error(dotted, f"{dotted} must be a string, got {value!r}")
            return value
        if kind == "int":
            if isinstance(value, bool) or not isinstance(value, int):
                raise self.error(dotted, f"{dotted} must be an integer, got {value!r}")
            return value
        if kind.startswith("float"):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise self.error(dotted, f"{dotted} must be a number, got {value!r}")
            return float(value)
        return value

    def controller(self, label: str, body, model: Arm, pose=None) -> Controller:
        prefix = f"controllers.{label}"
        if not isinstance(body, dict):
            raise self.error(prefix, f"{prefix} must be a table, got {body!r}")
        body = dict(body)
        has_type = "type" in body
        kind = body.pop("type", label)
        controllers = plugins.known()
        if not isinstance(kind, str) or kind not in controllers:
            close = _suggest(kind, controllers) if isinstance(kind, str) else []
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise self.error(f"{prefix}.type" if has_type else prefix,
                             f"{prefix}: controller type must be one of {', '.join(controllers)}, "
                             f"got {kind!r}{hint}; a controller of your own joins with "
                             f"--plugin MODULE")
        cls = controllers[kind]
        preset = body.pop("preset", None)
        start = {}
        if preset is not None:
            start = dict(cls.presets.get(self.choice(preset, tuple(cls.presets), f"{prefix}.preset")))
        allowed = {f.name for f in dataclasses.fields(cls) if f.init} - {"model"}
        extra = set(body) - allowed - {"gains", "bandwidth"}
        variant = plugins.variant(kind, extra) if extra else None
        if variant is not None:  # fields only a registered variant of the law has
            cls = variant
            allowed = {f.name for f in dataclasses.fields(cls) if f.init} - {"model"}
        self._unknown_gain(cls, body, allowed | {"type", "preset", "gains", "bandwidth"}, prefix)
        if "gains" in body or "bandwidth" in body:
            start = self._auto_gains(cls, body, prefix, preset)
            body = {k: x for k, x in body.items() if k not in ("gains", "bandwidth")}
        built = self.build(cls, {**start, **body}, prefix, raw=body)
        if built.units == "acceleration" and built.pose is None and pose is not None:
            built = dataclasses.replace(built, pose=pose)  # mapped at the initial pose
        return dataclasses.replace(built, model=model)

    def _unknown_gain(self, cls, body, allowed, prefix) -> None:
        """A key the controller does not have: one line with a did-you-mean, the gains
        its class declares (with their units) and its other keys."""
        for key in body:
            if key in allowed:
                continue
            close = _suggest(key, allowed)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            gains = cls.gains()
            declared = ", ".join(f"{g.name} ({g.unit})" if g.unit and g.unit != "—" else g.name
                                 for g in gains)
            others = sorted(allowed - {g.name for g in gains})
            what = (f"the {cls.name} controller's gains: {declared}; its other keys: "
                    if gains else "allowed: ")
            raise self.error(f"{prefix}.{key}", f"{prefix}.{key}: unknown key{hint}; {what}"
                             f"{', '.join(others if gains else sorted(allowed))}")

    def _auto_gains(self, cls, body, prefix, preset) -> dict:
        """``gains = "auto"`` (and ``bandwidth``, rad/s): the gains the class's rule picks
        for the arm (`smcarm.control.base.Controller.suggested_gains`), in acceleration
        units; refused beside a preset or explicit gains."""
        if body.get("gains") != "auto":
            where = f"{prefix}.gains" if "gains" in body else f"{prefix}.bandwidth"
            raise self.error(where, f"{where}: bandwidth goes with gains = \"auto\" (the only "
                             f"value of gains), got gains = {body.get('gains')!r}")
        bandwidth = body.get("bandwidth", 10.0)
        try:
            picked = cls.suggested_gains(bandwidth=bandwidth)
        except ValueError as exc:
            raise self.error(f"{prefix}.gains", f"{prefix}.gains: {exc}") from None
        if preset is not None:
            raise self.error(f"{prefix}.preset", f"{prefix}.preset: gains = \"auto\" picks every "
                             f"gain; remove preset = {preset!r} (or gains = \"auto\")")
        given = sorted(set(body) & (set(picked) | {"units"}))
        if given:
            raise self.error(f"{prefix}.{given[0]}", f"{prefix}.{given[0]}: gains = \"auto\" picks "
                             f"{', '.join(sorted(picked))} in acceleration units; remove "
                             f"{', '.join(given)} (or gains = \"auto\")")
        return {**picked, "units": "acceleration"}


def _divides(step: float, period: float) -> bool:
    count = round(period / step)
    return count >= 1 and math.isclose(count * step, period, rel_tol=1e-9)


def _suggest(value, allowed) -> list[str]:
    """Closest allowed names: spelling neighbours, or names that ``value`` begins."""
    allowed = [str(a) for a in allowed]
    close = difflib.get_close_matches(str(value), allowed, n=1)
    return close or [a for a in allowed if a.startswith(str(value))][:1]


def _fields(obj, skip=()) -> dict:
    out = {}
    for f in dataclasses.fields(obj):
        if not f.init or f.name.startswith("_") or f.name in skip:
            continue
        value = getattr(obj, f.name)
        if value is None:
            continue
        if isinstance(value, FuzzyBasis):
            value = _fields(value)
        elif isinstance(value, tuple):
            value = list(value)
        out[f.name] = value
    return out


def _urdf_digests(ctx, arm: Arm) -> dict:
    """SHA-256 of what the arm was read from, for the scenario's key: the URDF file; for
    a xacro file, the URDF it expands to and each file the expansion read (a changed
    include is another scenario), by its path relative to the xacro file."""
    from smcarm.model.xacro_expand import expand, is_xacro

    if is_xacro(arm.urdf):
        try:
            expansion = expand(arm.urdf, arm.xacro_args)  # the arm's own, kept
        except ValueError as exc:
            raise ctx.error("arm.urdf", f"arm.urdf ({arm.urdf}): "
                            f"{str(exc).removeprefix(f'{arm.urdf}: ')}") from None
        return {"arm.urdf": expansion.digest, "arm.urdf.xacro": dict(expansion.sources)}
    try:
        return {"arm.urdf": hashlib.sha256(Path(arm.urdf).read_bytes()).hexdigest()}
    except OSError as exc:
        raise ctx.error("arm.urdf", f"arm.urdf ({arm.urdf}): cannot be read "
                        f"({exc.strerror or exc})") from None


def _reference_kind(ref) -> str:
    return next(k for k, c in REFERENCES.items() if isinstance(ref, c))
