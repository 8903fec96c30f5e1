"""A small document model rendered to Markdown and to self-contained HTML.

Blocks: headings, paragraphs, bullet lists, tables and figures. The HTML twin
embeds each figure's PNG, so the file can be mailed or archived alone.
"""

from __future__ import annotations

import base64
import html
from dataclasses import dataclass, field
from pathlib import Path


@dataclass
class Table:
    headers: list[str]
    rows: list[list]
    caption: str = ""


@dataclass
class Figure:
    path: Path          # the PNG, relative to the document's folder
    caption: str


@dataclass
class Document:
    title: str
    blocks: list = field(default_factory=list)

    def h(self, level: int, text: str):
        self.blocks.append(("h", level, text))

    def p(self, text: str):
        self.blocks.append(("p", text))

    def bullets(self, items):
        self.blocks.append(("ul", list(items)))

    def table(self, headers, rows, caption: str = ""):
        self.blocks.append(("table", Table(list(headers), [list(r) for r in rows], caption)))

    def figure(self, path, caption: str):
        self.blocks.append(("fig", Figure(Path(path), caption)))

    # -- rendering ------------------------------------------------------------------------

    def markdown(self) -> str:
        out = [f"# {self.title}", ""]
        for block in self.blocks:
            kind = block[0]
            if kind == "h":
                out += ["#" * (block[1] + 1) + " " + block[2], ""]
            elif kind == "p":
                out += [block[1], ""]
            elif kind == "ul":
                out += [f"- {item}" for item in block[1]] + [""]
            elif kind == "table":
                t = block[1]
                if t.caption:
                    out += [f"*{t.caption}*", ""]
                out.append("| " + " | ".join(map(_cell, t.headers)) + " |")
                out.append("|" + "|".join("---" for _ in t.headers) + "|")
                out += ["| " + " | ".join(map(_cell, r)) + " |" for r in t.rows]
                out.append("")
            elif kind == "fig":
                f = block[1]
                out += [f"![{f.caption}]({f.path.as_posix()})", "", f"*{f.caption}*", ""]
        return "\n".join(out)

    def html(self, root: Path) -> str:
        parts = [f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
                 f"<title>{html.escape(self.title)}</title><style>{_CSS}</style></head><body>",
                 f"<h1>{html.escape(self.title)}</h1>"]
        for block in self.blocks:
            kind = block[0]
            if kind == "h":
                level = min(block[1] + 1, 6)
                parts.append(f"<h{level}>{html.escape(block[2])}</h{level}>")
            elif kind == "p":
                parts.append(f"<p>{html.escape(block[1])}</p>")
            elif kind == "ul":
                parts.append("<ul>" + "".join(f"<li>{html.escape(str(i))}</li>" for i in block[1])
                             + "</ul>")
            elif kind == "table":
                t = block[1]
                cap = f"<caption>{html.escape(t.caption)}</caption>" if t.caption else ""
                head = "".join(f"<th>{html.escape(_cell(h))}</th>" for h in t.headers)
                body = "".join("<tr>" + "".join(f"<td>{html.escape(_cell(c))}</td>" for c in r)
                               + "</tr>" for r in t.rows)
                parts.append(f"<table>{cap}<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>")
            elif kind == "fig":
                f = block[1]
                data = base64.b64encode((root / f.path).read_bytes()).decode()
                parts.append(f"<figure><img alt='{html.escape(f.caption)}' "
                             f"src='data:image/png;base64,{data}'><figcaption>"
                             f"{html.escape(f.caption)}</figcaption></figure>")
        parts.append("</body></html>")
        return "\n".join(parts)


def _cell(value) -> str:
    if value is None or isinstance(value, (bool, float)):
        return fmt(value)
    return str(value).replace("|", "\\|").replace("\n", " ")


def fmt(x, digits: int = 4) -> str:
    """A number in 4 significant figures, or a dash for a missing one."""
    if x is None:
        return "–"
    if isinstance(x, float) and x != x:
        return "–"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, (int,)) and not isinstance(x, bool):
        return str(x)
    return f"{x:.{digits}g}"


_CSS = """
body{font-family:system-ui,sans-serif;max-width:70rem;margin:2rem auto;padding:0 1rem;
line-height:1.45;color:#222}
table{border-collapse:collapse;margin:1rem 0;font-size:.9rem}
td,th{border:1px solid #ccc;padding:.25rem .5rem;text-align:right}
th{background:#f3f3f3}td:first-child,th:first-child{text-align:left}
caption{caption-side:top;font-style:italic;text-align:left;padding:.3rem 0}
figure{margin:1rem 0}img{max-width:100%}figcaption{font-style:italic;font-size:.9rem}
h2{border-bottom:1px solid #ddd;padding-bottom:.2rem;margin-top:2.5rem}
"""
