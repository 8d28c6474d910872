"""A small document model for reports, rendered to Markdown and to HTML.

A report is a list of blocks (:class:`Heading`, :class:`Paragraph`,
:class:`Table`, :class:`Figure`, :class:`BulletList`).  The same blocks give
``report.md`` and ``report.html``, so the two always show the same numbers.
Every number is formatted by :func:`fmt`, which the tests use too when they
look the Markdown's numbers up in ``data.json``.

Inline markup in text: ```code``` and ``**bold**``; nothing else is
interpreted, and everything is HTML-escaped.
"""

from __future__ import annotations

import html
import re
from dataclasses import dataclass
from importlib import resources
from string import Template
from typing import Any

import numpy as np

__all__ = ["Heading", "Paragraph", "Table", "Figure", "BulletList", "Block", "fmt",
           "render_markdown", "render_html", "NUMBER_DIGITS"]

#: Significant digits of every number shown in a report.
NUMBER_DIGITS = 6


def fmt(x: Any, digits: int = NUMBER_DIGITS) -> str:
    """Format a value for a report: floats to ``digits`` significant digits.

    ``None`` and non-finite floats (which never reach ``data.json``) print
    as ``n/a``; integers print exactly; booleans as ``yes``/``no``.
    """
    if x is None:
        return "n/a"
    if isinstance(x, (bool, np.bool_)):
        return "yes" if x else "no"
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    if isinstance(x, (float, np.floating)):
        f = float(x)
        if not np.isfinite(f):
            return "n/a"
        return f"{f:.{digits}g}"
    return str(x)


@dataclass(frozen=True)
class Heading:
    """A section heading; ``level`` 1 is the title."""

    text: str
    level: int = 2


@dataclass(frozen=True)
class Paragraph:
    """A paragraph of text (inline ```code``` and ``**bold**`` allowed)."""

    text: str


@dataclass(frozen=True)
class Table:
    """A table of already formatted cells (use :func:`fmt`)."""

    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]


@dataclass(frozen=True)
class Figure:
    """A figure: ``path`` relative to the report folder, a caption and alt text."""

    path: str
    caption: str
    alt: str


@dataclass(frozen=True)
class BulletList:
    """An unordered list."""

    items: tuple[str, ...]


Block = Heading | Paragraph | Table | Figure | BulletList


def _md_cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def render_markdown(blocks: list[Block]) -> str:
    """The blocks as GitHub-flavoured Markdown."""
    out: list[str] = []
    for b in blocks:
        if isinstance(b, Heading):
            out.append("#" * b.level + " " + b.text)
        elif isinstance(b, Paragraph):
            out.append(b.text)
        elif isinstance(b, Table):
            out.append("| " + " | ".join(_md_cell(h) for h in b.header) + " |")
            out[-1] += "\n|" + "|".join(" --- " for _ in b.header) + "|"
            for row in b.rows:
                out[-1] += "\n| " + " | ".join(_md_cell(c) for c in row) + " |"
        elif isinstance(b, Figure):
            out.append(f"![{b.alt}]({b.path})\n\n*{b.caption}*")
        elif isinstance(b, BulletList):
            out.append("\n".join(f"- {item}" for item in b.items))
        else:  # pragma: no cover - the Block union is closed
            raise TypeError(f"unknown report block {b!r}")
    return "\n\n".join(out) + "\n"


_CODE = re.compile(r"`([^`]+)`")
_BOLD = re.compile(r"\*\*([^*]+)\*\*")


def _inline(text: str) -> str:
    s = html.escape(text, quote=True)
    s = _CODE.sub(r"<code>\1</code>", s)
    return _BOLD.sub(r"<strong>\1</strong>", s)


def _slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-") or "section"


def render_html(blocks: list[Block], *, title: str) -> str:
    """The blocks as one HTML page (template ``reports/templates/report.html``).

    Images are linked relatively (``figures/*.png``), so the page works from
    the report folder opened with a browser (``file://``).
    """
    body: list[str] = []
    toc: list[str] = []
    header = ""
    if blocks and isinstance(blocks[0], Heading) and blocks[0].level == 1:
        header = f'<h1 id="{_slug(blocks[0].text)}">{_inline(blocks[0].text)}</h1>'
        blocks = blocks[1:]
    for b in blocks:
        if isinstance(b, Heading):
            level = min(max(b.level, 1), 6)
            anchor = _slug(b.text)
            if level == 2:
                toc.append(f'<li><a href="#{anchor}">{_inline(b.text)}</a></li>')
            body.append(f'<h{level} id="{anchor}">{_inline(b.text)}</h{level}>')
        elif isinstance(b, Paragraph):
            body.append(f"<p>{_inline(b.text)}</p>")
        elif isinstance(b, Table):
            head = "".join(f"<th>{_inline(h)}</th>" for h in b.header)
            rows = "\n".join("<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in r) + "</tr>"
                             for r in b.rows)
            body.append(f"<table>\n<thead><tr>{head}</tr></thead>\n<tbody>\n{rows}\n"
                        "</tbody>\n</table>")
        elif isinstance(b, Figure):
            src = html.escape(b.path, quote=True)
            body.append(f'<figure><img src="{src}" alt="{html.escape(b.alt, quote=True)}">'
                        f"<figcaption>{_inline(b.caption)}</figcaption></figure>")
        elif isinstance(b, BulletList):
            items = "".join(f"<li>{_inline(i)}</li>" for i in b.items)
            body.append(f"<ul>{items}</ul>")
        else:  # pragma: no cover
            raise TypeError(f"unknown report block {b!r}")
    templates = resources.files("eavesguard.reports.render").joinpath("templates")
    template = Template(templates.joinpath("report.html")
                        .read_text(encoding="utf-8"))
    return template.substitute(title=html.escape(title), header=header, toc="\n".join(toc),
                               body="\n".join(body))
