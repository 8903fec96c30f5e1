"""The gains table of a controller, made from its class's declarations
(`smcarm.control.gains.gain`): what docs/guide/controllers.md shows between its
markers, rewritten by ``python -m smcarm.control.gains_table docs/guide/controllers.md``
(and checked against the classes by the docs tests)."""

from __future__ import annotations

import re
import sys

from smcarm import _checks as v
from smcarm.control.registry import CONTROLLERS


def table(cls) -> str:
    """The Markdown table of ``cls``'s declared gains: name, unit, per joint or scalar,
    allowed values, default, meaning (what docs/guide/controllers.md shows)."""
    rows = ["| gain | unit | per joint | allowed | default | meaning |",
            "|---|---|---|---|---|---|"]
    for g in cls.gains():
        unit = g.unit or "—"
        if g.inertia and g.acceleration_unit:
            unit += f" (acceleration units: {g.acceleration_unit})"
        cells = (f"`{g.name}`", unit, "per joint" if g.per_joint else "one number",
                 g.describe_constraint(), default_text(g.default), g.doc)
        rows.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return "\n".join(rows)


#: Where a page holds a generated gains table: between these two lines.
MARKER = re.compile(r"(<!-- gains ([a-z][a-z0-9_-]*): [^\n]*-->\n)(.*?)(<!-- /gains -->)", re.S)


def fill(text: str) -> str:
    """``text`` (a docs page) with every gains table between its markers made anew
    from the class the marker names (`table`)."""
    def one(m):
        cls = CONTROLLERS.get(m.group(2))
        if cls is None:
            raise ValueError(f"gains marker names {m.group(2)!r}, not a registered controller")
        return f"{m.group(1)}\n{table(cls)}\n\n{m.group(4)}"

    return MARKER.sub(one, text)


def main(argv=None) -> int:
    """``python -m smcarm.control.gains_table PAGE...``: rewrite the gains tables of each
    page from the classes (docs/guide/controllers.md)."""
    for path in (sys.argv[1:] if argv is None else argv):
        with open(path, encoding="utf-8") as f:
            text = f.read()
        new = fill(text)
        if new != text:
            with open(path, "w", encoding="utf-8") as f:
                f.write(new)
            print(f"{path}: gains tables written")
    return 0


def default_text(value) -> str:
    """A default as the table shows it (None: absent)."""
    if value is None:
        return "absent"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, tuple):
        return "(" + ", ".join(v.number(x) for x in value) + ")"
    return v.number(value)


if __name__ == "__main__":
    raise SystemExit(main())
