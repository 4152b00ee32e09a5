"""A static HTML page of a run: tables, an animation, figures. No server, no script.

Images are referenced by file name, beside the page in its folder, so the folder is the report:
it opens from disk in any browser and is shared as it is.
"""

import html
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple


class Table(NamedTuple):
    """A table of the page: its caption, column headings and rows of cell texts."""

    caption: str
    header: Sequence[str]
    rows: Sequence[Sequence[str]]


class Figure(NamedTuple):
    """An image of the page: its caption and file name (in the page's folder)."""

    caption: str
    file: str


STYLE = """
body { font-family: sans-serif; margin: 24px; color: #222; background: #fff; }
h1 { font-size: 1.5em; margin: 0 0 4px; }
p.note { color: #555; margin: 2px 0 14px; }
div.top { display: flex; flex-wrap: wrap; gap: 24px; align-items: flex-start; }
table { border-collapse: collapse; margin-bottom: 18px; }
caption { text-align: left; font-weight: bold; padding: 4px 0; }
th { background: #dbe4f0; text-align: left; }
th, td { border: 1px solid #b8c2cf; padding: 3px 10px; }
td { text-align: right; }
td:first-child { text-align: left; }
figure { margin: 0 0 18px; }
figure img, figure video { max-width: 100%; max-height: 760px; border: 1px solid #ccc; }
figcaption { color: #444; font-size: 0.9em; }
div.figures { display: flex; flex-wrap: wrap; gap: 18px; }
div.figures figure { flex: 1 1 560px; }
""".strip()


def _table(table: Table) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in table.header)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(str(cell))}</td>" for cell in row) + "</tr>"
        for row in table.rows
    )
    return (
        f"<table><caption>{html.escape(table.caption)}</caption>"
        f"<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"
    )


def _figure(figure: Figure) -> str:
    source = html.escape(figure.file, quote=True)
    if figure.file.lower().endswith(".mp4"):
        media = f'<video src="{source}" autoplay loop muted controls></video>'
    else:
        media = f'<img src="{source}" alt="{html.escape(figure.caption, quote=True)}">'
    return f"<figure>{media}<figcaption>{html.escape(figure.caption)}</figcaption></figure>"


def _links(links: Sequence[Figure]) -> str:
    if not links:
        return ""
    items = "".join(
        f'<li><a href="{html.escape(link.file, quote=True)}">{html.escape(link.caption)}</a></li>'
        for link in links
    )
    return f"<ul>{items}</ul>"


def page(
    title: str,
    notes: Sequence[str],
    tables: Sequence[Table],
    animation: Figure | None,
    figures: Sequence[Figure],
    links: Sequence[Figure] = (),
) -> str:
    """The HTML text: the title and notes, the tables beside the animation, links to other
    pages (a caption and a file each), then the figures."""
    top = "".join(_table(t) for t in tables) + _links(links)
    if animation is not None:
        top = f"<div>{top}</div>{_figure(animation)}"
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>{html.escape(title)}</title><style>\n{STYLE}\n</style></head><body>"
        f"<h1>{html.escape(title)}</h1>"
        + "".join(f'<p class="note">{html.escape(note)}</p>' for note in notes)
        + f'<div class="top">{top}</div>'
        + '<div class="figures">'
        + "".join(_figure(f) for f in figures)
        + "</div></body></html>\n"
    )


def write(path: str | Path, *args, **kwargs) -> Path:
    """Write `page(*args, **kwargs)` to `path`; returns the path."""
    path = Path(path)
    path.write_text(page(*args, **kwargs), encoding="utf-8")
    return path
