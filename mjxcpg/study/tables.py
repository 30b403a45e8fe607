"""One table model, rendered three ways: fixed-width text (the terminal), Markdown (the docs) and
HTML (the report page).

A study builds a `Table` once, from its numbers, and every renderer shows the same cells: the
counts, rank-test and leaderboard tables are never formatted by hand in three places.
"""

from __future__ import annotations

import html
from collections.abc import Sequence
from dataclasses import dataclass, field

__all__ = ["Table"]


@dataclass(frozen=True)
class Table:
    """A titled grid of formatted cells.

    Args:
        columns: the header, one name per column.
        rows: the body; each row has one already-formatted string per column.
        title: a line above the table (text, Markdown) or its caption (HTML); "" for none.
        note: a line below the table; "" for none.
        align: "l" or "r" per column; by default the first column left, the others right.
        titles: hover notes for the HTML body cells, one string per cell row by row ("" for
            none): what a cell summarises (per-seed counts behind a median, a raw p-value).

    Raises:
        ValueError: a row whose length differs from the header's, an alignment not "l"/"r",
            or titles not shaped like the rows.
    """

    columns: Sequence[str]
    rows: Sequence[Sequence[str]]
    title: str = ""
    note: str = ""
    align: Sequence[str] = field(default=())
    titles: Sequence[Sequence[str]] = field(default=())

    def __post_init__(self):
        object.__setattr__(self, "columns", tuple(str(c) for c in self.columns))
        object.__setattr__(self, "rows", tuple(tuple(str(c) for c in r) for r in self.rows))
        n = len(self.columns)
        for i, r in enumerate(self.rows):
            if len(r) != n:
                raise ValueError(f"table row {i} has {len(r)} cells, the header {n}: {r!r}")
        align = tuple(self.align) or ("l",) + ("r",) * (n - 1)
        if len(align) != n or set(align) - {"l", "r"}:
            raise ValueError(f"align must be 'l' or 'r' per column ({n}), got {self.align!r}")
        object.__setattr__(self, "align", align)
        titles = tuple(tuple(str(c) for c in r) for r in self.titles)
        if titles and [len(r) for r in titles] != [len(r) for r in self.rows]:
            raise ValueError("titles must hold one note per body cell, row by row")
        object.__setattr__(self, "titles", titles or tuple(("",) * n for _ in self.rows))

    def text(self, gap: int = 2) -> str:
        """Fixed-width text: the title, the header, a rule, the rows, the note."""
        widths = [
            max([len(c), *(len(r[i]) for r in self.rows)]) for i, c in enumerate(self.columns)
        ]

        def line(cells):
            out = [
                c.ljust(w) if a == "l" else c.rjust(w)
                for c, w, a in zip(cells, widths, self.align, strict=True)
            ]
            return (" " * gap).join(out).rstrip()

        head = line(self.columns)
        body = [head, "-" * len(head), *(line(r) for r in self.rows)]
        return "\n".join(
            ([self.title] if self.title else []) + body + ([self.note] if self.note else [])
        )

    def markdown(self) -> str:
        """A GitHub-flavoured pipe table, with the title and note as paragraphs around it."""

        def cell(c: str) -> str:
            return c.replace("|", "\\|")

        rule = ["---:" if a == "r" else "---" for a in self.align]
        body = [
            "| " + " | ".join(cell(c) for c in self.columns) + " |",
            "|" + "|".join(rule) + "|",
            *("| " + " | ".join(cell(c) for c in r) + " |" for r in self.rows),
        ]
        parts = ([self.title, ""] if self.title else []) + body
        return "\n".join(parts + (["", self.note] if self.note else []))

    def html(self, cls: str = "") -> str:
        """An HTML <table> (cells escaped), the title as its caption and the note below it."""
        esc = html.escape
        attr = f' class="{esc(cls)}"' if cls else ""

        def cells(tag: str, row, notes=None) -> str:
            notes = notes or ("",) * len(row)
            out = []
            for c, a, note in zip(row, self.align, notes, strict=True):
                attrs = (' class="num"' if a == "r" else "") + (
                    f' title="{esc(note)}"' if note else ""
                )
                out.append(f"<{tag}{attrs}>{esc(c)}</{tag}>")
            return "".join(out)

        out = [f"<table{attr}>"]
        if self.title:
            out.append(f"<caption>{esc(self.title)}</caption>")
        out.append(f"<thead><tr>{cells('th', self.columns)}</tr></thead>")
        out.append(
            "<tbody>"
            + "".join(
                f"<tr>{cells('td', r, n)}</tr>" for r, n in zip(self.rows, self.titles, strict=True)
            )
            + "</tbody>"
        )
        out.append("</table>")
        if self.note:
            out.append(f'<p class="table-note">{esc(self.note)}</p>')
        return "\n".join(out)
