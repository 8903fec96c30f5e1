"""The documentation stays true to the code: cited anchors exist, examples run.

The code, the presets and the reports cite ``docs/<page>.md#<anchor>``; each such
citation must name a heading of that page (an explicit ``{#id}`` or the id MkDocs
derives from the heading's text), and the anchors of the thesis page that the code is
told to use must stay. Every Python block of ``docs/examples.md`` must run against the
current API. (The site build itself, ``mkdocs build --strict``, runs in CI.)
"""

from __future__ import annotations

import contextlib
import io
import re
import unicodedata
from pathlib import Path

import pytest

from cli_helpers import registry_kept

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"

#: Anchors of docs/thesis.md that code, presets and reports cite.
STABLE = ("citation", "plant-models", "physical-model", "thesis-printed-model",
          "thesis-code-model", "friction", "kinematics", "motor", "controllers",
          "fuzzy-approximator", "indices", "errors-in-the-text", "printed-model",
          "printed-coriolis", "error-sign", "gain-reading", "membership-width",
          "friction-law", "eq-4-31", "adaptive-law-sign", "motor-eq-3-80",
          "inverse-kinematics", "printed-indices", "errors-in-the-code",
          "quirk-1-adaptive-inputs", "quirk-2-adaptive-error-rate", "quirk-3-coriolis-c21",
          "quirk-4-code-gravity", "quirk-5-parameters", "quirk-6-twisting-joint2",
          "quirk-effects", "solver", "presets")

HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*(?:\{#([A-Za-z0-9_-]+)\})?\s*$")
CITATION = re.compile(r"docs/([\w/-]+\.md)#([A-Za-z0-9_-]+)")


def slugify(text: str) -> str:
    """The id Python-Markdown's toc extension gives a heading without an explicit one."""
    text = re.sub(r"`([^`]*)`", r"\1", text)
    text = unicodedata.normalize("NFKD", text).encode("ascii", "ignore").decode()
    text = re.sub(r"[^\w\s-]", "", text).strip().lower()
    return re.sub(r"[-\s]+", "-", text)


def anchors(page: Path) -> set[str]:
    out, fenced = set(), False
    for line in page.read_text().splitlines():
        if line.startswith("```"):
            fenced = not fenced
            continue
        m = None if fenced else HEADING.match(line)
        if m:
            out.add(m.group(3) or slugify(m.group(2)))
    return out


def test_thesis_page_keeps_its_stable_anchors():
    missing = sorted(set(STABLE) - anchors(DOCS / "thesis.md"))
    assert not missing, f"docs/thesis.md lost anchors that the code cites: {missing}"


def _citing_files():
    for folder in ("src", "tests", "benchmarks"):
        yield from (p for p in (ROOT / folder).rglob("*") if p.suffix in (".py", ".toml", ".md"))
    yield ROOT / "README.md"


def test_every_cited_anchor_exists():
    cited = {}
    for path in _citing_files():
        for page, anchor in CITATION.findall(path.read_text()):
            cited.setdefault((page, anchor), path.relative_to(ROOT).as_posix())
    assert cited, "no docs/<page>.md#<anchor> citation found: the pattern is stale"
    bad = [f"{where}: docs/{page}#{anchor}" for (page, anchor), where in sorted(cited.items())
           if not (DOCS / page).is_file() or anchor not in anchors(DOCS / page)]
    assert not bad, "citations of missing pages or anchors:\n" + "\n".join(bad)


def _example_blocks():
    text = (DOCS / "examples.md").read_text()
    blocks, heading = [], "top"
    for part in re.split(r"(^## .*$)", text, flags=re.M):
        if part.startswith("## "):
            heading = slugify(part[3:])
            continue
        for k, code in enumerate(re.findall(r"^```python\n(.*?)^```", part, flags=re.M | re.S)):
            blocks.append(pytest.param(code, id=f"{heading}-{k}" if k else heading))
    return blocks


def _readme_hardware_blocks():
    text = (ROOT / "README.md").read_text()
    section = re.search(r"^## On your hardware$(.*?)^## ", text, flags=re.M | re.S).group(1)
    return re.findall(r"^```python\n(.*?)^```", section, flags=re.M | re.S)


def test_readme_hardware_example_runs(tmp_path, monkeypatch):
    """The README's DiscreteController loop runs as printed."""
    blocks = _readme_hardware_blocks()
    assert blocks and any("DiscreteController" in b for b in blocks)
    monkeypatch.chdir(tmp_path)
    for code in blocks:
        scope = {"__name__": "__readme__"}
        exec(compile(code, "README.md", "exec"), scope)
        assert scope["tau"].shape == (2,) and all(abs(x) < 1e4 for x in scope["tau"])


@pytest.mark.parametrize("code", _example_blocks())
def test_example_runs(code, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # an example that writes files writes them here
    with contextlib.redirect_stdout(io.StringIO()):
        exec(compile(code, "docs/examples.md", "exec"), {"__name__": "__docs_example__"})


def _blocks(page: Path, lang: str) -> list[str]:
    return re.findall(rf"^```{lang}\n(.*?)^```", page.read_text(), flags=re.M | re.S)


@pytest.fixture
def registry_as_found():
    with registry_kept():
        yield


@pytest.mark.slow
@pytest.mark.usefixtures("registry_as_found")
def test_writing_a_controller_runs_as_printed(tmp_path, monkeypatch):
    """docs/guide/writing-a-controller.md, followed literally: its module is written to
    my_laws.py, its script run beside it must print what the page says it prints, and
    its first command runs."""
    page = DOCS / "guide" / "writing-a-controller.md"
    module, script = _blocks(page, "python")
    assert module.startswith("# my_laws.py")
    (tmp_path / "my_laws.py").write_text(module)
    monkeypatch.chdir(tmp_path)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(script, str(page), "exec"), {"__name__": "__docs_example__"})
    printed = _blocks(page, "text")[0]
    assert out.getvalue() == printed
    command = _blocks(page, "bash")[0].splitlines()[0].split()
    assert command[:2] == ["smcarm", "run"]
    from smcarm import cli
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        assert cli.main(command[1:] + ["--no-figures"]) == 0
    assert (tmp_path / "smcarm-out" / "physical" / "runs" / "isc.npz").is_file()


# --- the API reference (docs/api.md) --------------------------------------------------

#: Modules the API reference leaves out on purpose: the command line's own modules (the
#: commands are documented on docs/guide/cli.md), the compiled closed loop's internals,
#: and packages whose __init__ is empty (their modules have sections).
API_INTERNAL = {"smcarm.cli", "smcarm.cli_errors", "smcarm.cli_hardware", "smcarm.study.cli",
                "smcarm.task.cli", "smcarm.simulation.kernel", "smcarm.simulation.layout",
                "smcarm.control.dispatch", "smcarm.backends", "smcarm.report"}


def _api_directives() -> set[str]:
    return set(re.findall(r"^::: ([\w.]+)", (DOCS / "api.md").read_text(), flags=re.M))


def _public_modules() -> list[str]:
    src = ROOT / "src"
    out = []
    for path in sorted((src / "smcarm").rglob("*.py")):
        parts = path.relative_to(src).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        if any(p.startswith("_") for p in parts):
            continue
        out.append(".".join(parts))
    return out


def test_api_page_names_every_export():
    """Every name of ``smcarm.__all__`` is in the exports table of docs/api.md, and the
    module that defines it has a section there (mkdocstrings renders it)."""
    import smcarm

    text = (DOCS / "api.md").read_text()
    directives = _api_directives()
    missing, unrendered = [], []
    for name in smcarm.__all__:
        where = smcarm._EXPORTS[name]
        module, attribute = where if isinstance(where, tuple) else (where, name)
        if f"[`{name}`][{module}.{attribute}]" not in text:
            missing.append(f"{name} ([`{name}`][{module}.{attribute}])")
        if module not in directives:
            unrendered.append(f"{name}: ::: {module}")
    assert not missing, "exports missing from docs/api.md's table: " + ", ".join(missing)
    assert not unrendered, "exports whose module has no section: " + ", ".join(unrendered)


def test_api_page_covers_every_public_module():
    """Each public module of the package has a ``::: module`` section in docs/api.md or
    is named in API_INTERNAL, so that a new module cannot go unnoticed; and so does
    every subpackage that ``smcarm.<name>`` reaches."""
    import smcarm

    directives = _api_directives()
    modules = _public_modules()
    absent = [m for m in modules if m not in directives and m not in API_INTERNAL]
    assert not absent, "public modules without a section in docs/api.md: " + ", ".join(absent)
    stale = sorted((directives | API_INTERNAL) - set(modules))
    assert not stale, f"docs/api.md or API_INTERNAL names modules that do not exist: {stale}"
    unreached = [name for name in smcarm._SUBMODULES
                 if not any(d == f"smcarm.{name}" or d.startswith(f"smcarm.{name}.")
                            for d in directives)]
    assert not unreached, f"subpackages without a section: {unreached}"


def test_controllers_page_gains_tables_are_the_classes():
    """Every gains table of docs/guide/controllers.md is what the classes declare
    (`smcarm.control.gains_table.fill`); run ``python -m smcarm.control.gains_table
    docs/guide/controllers.md`` after changing a gain. Every built-in has its table."""
    from smcarm.control.gains_table import MARKER, fill
    from smcarm.control.registry import BUILT_IN

    page = DOCS / "guide" / "controllers.md"
    text = page.read_text()
    assert fill(text) == text, ("docs/guide/controllers.md's gains tables differ from the "
                                "classes: run python -m smcarm.control.gains "
                                "docs/guide/controllers.md")
    assert sorted(m.group(2) for m in MARKER.finditer(text)) == sorted(BUILT_IN)
