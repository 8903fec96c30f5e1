"""The scenario schema: shipped presets, round trips, ``--set`` overrides and a corpus
of bad scenario files, each of which must fail with one line naming the file, the
field and (where the key stands in the file) its line."""

from __future__ import annotations

import dataclasses
import math
import re
import tomllib

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from smcarm.control.fuzzy import FuzzyBasis
from smcarm.control.registry import CONTROLLERS
from smcarm.scenario import SETTINGS, Scenario, ScenarioError, load, preset_names, to_toml
from smcarm.scenario.schema import apply_override, from_dict
from smcarm.simulation.settings import Continuous, Sampled

PRESETS = preset_names()
#: The presets of the thesis's two-link arm: the overrides below are written for two
#: joints (the n-joint presets' overrides: tests/scenario/test_n_joint_scenarios.py).
TWO_LINK_PRESETS = [p for p in PRESETS if load(p).n_joints == 2]

#: A small valid scenario of our own, so the corpus does not depend on the presets'
#: contents (which change). Each bad case edits one thing in it.
BASE = """\
name = "mini"
[arm]
masses = [1.0, 1.5]
[reference]
kind = "sinusoid"
[simulation]
t_final = 1.0
[controllers.smc]
preset = "table-5.4"
"""
AFSTSMC = '[controllers.afstsmc]\npreset = "table-5.3"\n'


def write(tmp_path, name: str, text: str):
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


def line_of(text: str, marker: str) -> int:
    """1-based line of the first line of ``text`` that starts with ``marker``."""
    for no, line in enumerate(text.splitlines(), 1):
        if line.strip().startswith(marker):
            return no
    raise AssertionError(f"marker {marker!r} not in the scenario text")


def section_lines(text: str, header: str) -> set[int]:
    """Lines of a table: its header and every line up to the next header."""
    lines = text.splitlines()
    start = line_of(text, header)
    out = {start}
    for no in range(start + 1, len(lines) + 1):
        if lines[no - 1].lstrip().startswith("["):
            break
        out.add(no)
    return out


# -- the shipped presets ----------------------------------------------------------------

def test_there_are_presets():
    assert PRESETS
    assert len(set(PRESETS)) == len(PRESETS)


@pytest.mark.parametrize("name", PRESETS)
def test_every_preset_loads(name):
    sc = load(name)
    assert isinstance(sc, Scenario)
    assert sc.source == f"{name}.toml"
    assert sc.name and sc.description
    assert sc.t_final > 0
    assert sc.controllers
    for label, c in sc.controllers.items():
        assert c.name in CONTROLLERS, label
        assert isinstance(c, CONTROLLERS[c.name])
        assert c.model == sc.model  # controllers carry the scenario's model of the arm
    # the plant is the nominal arm plus the payload the model does not know
    assert sc.plant.n_joints == sc.arm.n_joints == sc.model.n_joints
    if sc.arm.chain is None:  # a planar arm: the payload sits on the last mass
        assert sc.plant.masses[-1] == pytest.approx(sc.arm.masses[-1] + sc.mismatch.payload)


@pytest.mark.parametrize("name", PRESETS)
def test_preset_by_path_equals_preset_by_name(name):
    from smcarm.scenario.schema import PRESETS_DIR
    assert load(str(PRESETS_DIR / f"{name}.toml")).resolved() == load(name).resolved()


# -- round trips ------------------------------------------------------------------------

def round_trip(tmp_path, sc: Scenario) -> Scenario:
    text = to_toml(sc)
    tomllib.loads(text)  # valid TOML
    return load(str(write(tmp_path, "resolved", text)))


@pytest.mark.parametrize("name", TWO_LINK_PRESETS)
@pytest.mark.parametrize("overrides", [
    [],
    ["simulation.preset=hardware-1k"],
    ["simulation.preset=ode45"],
    ["simulation.preset=custom", "simulation.mode=continuous", "simulation.rtol=1e-4"],
    ["simulation.preset=custom", "simulation.mode=sampled", "simulation.rate=2000"],
    ["mismatch.payload=0.5", "mismatch.mass_scale=[0.9, 1.1]"],
    ["noise.q_std=1e-3", "simulation.preset=converged"],
    ['reference={kind = "step", final = [0.2, 0.1], time = 0.5}'],
    ['outputs.formats=["png"]', "metrics.grid=0.1", "outputs.animation=true"],
    ["controllers.extra.type=smc", "controllers.extra.K=[5, 6]", "controllers.extra.torque_limit=[40, 40]"],
], ids=lambda o: ",".join(o) or "as-shipped")
def test_resolved_round_trips(tmp_path, name, overrides):
    if "motors" in load(name).resolved() and (
            "simulation.mode=continuous" in overrides or "simulation.preset=ode45" in overrides):
        with pytest.raises(ScenarioError, match="motors: the drive runs at the controller's "
                                                "samples"):
            load(name, overrides)  # a digital drive has no continuous-time loop
        return
    sc = load(name, overrides)
    back = round_trip(tmp_path, sc)
    assert back.resolved() == sc.resolved()
    assert back.settings == sc.settings
    assert back.controllers == sc.controllers


def test_resolved_round_trips_a_cartesian_reference(tmp_path):
    text = BASE.replace('kind = "sinusoid"', 'kind = "cartesian-circle"\ncentre = [1.0, 0.5]\n'
                        'radius = 0.2\nelbow = "up"')
    sc = load(str(write(tmp_path, "circle", text)))
    assert round_trip(tmp_path, sc).resolved() == sc.resolved()


def test_resolved_round_trips_a_simulation_override(tmp_path):
    sc = load(PRESETS[0], ["simulation.preset=converged", "simulation.rate=20000"])
    assert round_trip(tmp_path, sc).resolved() == sc.resolved()


def test_resolved_round_trips_a_mode_switch(tmp_path):
    sc = load(PRESETS[0], ["simulation.preset=converged", "simulation.mode=continuous"])
    assert isinstance(sc.settings, Continuous)
    assert sc.setting_name != "converged"  # it is not the converged sampled-data setting
    assert round_trip(tmp_path, sc).resolved() == sc.resolved()


def test_resolved_round_trips_the_armature(tmp_path):
    """[arm] armature reaches the nominal arm, the plant and the controllers' model
    (payload and scaling keep it), and `show` writes it back."""
    text = BASE.replace("masses = [1.0, 1.5]", "masses = [1.0, 1.5]\narmature = [0.25, 0.5]")
    sc = load(str(write(tmp_path, "armature", text + "[mismatch]\npayload = 0.3\n"
                                               "mass_scale = [1.2, 0.9]\n")))
    for arm in (sc.arm, sc.plant, sc.model):
        assert arm.armature == (0.25, 0.5)
        assert arm.pack()[-2:].tolist() == [0.25, 0.5]
    assert "armature = [0.25, 0.5]" in to_toml(sc)
    back = round_trip(tmp_path, sc)
    assert back.resolved() == sc.resolved() and back.plant == sc.plant
    assert sc.resolved(per_joint_lists=True)["arm"]["armature"] == [0.25, 0.5]
    one = load(str(write(tmp_path, "one", text.replace("[0.25, 0.5]", "0.25"))))
    assert one.resolved(per_joint_lists=True)["arm"]["armature"] == [0.25, 0.25]


# -- --set overrides --------------------------------------------------------------------

@pytest.fixture
def base(tmp_path):
    return str(write(tmp_path, "base", BASE + AFSTSMC))


OVERRIDES = [
    # numbers
    ("simulation.t_final=2", lambda sc: sc.t_final == 2.0),
    ("arm.gravity=9.7", lambda sc: sc.arm.gravity == 9.7),
    ("simulation.rate=2000", lambda sc: isinstance(sc.settings, Sampled) and sc.settings.rate == 2000.0),
    ("noise.seed=7", lambda sc: sc.noise.seed == 7),
    ("mismatch.payload=0.5", lambda sc: sc.plant.masses[1] == sc.arm.masses[1] + 0.5),
    # lists
    ("arm.masses=[2, 3]", lambda sc: sc.arm.masses == (2.0, 3.0)),
    ("reference.amplitude=[0.2,0.1]", lambda sc: sc.reference.amplitude == (0.2, 0.1)),
    ('outputs.formats=["png", "pdf"]', lambda sc: sc.outputs.formats == ("png", "pdf")),
    # booleans
    ("outputs.animation=true", lambda sc: sc.outputs.animation is True),
    # quoted strings
    ('name="my-run"', lambda sc: sc.name == "my-run"),
    ("description='single quotes'", lambda sc: sc.description == "single quotes"),
    # bare words become strings
    ("friction.law=sin", lambda sc: sc.friction.law == "sin"),
    ("arm.model=thesis-code", lambda sc: sc.arm.model == "thesis-code"),
    ("simulation.preset=hardware-1k", lambda sc: sc.settings == SETTINGS["hardware-1k"]),
    ("reference.kind=quintic", lambda sc: type(sc.reference).__name__ == "Quintic"),
    # nested controllers.X.Y
    ("controllers.smc.K=[30,30]", lambda sc: sc.controllers["smc"].K == (30.0, 30.0)),
    ("controllers.smc.phi=0.05", lambda sc: sc.controllers["smc"].phi == 0.05),
    # (the thesis's variant of the law has quirks, the law itself none)
    ('controllers.smc.quirks=["coriolis-c21"]',
     lambda sc: getattr(sc.controllers["smc"], "quirks", ()) == ("coriolis-c21",)),
    ("controllers.afstsmc.k_sqrt=[3, 4]", lambda sc: sc.controllers["afstsmc"].k_sqrt == (3.0, 4.0)),
    ("controllers.afstsmc.basis=code", lambda sc: sc.controllers["afstsmc"].basis == FuzzyBasis.code()),
    ("controllers.afstsmc.basis.width=0.5", lambda sc: sc.controllers["afstsmc"].basis.width == 0.5),
    ("controllers.extra.type=stsmc", lambda sc: "extra" in sc.controllers and sc.controllers["extra"].name == "stsmc"),
    ("controllers.pid.Kp=[50, 50]", lambda sc: "pid" in sc.controllers and sc.controllers["pid"].Kp == (50.0, 50.0)),
]


@pytest.mark.parametrize("item, check", OVERRIDES, ids=[o[0] for o in OVERRIDES])
def test_override(base, item, check):
    before = load(base)
    sc = load(base, [item])
    assert check(sc)
    assert not check(before), "the override must change something"


def test_basis_override_replaces_the_preset_basis(base):
    sc = load(base, ["controllers.afstsmc.preset=appendix"])
    assert sc.controllers["afstsmc"].basis == FuzzyBasis.code()  # the appendix preset's
    sc = load(base, ["controllers.afstsmc.preset=appendix", "controllers.afstsmc.basis=text"])
    assert sc.controllers["afstsmc"].basis == FuzzyBasis.text()


def test_overrides_apply_in_order(base):
    sc = load(base, ["simulation.t_final=2", "simulation.t_final=3"])
    assert sc.t_final == 3.0


def test_override_does_not_touch_the_file(base):
    text = open(base).read()
    load(base, ["arm.masses=[2, 3]"])
    assert open(base).read() == text
    assert load(base).arm.masses == (1.0, 1.5)


@pytest.mark.parametrize("name", TWO_LINK_PRESETS)
def test_override_on_every_preset(name):
    sc = load(name, ["simulation.t_final=2", "arm.masses=[2, 3]"])
    assert sc.t_final == 2.0 and sc.arm.masses == (2.0, 3.0)
    label = next(iter(sc.controllers))
    kind = sc.controllers[label].name
    sc = load(name, [f"controllers.{label}.torque_limit=[40, 50]"])
    assert sc.controllers[label].torque_limit == (40.0, 50.0)
    assert sc.controllers[label].name == kind


@pytest.mark.parametrize("value, expected", [
    ("1", 1), ("-2.5", -2.5), ("1e-3", 1e-3), ("[1, 2]", [1, 2]), ("[1.5,2]", [1.5, 2]),
    ('"quoted"', "quoted"), ("true", True), ("false", False),
    ("sin", "sin"), ("thesis-code", "thesis-code"), ("hardware-1k", "hardware-1k"),
    ("  spaced  ", "spaced"), ("{a = 1}", {"a": 1}),
])
def test_apply_override_values(value, expected):
    data = {}
    apply_override(data, f"a.b.c={value}")
    assert data == {"a": {"b": {"c": expected}}}


def test_apply_override_inf():
    data = {}
    apply_override(data, "x=inf")
    assert math.isinf(data["x"])


@pytest.mark.parametrize("item", [
    "novalue", "=1", "a..b=1", ".a=1", "a.=1", "a b=1", "x=[1,", "x=a b", "x=", "x=a=b",
    "x={", "x=\"unterminated",
])
def test_apply_override_rejects(item):
    with pytest.raises(ScenarioError) as exc:
        apply_override({}, item)
    msg = str(exc.value)
    assert "\n" not in msg and msg.startswith("--set")


def test_apply_override_through_a_non_table():
    with pytest.raises(ScenarioError, match=r"^--set arm\.masses\.x: masses is not a table$"):
        apply_override({"arm": {"masses": [1, 2]}}, "arm.masses.x=1")


KEY = st.lists(st.from_regex(r"[a-z_][a-z0-9_\-]{0,6}", fullmatch=True), min_size=1, max_size=4)
VALUE = st.one_of(st.integers(-10**6, 10**6), st.booleans(),
                  st.floats(allow_nan=False, allow_infinity=False, width=32),
                  st.lists(st.integers(-100, 100), max_size=3),
                  st.text(st.characters(codec="ascii", categories=["L", "N"]), max_size=8))


@given(KEY, VALUE)
def test_apply_override_sets_the_dotted_key(parts, value):
    import tomli_w
    text = tomli_w.dumps({"v": value})[len("v = "):].strip()
    data = {}
    apply_override(data, ".".join(parts) + "=" + text)
    node = data
    for p in parts[:-1]:
        node = node[p]
    assert node == {parts[-1]: value}


# arbitrary --set values on a valid scenario: a Scenario or a one-line ScenarioError,
# never another exception. (controllers.X.type with an unhashable value is covered by
# test_controller_type_not_a_string.)
FUZZ_KEYS = ["name", "arm", "arm.masses", "arm.model", "arm.gravity", "friction.law",
             "friction.viscous", "reference", "reference.kind", "reference.amplitude",
             "simulation", "simulation.preset", "simulation.mode", "simulation.t_final",
             "simulation.rate", "simulation.substeps", "simulation.method", "controllers",
             "controllers.smc", "controllers.smc.preset", "controllers.smc.K",
             "controllers.smc.quirks", "controllers.afstsmc.basis",
             "controllers.afstsmc.basis.width", "controllers.afstsmc.basis.centres",
             "noise.seed", "noise.q_std", "metrics.grid", "outputs.formats", "outputs.figures",
             "mismatch.payload", "disturbance.kind", "controllers.smc.torque_limit"]
FUZZ_VALUES = ["[1]", "[]", "{a=1}", "{}", "1", "-1", "0", "true", "'x'", "[[1,2],[3]]", "1e400",
               "nan", "[1,2]", "[1e400, 1]", "[true,false]", "-0.0", "99999999999999999999",
               '["a","b"]', "bare", "[1,2,3]", "{width = -1}"]


@settings(max_examples=150, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(FUZZ_KEYS), st.sampled_from(FUZZ_VALUES)),
                min_size=1, max_size=3))
def test_any_override_gives_a_scenario_or_a_scenario_error(items):
    from smcarm.scenario.schema import PRESETS_DIR
    preset = PRESETS_DIR / "thesis-corrected.toml"
    if not preset.exists():  # pragma: no cover - the preset list changed
        pytest.skip("thesis-corrected preset not shipped")
    try:
        load(str(preset), [f"{k}={v}" for k, v in items])
    except ScenarioError as exc:
        assert "\n" not in str(exc)
        assert str(exc).startswith(("thesis-corrected.toml", "--set"))


@pytest.mark.parametrize("value", ["[1]", "{a = 1}"])
def test_controller_type_not_a_string(base, value):
    with pytest.raises(ScenarioError, match=r"controllers\.smc"):
        load(base, [f"controllers.smc.type={value}"])


# -- bad scenario files -----------------------------------------------------------------

def case(id, text, field, marker=None, section=None, marks=()):
    """A bad scenario: the message must name ``field``; the line is that of ``marker``
    (a line of the file), any line of the table ``section``, or none."""
    return pytest.param(text, field, marker, section, id=id, marks=marks)


def edit(old, new, text=BASE):
    assert old in text
    return text.replace(old, new)


MASSES = "masses = [1.0, 1.5]"
KIND = 'kind = "sinusoid"'
T_FINAL = "t_final = 1.0"
CTRL = 'preset = "table-5.4"'

CORPUS = [
    # unknown keys, with did-you-mean
    case("top-unknown", 'nmae = "x"\n' + BASE, "nmae", "nmae"),
    case("arm-unknown", edit(MASSES, MASSES + "\nmasss = [1, 2]"), "arm.masss", "masss"),
    case("reference-unknown", edit(KIND, KIND + "\namplitud = [1, 1]"), "reference.amplitud", "amplitud"),
    case("simulation-unknown", edit(T_FINAL, T_FINAL + "\nrat = 1000"), "simulation.rat", "rat ="),
    case("controller-unknown", edit(CTRL, CTRL + "\nKK = [1, 2]"), "controllers.smc.KK", "KK"),
    case("metrics-unknown", BASE + "[metrics]\ngird = 0.05\n", "metrics.gird", "gird"),
    case("continuous-key-in-sampled", edit(T_FINAL, T_FINAL + "\nrtol = 1e-3"), "simulation.rtol", "rtol"),
    # wrong types
    case("masses-string", edit(MASSES, 'masses = "heavy"'), "arm.masses", "masses"),
    case("masses-element-string", edit(MASSES, 'masses = [1.0, "x"]'), "arm.masses[1]", "masses"),
    case("masses-bool", edit(MASSES, "masses = [true, 1.5]"), "arm.masses[0]", "masses"),
    # three masses make a three-link arm: the default lengths (two) do not match, and
    # the message points at the [arm] table that must give them
    case("masses-three", edit(MASSES, "masses = [1.0, 1.5, 2.0]"), "arm.lengths", "[arm]"),
    case("gravity-string", edit(MASSES, MASSES + '\ngravity = "9.8"'), "arm.gravity", "gravity"),
    case("arm-not-a-table", edit("[arm]\n" + MASSES + "\n", "arm = 3\n"), "arm", "arm ="),
    case("name-not-a-string", edit('name = "mini"', "name = 3"), "name", "name"),
    case("t_final-string", edit(T_FINAL, 't_final = "ten"'), "simulation.t_final", "t_final"),
    case("t_final-bool", edit(T_FINAL, "t_final = true"), "simulation.t_final", "t_final"),
    case("substeps-float", edit(T_FINAL, T_FINAL + "\nsubsteps = 1.5"), "simulation.substeps", "substeps"),
    case("seed-float", BASE + "[noise]\nseed = 1.5\n", "noise.seed", "seed"),
    case("quirks-not-a-list", edit(CTRL, CTRL + '\nquirks = "coriolis-c21"'), "controllers.smc.quirks", "quirks"),
    case("figures-not-bool", BASE + '[outputs]\nfigures = "yes"\n', "outputs.figures", "figures"),
    case("controller-not-a-table", edit("[controllers.smc]\n" + CTRL, "[controllers]\nsmc = 3"),
         "controllers.smc", "smc ="),
    # out-of-range values
    case("negative-mass", edit(MASSES, "masses = [-1.0, 1.5]"), "arm.masses[0]", "masses"),
    case("t_final-negative", edit(T_FINAL, "t_final = -1.0"), "simulation.t_final", "t_final"),
    case("t_final-zero", edit(T_FINAL, "t_final = 0"), "simulation.t_final", "t_final"),
    case("t_final-inf", edit(T_FINAL, "t_final = inf"), "simulation.t_final", "t_final"),
    case("rate-negative", edit(T_FINAL, T_FINAL + "\nrate = -1000.0"), "simulation.rate", "rate"),
    case("rtol-above-one", edit(T_FINAL, T_FINAL + '\npreset = "ode45"\nrtol = 2.0'), "simulation.rtol", "rtol"),
    case("negative-gain", edit(CTRL, CTRL + "\nK = [-1, 2]"), "controllers.smc.K[0]", "K ="),
    case("zero-torque-limit", edit(CTRL, CTRL + "\ntorque_limit = [0, 2]"), "controllers.smc.torque_limit", "torque_limit"),
    case("negative-noise", BASE + "[noise]\nq_std = -0.001\n", "noise.q_std", "q_std"),
    case("negative-viscous", BASE + "[friction]\nviscous = [-1.0, 1.0]\n", "friction.viscous[0]", "viscous"),
    case("zero-mass-scale", BASE + "[mismatch]\nmass_scale = [0.0, 1.0]\n", "mismatch.mass_scale[0]", "mass_scale"),
    case("negative-payload", BASE + "[mismatch]\npayload = -1\n", "mismatch.payload", "payload"),
    case("zero-grid", BASE + "[metrics]\ngrid = 0\n", "metrics.grid", "grid"),
    case("negative-step-time", edit(KIND, 'kind = "step"\ntime = -1.0'), "reference.time", "time"),
    case("basis-subtable-width", edit("[controllers.smc]\n" + CTRL, AFSTSMC + "[controllers.afstsmc.basis]\nwidth = -1"),
         "controllers.afstsmc.basis.width", "width"),
    # unknown names: controller type, preset, quirk, settings, laws
    case("controller-type", edit(CTRL, 'type = "smcc"\n' + CTRL), "controllers.smc", "type"),
    case("controller-label", edit("[controllers.smc]", "[controllers.foo]"), "controllers.foo", "[controllers.foo]"),
    case("controller-preset", edit(CTRL, 'preset = "table-9"'), "controllers.smc.preset", 'preset = "table-9"'),
    case("quirk", edit(CTRL, CTRL + '\nquirks = ["coriolis-c12"]'), "controllers.smc.quirks", "quirks"),
    case("basis-name", edit("[controllers.smc]\n" + CTRL, AFSTSMC + 'basis = "txt"'),
         "controllers.afstsmc.basis", "basis"),
    case("basis-inline-table", edit("[controllers.smc]\n" + CTRL, AFSTSMC + "basis = {width = -1}"),
         "controllers.afstsmc.basis.width", "basis"),
    case("simulation-preset", edit(T_FINAL, T_FINAL + '\npreset = "fast"'), "simulation.preset", 'preset = "fast"'),
    case("simulation-mode", edit(T_FINAL, T_FINAL + '\nmode = "discrete"'), "simulation.mode", "mode"),
    case("method", edit(T_FINAL, T_FINAL + '\nmethod = "rk5"'), "simulation.method", "method"),
    case("friction-law", BASE + '[friction]\nlaw = "tanh2"\n', "friction.law", "law"),
    case("disturbance-kind", BASE + '[disturbance]\nkind = "wind"\n', "disturbance.kind", 'kind = "wind"'),
    case("arm-model", edit(MASSES, MASSES + '\nmodel = "phys"'), "arm.model", "model"),
    # the armature: range, length, type, and only on the physical model
    case("negative-armature", edit(MASSES, MASSES + "\narmature = -0.5"), "arm.armature", "armature"),
    case("armature-element", edit(MASSES, MASSES + "\narmature = [0.1, -0.5]"), "arm.armature[1]",
         "armature"),
    case("armature-length", edit(MASSES, MASSES + "\narmature = [0.1, 0.2, 0.3]"),
         "arm.armature must hold one number per joint", "armature"),
    case("armature-string", edit(MASSES, MASSES + '\narmature = "big"'), "arm.armature", "armature"),
    case("armature-thesis-printed", edit(MASSES, MASSES + '\nmodel = "thesis-printed"\narmature = 0.1'),
         "arm.armature applies to the physical model only", "armature"),
    case("output-format", BASE + '[outputs]\nformats = ["jpg"]\n', "outputs.formats", "formats"),
    # references
    case("reference-kind", edit(KIND, 'kind = "sine"'), "reference.kind", 'kind = "sine"'),
    case("elbow", edit(KIND, 'kind = "cartesian-line"\nelbow = "sideways"'), "reference.elbow", "elbow"),
    case("unreachable-circle", edit(KIND, 'kind = "cartesian-circle"\ncentre = [5.0, 5.0]\nradius = 0.3'),
         "reference", section="[reference]"),
    # combinations the schema must refuse
    case("noise-with-continuous", edit(T_FINAL, T_FINAL + '\npreset = "ode45"') + "[noise]\nq_std = 0.001\n",
         "simulation.mode", section="[noise]"),
    case("t_final-not-a-period", edit(T_FINAL, "t_final = 1.00003"), "simulation.t_final", "t_final"),
    case("t_final-not-a-period-1k", edit(T_FINAL, 't_final = 1.0005\npreset = "hardware-1k"'),
         "simulation.t_final", "t_final"),
    case("no-controllers", edit("[controllers.smc]\n" + CTRL + "\n", ""), "controllers"),
]


@pytest.mark.parametrize("text, field, marker, section", CORPUS)
def test_bad_scenario(tmp_path, request, text, field, marker, section):
    tomllib.loads(text)  # each case is valid TOML: the schema, not the parser, refuses it
    name = request.node.callspec.id
    path = write(tmp_path, name, text)
    with pytest.raises(ScenarioError) as exc:
        load(str(path))
    msg = str(exc.value)
    assert "\n" not in msg.strip(), msg
    assert field in msg, msg
    m = re.match(rf"^{re.escape(path.name)}(?::(\d+))?: ", msg)
    assert m, f"message does not begin with the file name: {msg}"
    line = m.group(1) and int(m.group(1))
    if marker is not None:
        assert line == line_of(text, marker), msg
    elif section is not None:
        assert line in section_lines(text, section), msg
    else:
        assert line is None, msg


def test_corpus_is_large():
    assert len(CORPUS) >= 25


def test_did_you_mean(tmp_path):
    for text, hint in ((edit(MASSES, MASSES + "\nmasss = [1, 2]"), "masses"),
                       ('nmae = "x"\n' + BASE, "name"),
                       (edit(CTRL, 'preset = "table-5.5"'), "table-5.4"),
                       (edit(KIND, KIND + "\namplitud = [1, 1]"), "amplitude")):
        with pytest.raises(ScenarioError, match=rf"did you mean '{re.escape(hint)}'\?"):
            load(str(write(tmp_path, "typo", text)))


def test_invalid_toml_syntax_names_file_and_line(tmp_path):
    text = edit(T_FINAL, "t_final = = 1.0")
    path = write(tmp_path, "syntax", text)
    with pytest.raises(ScenarioError) as exc:
        load(str(path))
    msg = str(exc.value)
    assert "\n" not in msg
    assert msg.startswith("syntax.toml")
    assert re.search(rf"\bline {line_of(text, 't_final')}\b", msg), msg


@pytest.mark.parametrize("t_final", ["1.0003", "0.5005"])
def test_t_final_not_a_multiple_of_the_output_period(tmp_path, t_final):
    text = edit(T_FINAL, f't_final = {t_final}\npreset = "converged"')
    with pytest.raises(ScenarioError, match=r"simulation\.(t_final|output_every)"):
        load(str(write(tmp_path, "output-period", text)))


def test_t_final_multiple_of_the_period_is_accepted(tmp_path):
    # the counterpart of the t_final corpus cases: a whole number of periods loads
    sc = load(str(write(tmp_path, "ok", edit(T_FINAL, 't_final = 1.001\npreset = "hardware-1k"'))))
    assert sc.t_final == 1.001


def test_unknown_preset_names_the_presets():
    typo = PRESETS[0][:-1]
    with pytest.raises(ScenarioError) as exc:
        load(typo)
    msg = str(exc.value)
    assert "\n" not in msg
    assert all(p in msg for p in PRESETS)
    assert f"did you mean {PRESETS[0]!r}" in msg


def test_missing_file(tmp_path):
    path = tmp_path / "missing.toml"
    with pytest.raises(ScenarioError, match=r"missing\.toml does not exist"):
        load(str(path))


def test_bad_override_value_names_the_field(base):
    with pytest.raises(ScenarioError) as exc:
        load(base, ["arm.masses=[1, -2]"])
    msg = str(exc.value)
    assert "\n" not in msg and msg.startswith("base.toml") and "arm.masses[1]" in msg


def test_scenario_error_is_a_value_error():
    # the CLI maps ValueError to exit 2
    assert issubclass(ScenarioError, ValueError)


def test_from_dict_without_a_file():
    with pytest.raises(ScenarioError, match=r"^<dict>: .*controllers"):
        from_dict({"name": "x"})
    sc = from_dict(tomllib.loads(BASE))
    assert sc.name == "mini" and sc.source == "<dict>"


def test_mismatch_scales_the_model():
    data = tomllib.loads(BASE + "[mismatch]\nmass_scale = [0.5, 2.0]\nlength_scale = [1.0, 0.5]\n")
    sc = from_dict(data)
    assert sc.model.masses == tuple(m * k for m, k in zip(sc.arm.masses, (0.5, 2.0)))
    assert sc.model.lengths == tuple(m * k for m, k in zip(sc.arm.lengths, (1.0, 0.5)))
    assert sc.plant == sc.arm  # no payload: the plant is the nominal arm
    assert all(c.model == sc.model for c in sc.controllers.values())


def test_controller_preset_then_gains():
    data = tomllib.loads(edit(CTRL, CTRL + "\nK = [7, 8]"))
    smc = from_dict(data).controllers["smc"]
    preset = CONTROLLERS["smc"].presets["table-5.4"]
    assert smc.K == (7.0, 8.0)
    assert smc.c == preset["c"]  # the rest from the preset


def test_with_settings():
    sc = from_dict(tomllib.loads(BASE))
    other = sc.with_settings(SETTINGS["ode45"], "ode45")
    assert other.settings == SETTINGS["ode45"] and other.setting_name == "ode45"
    assert dataclasses.replace(other, settings=sc.settings, setting_name=sc.setting_name) == sc


def test_bad_set_value_names_the_option_not_a_file_line():
    # the value came from --set, so a line of the file would point at a good value
    with pytest.raises(ScenarioError) as exc:
        load("physical", ["arm.masses=[-1, 1]"])
    msg = str(exc.value)
    assert msg.startswith("physical.toml (--set arm.masses): arm.masses[0] must be"), msg
    assert not re.match(r"^physical\.toml:\d+", msg)


# -- numbers in messages are shown as given, not rounded -------------------------------------

def test_a_rejected_value_is_printed_with_all_its_digits():
    """``:g`` printed 10.00005 as 10, which is a whole number of periods."""
    with pytest.raises(ScenarioError, match=r"--set simulation\.t_final.*\(1/rate = 0\.0001 s\), "
                       r"got 10\.00005$"):
        load("thesis-corrected", ["simulation.t_final=10.00005"])
    with pytest.raises(ScenarioError, match=r"got 1\.0000123$"):  # :g showed 1.00001
        load("thesis-corrected", ["simulation.t_final=1.0000123"])


@pytest.mark.parametrize("x, text", [(10.00005, "10.00005"), (10.0, "10"), (1e-4, "0.0001"),
                                     (1 / 3, "0.3333333333333333"), (2.5e-7, "2.5e-07"),
                                     (1e20, "1e+20"), (-3, "-3"), (math.inf, "inf"),
                                     ("ten", "'ten'")])
def test_number_is_the_shortest_exact_text(x, text):
    from smcarm._checks import number

    assert number(x) == text
    if isinstance(x, float) and math.isfinite(x):
        assert float(number(x)) == x
