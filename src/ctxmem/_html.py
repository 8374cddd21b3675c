"""How results show themselves: HTML tables for Jupyter, plain tables for a terminal.

:class:`~ctxmem.predict.MissingReport`, :class:`~ctxmem.sim.runner.RunResult` and
:class:`~ctxmem.sim.compare.Comparison` call these functions from their ``_repr_html_`` and
``__repr__``; nothing here is public. Every name that reaches HTML (items, contexts,
scenarios, reasoners) is escaped, and every plain line is cut to :data:`WIDTH` columns.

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
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ctxmem.predict import MissingReport
    from ctxmem.sim.compare import Comparison
    from ctxmem.sim.metrics import Spread
    from ctxmem.sim.runner import RunResult

__all__ = [
    "WIDTH",
    "comparison_html",
    "comparison_text",
    "explain",
    "html_table",
    "report_html",
    "report_text",
    "run_html",
    "run_text",
    "text",
    "text_table",
]

#: Columns a plain representation fits in.
WIDTH = 100

_FIGURES: tuple[tuple[str, str], ...] = (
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


def _lines(*lines: str, width: int = WIDTH) -> str:
    return "\n".join(_fit(_printable(line), width) for line in lines)


# -- a reasoner's report --------------------------------------------------------------------


def _report_rows(report: MissingReport) -> tuple[list[str], list[list[str]]]:
    probabilistic = any(i.probability is not None for i in report.items)
    head = ["item", "P(gone)" if probabilistic else "strength", "to do", "why"]
    rows = []
    for i in report.items:
        spare = i.explanation.get("spare_in")
        todo = (
            f"fetch: {spare}"
            if i.in_storage and spare
            else ("fetch from storage" if i.in_storage else "buy")
        )
        value = i.probability if i.probability is not None else i.strength
        why = {k: v for k, v in i.explanation.items() if k != "spare_in"}
        rows.append([i.name, f"{value:.3g}", todo, explain(why)])
    return head, rows


def _report_title(report: MissingReport) -> str:
    return (
        f"MissingReport · day {report.day} · {report.reasoner} reasoner · "
        f"to buy: {text(report.missing)} · in storage: {text(report.in_storage)}"
    )


def report_text(report: MissingReport) -> str:
    """A report as a few lines of at most :data:`WIDTH` columns."""
    title = _report_title(report)
    if not report.items:
        return _lines(title, "nothing missing")
    head, rows = _report_rows(report)
    return _lines(title) + "\n" + text_table(head, rows, cut_first=3)


def report_html(report: MissingReport) -> str:
    """A report as an HTML table (one row per item, its explanation in words)."""
    head, rows = _report_rows(report)
    if not rows:
        return f"<p>{html.escape(_report_title(report))}: nothing missing.</p>"
    return html_table(head, rows, caption=_report_title(report))


# -- a simulated run ------------------------------------------------------------------------


def _run_title(result: RunResult) -> str:
    s = result.scenario
    return f"RunResult · {s.name} · seed {result.seed} · {s.reasoner} reasoner, {s.patrol} patrol"


def _figures_line(totals: Any) -> str:
    return " · ".join(f"{name} {getattr(totals, key):.2f}" for key, name in _FIGURES)


def _week_rows(result: RunResult) -> tuple[list[str], list[list[str]]]:
    head = ["week", "report day", "to buy", "truly missing", "false alarms", "missed"]
    rows = [
        [
            str(w.week),
            text(w.day),
            text(w.missing),
            text(w.truth_missing),
            text(w.score.fp),
            text(w.score.fn),
        ]
        for w in result.weeks
    ]
    return head, rows


def run_text(result: RunResult) -> str:
    """A run's headline figures and its weekly lists, in :data:`WIDTH` columns.

    The truth column of the HTML table is left out: it is the list less its false alarms,
    plus the items missed.
    """
    head, rows = _week_rows(result)
    head, rows = head[:3] + head[4:], [r[:3] + r[4:] for r in rows]
    return _lines(_run_title(result), _figures_line(result.totals)) + "\n" + text_table(head, rows)


def run_html(result: RunResult) -> str:
    """A run's weekly lists as an HTML table, its headline figures in the caption."""
    head, rows = _week_rows(result)
    caption = f"{_run_title(result)} · {_figures_line(result.totals)}"
    return html_table(head, rows, caption=caption)


# -- a comparison ---------------------------------------------------------------------------


def _pm(s: Spread) -> str:
    return f"{s.mean:.2f} ± {s.sd:.2f}"


def _comparison_rows(c: Comparison, short: bool = False) -> tuple[list[str], list[list[str]]]:
    from ctxmem.sim.compare import _ci95  # the interval `ctxmem compare` prints

    names = [name for _, name in _FIGURES]
    if short:
        names[-1] = "alarms/week"
    head = ["arm", *names, "ΔF1 ± 95% CI" if short else "F1 − baseline (mean ± 95% CI)"]
    rows = []
    for i, arm in enumerate(c.arms):
        if i == 0:
            diff = "baseline"
        else:
            d = c.difference(i, "f1")
            diff = f"{d.mean:+.3f} ± {_ci95(d):.3f}"
        rows.append([arm.label, *(_pm(arm.summary.total[k]) for k, _ in _FIGURES), diff])
    return head, rows


def _comparison_title(c: Comparison) -> str:
    seeds = f"{len(c.seeds)} seeds ({min(c.seeds)}..{max(c.seeds)})" if c.seeds else "no seed"
    return f"Comparison · {c.scenario} · {seeds} · same seeds, paired · mean ± sd over seeds"


def comparison_text(c: Comparison) -> str:
    """The arms side by side, with the paired F1 difference, in :data:`WIDTH` columns."""
    head, rows = _comparison_rows(c, short=True)
    return _lines(_comparison_title(c)) + "\n" + text_table(head, rows)


def comparison_html(c: Comparison) -> str:
    """The arms side by side as an HTML table."""
    head, rows = _comparison_rows(c)
    return html_table(head, rows, caption=_comparison_title(c))
