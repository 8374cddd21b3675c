"""Tables for results: HTML for Jupyter, plain text for a terminal.

The building blocks that result types use in their ``_repr_html_`` and ``__repr__``
(:class:`~ctxmem.predict.MissingReport` beside the algebra, a simulated run and a
comparison in :mod:`ctxmem.sim`): each type renders itself in its own module with these
cells and tables, so no layer reaches up to draw a lower one. Nothing here is public. Every
name that reaches HTML (items, contexts, scenarios, reasoners) is escaped, and every plain
line is cut to :data:`WIDTH` columns.

Examples
--------
>>> print(text_table(["item", "P(gone)"], [["milk", 0.91]]))
item | P(gone)
-----+--------
milk | 0.91
>>> html_table(["item"], [["<b>milk</b>"]]).split("<tbody>")[1]
'<tr><td>&lt;b&gt;milk&lt;/b&gt;</td></tr></tbody></table>'
"""

from __future__ import annotations

import html
import math
from collections.abc import Mapping, Sequence
from typing import Any

__all__ = ["FIGURES", "WIDTH", "explain", "html_table", "lines", "text", "text_table"]

#: Columns a plain representation fits in.
WIDTH = 100

#: The headline figures of a simulated run: (attribute, heading).
FIGURES: tuple[tuple[str, str], ...] = (
    ("recall", "recall"),
    ("precision", "precision"),
    ("f1", "F1"),
    ("false_alarms_per_week", "false alarms/week"),
)


# -- cells ----------------------------------------------------------------------------------


def text(value: Any) -> str:
    """One value as a short, readable cell: floats to 2 decimals, lists joined, None as "—"."""
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return "—" if math.isnan(value) else f"{value:.2f}"
    if isinstance(value, Mapping):
        keys = set(value)
        if keys == {"day", "context"}:  # where an item was last seen
            return f"day {value['day']} in {value['context']}"
        if keys == {"context", "probability"}:  # where an item most likely is
            return f"{value['context']} ({text(value['probability'])})"
        return ", ".join(f"{k} {text(v)}" for k, v in value.items())
    if isinstance(value, (list, tuple, set, frozenset)):
        return ", ".join(text(v) for v in value) if value else "—"
    return str(value)


def explain(explanation: Mapping[str, Any]) -> str:
    """A reasoner's explanation in words: ``"last seen: day 3, context kitchen; …"``."""
    words = {"last_seen": "never"}  # what a missing value means, where "—" would not say
    return "; ".join(
        f"{str(k).replace('_', ' ')}: {words.get(k, '—') if v is None else text(v)}"
        for k, v in explanation.items()
    )


def _printable(cell: str) -> str:
    """A cell on one line: line breaks, tabs and other control characters become spaces."""
    return "".join(ch if ch.isprintable() else " " for ch in cell)


def _fit(line: str, width: int) -> str:
    return line if len(line) <= width else line[: width - 1] + "…"


def text_table(
    head: Sequence[str],
    rows: Sequence[Sequence[Any]],
    width: int = WIDTH,
    cut_first: int | None = None,
) -> str:
    """Rows aligned under ``head``, cut so every line fits ``width``.

    Column ``cut_first`` is cut first (down to its heading), then the widest.
    """
    cells = [[_printable(c if isinstance(c, str) else text(c)) for c in r] for r in rows]
    table = [list(head), *cells]
    widths = [max(len(r[k]) for r in table) for k in range(len(head))]
    over = sum(widths) + 3 * (len(widths) - 1) - width
    if over > 0 and cut_first is not None:
        cut = min(over, widths[cut_first] - max(len(head[cut_first]), 4))
        widths[cut_first] -= max(cut, 0)
        over -= max(cut, 0)
    while over > 0:
        k = max(range(len(widths)), key=lambda i: widths[i])
        cut = min(over, widths[k] - max(len(head[k]), 4))
        if cut <= 0:
            break
        widths[k] -= cut
        over -= cut

    def line(row: Sequence[str]) -> str:
        parts = [_fit(c, w).ljust(w) for c, w in zip(row, widths, strict=True)]
        return _fit(" | ".join(parts).rstrip(), width)

    rule = "-+-".join("-" * w for w in widths)
    return "\n".join([line(table[0]), _fit(rule, width), *(line(r) for r in table[1:])])


def html_table(
    head: Sequence[str], rows: Sequence[Sequence[Any]], caption: str | None = None
) -> str:
    """An HTML table; every cell and the caption are escaped."""
    e = html.escape
    parts = ['<table class="ctxmem">']
    if caption is not None:
        parts.append(f"<caption>{e(caption)}</caption>")
    parts.append("<thead><tr>" + "".join(f"<th>{e(h)}</th>" for h in head) + "</tr></thead>")
    parts.append("<tbody>")
    for r in rows:
        cells = "".join(f"<td>{e(c if isinstance(c, str) else text(c))}</td>" for c in r)
        parts.append(f"<tr>{cells}</tr>")
    parts.append("</tbody></table>")
    return "".join(parts)


def lines(*rows: str, width: int = WIDTH) -> str:
    """``rows`` on lines of their own, each made printable and cut to ``width``."""
    return "\n".join(_fit(_printable(row), width) for row in rows)
