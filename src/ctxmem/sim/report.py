"""Terminal output of the simulator: the paper's tables, summaries, a progress bar.

On a terminal, false alarms are red and missed items blue, as in the paper's
Tables I–III; when the output is piped (``color=False``) the same cells carry
plain markers instead: ``!milk`` is a false alarm (reported, not missing),
``?banana`` a miss (missing, not reported).

Examples
--------
>>> from ctxmem.sim.metrics import score
>>> mark_items(["milk", "apple"], score(["milk", "apple"], ["milk", "banana"]), color=False)
'milk, !apple, ?banana'
"""

from __future__ import annotations

import functools
import os
import sys
import time
from collections import Counter
from collections.abc import Sequence
from typing import Any, TextIO

from ctxmem.sim.metrics import Score, Spread
from ctxmem.sim.runner import RunResult, Summary
from ctxmem.sim.scenario import Scenario, builtin_scenario

__all__ = [
    "PAPER_RESULTS",
    "ProgressBar",
    "format_run",
    "format_summary",
    "mark_items",
    "paper_experiment",
    "use_color",
]

RED = "\x1b[31m"
BLUE = "\x1b[34m"
BOLD = "\x1b[1m"
DIM = "\x1b[2m"
RESET = "\x1b[0m"

#: The paper's own figures (one run each), scored the way ctxmem scores: the list
#: handed over after day 6 of every week. Exp. 2: the text says 3 of 4 missing items
#: found; the false alarms are those of Table II's day-6 rows.
PAPER_RESULTS: dict[str, dict[str, int]] = {
    "paper-exp1": {"tp": 9, "fn": 2, "fp": 6, "weeks": 3},
    "paper-exp2": {"tp": 3, "fn": 1, "fp": 3, "weeks": 3},
    "paper-exp3": {"tp": 2, "fn": 0, "fp": 0, "weeks": 1},
}

#: The perception errors the paper counted in Exp. 1 (54 patrol visits).
PAPER_NOISE = {"views": 54, "objects": 155, "errors": 68, "spurious": 35}


#: The scenario keys that set up the robot rather than the household: a run that changes
#: only these still faces the paper's household, so the paper's figures stay a reference.
_ROBOT_KEYS: tuple[str, ...] = (
    "reasoner",
    "patrol",
    "window",
    "stcm_days",
    "visits_per_day",
    "perception",
    "check_within",
)


@functools.cache
def _builtin_dict(stem: str) -> dict[str, Any]:
    return builtin_scenario(stem).to_dict()


def _household(d: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in d.items() if k != "name" and k not in _ROBOT_KEYS}


def paper_experiment(scenario: Scenario) -> tuple[str, bool] | None:
    """Which of the paper's experiments ``scenario`` is, judged by its content.

    Returns
    -------
    (name, same_settings) or None
        The paper experiment whose household (contexts, storage, calendar, events,
        teaching views, user list) ``scenario`` holds, and whether the robot's
        settings (reasoner, patrol, STCM, visits, noise, the paper's list) are the paper's too;
        ``None`` for any other household. The scenario's name plays no part: an
        edited copy of ``paper-exp1.json`` is not the paper's experiment.

    Examples
    --------
    >>> paper_experiment(builtin_scenario(1).replace(check_within=0))
    ('paper-exp1', True)
    >>> paper_experiment(builtin_scenario(1))  # the runtime's unchecked list: not the paper's
    ('paper-exp1', False)
    >>> paper_experiment(builtin_scenario(1).replace(views_per_context=6)) is None
    True
    """
    d = scenario.to_dict()
    for stem in PAPER_RESULTS:
        b = _builtin_dict(stem)
        if _household(d) == _household(b):
            # the paper's settings are the shipped file's, with the paper's list (check_within 0)
            paper = {**b, "check_within": 0}
            return stem, all(d.get(k) == paper.get(k) for k in _ROBOT_KEYS)
    return None


def _paper_label(same_settings: bool) -> str:
    return "Paper (one run)" if same_settings else "Paper (one run, its own settings)"


def use_color(stream: TextIO) -> bool:
    """Colour when ``stream`` is a terminal and ``NO_COLOR`` is not set."""
    if os.environ.get("NO_COLOR"):
        return False
    isatty = getattr(stream, "isatty", None)
    return bool(isatty and isatty())


def _paint(text: str, code: str, color: bool) -> str:
    return f"{code}{text}{RESET}" if color else text


def mark_items(predicted: Sequence[str], s: Score, color: bool) -> str:
    """The predicted list with false alarms and misses marked (misses appended)."""
    fp = set(s.fp)
    cells = [x for x in predicted if x not in fp]
    cells += [_paint(x, RED, color) if color else f"!{x}" for x in predicted if x in fp]
    cells += [_paint(x, BLUE, color) if color else f"?{x}" for x in s.fn]
    return ", ".join(cells) if cells else "—" if color else "-"


def _visits(contexts: Sequence[str]) -> str:
    n = Counter(contexts)
    return " ".join(f"{c} {k}" for c, k in sorted(n.items()))


def _table(rows: list[list[str]], head: list[str], color: bool) -> list[str]:
    def width(cell: str) -> int:
        # ANSI codes take no room on screen
        out, skip = 0, False
        for ch in cell:
            if ch == "\x1b":
                skip = True
            elif skip:
                skip = ch != "m"
            else:
                out += 1
        return out

    widths = [max(width(r[i]) for r in [head, *rows]) for i in range(len(head))]

    def line(cells: list[str]) -> str:
        return " | ".join(c + " " * (w - width(c)) for c, w in zip(cells, widths, strict=True))

    sep = "-+-".join("-" * w for w in widths)
    return [_paint(line(head).rstrip(), BOLD, color), sep, *(line(r).rstrip() for r in rows)]


def _figures(tp: int, fp: int, fn: int) -> str:
    p = tp / (tp + fp) if tp + fp else 1.0
    r = tp / (tp + fn) if tp + fn else 1.0
    f = 2 * tp / (2 * tp + fp + fn) if 2 * tp + fp + fn else 1.0
    return f"tp {tp}  fp {fp}  fn {fn}  precision {p:.2f}  recall {r:.2f}  F1 {f:.2f}"


def _header(settings: dict[str, Any], name: str, seeds: str) -> str:
    p = settings["perception"]
    within = settings.get("check_within")
    checks = (
        ""
        if within is None
        else " · the paper's list"
        if within == 0
        else f" · checked within {within} days"
    )
    return (
        f"{name} · {seeds} · {settings['reasoner']} reasoner · {settings['patrol']} patrol"
        f"{checks} · STCM {settings['stcm_days']} days ({settings['window']}) · "
        f"{settings['visits_per_day']} visits/day · noise: miss {p['miss']:.2f}, "
        f"confuse {p['confuse']:.2f}, spurious {p['spurious_per_visit']:.2f}/view"
    )


def format_run(result: RunResult, color: bool = False) -> str:
    """One seed: a table per week like the paper's Tables I–III, then the figures.

    Parameters
    ----------
    result : RunResult
    color : bool, default False
        ANSI colours (terminal) instead of plain markers (pipe).
    """
    storage = bool(result.scenario.storage)
    out = [
        _paint(
            _header(result.settings(), result.scenario.name, f"seed {result.seed}"), BOLD, color
        ),
        "",
    ]
    for w in result.weeks:
        out.append(_paint(f"Week {w.week}", BOLD, color))
        rows = []
        for r in (x for x in result.reports if x.week == w.week):
            row = [str(r.day), mark_items(r.missing, r.score, color)]
            if storage:
                row.append(mark_items(r.in_storage, r.storage_score, color))
            row.append(_visits(r.visits))
            rows.append(row)
        head = ["day", "missing groceries"] + (["in storage"] if storage else []) + ["visits"]
        if rows:
            out += ["  " + x for x in _table(rows, head, color)]
        else:
            out.append("  (no report this week)")
        t = w.totals
        handed = (
            ""
            if w.day is None or w.day == result.scenario.days_per_week
            else f" (list of day {w.day})"
        )
        out.append(f"  week {w.week}{handed}: " + _figures(t.tp, t.fp, t.fn))
        if w.user_list is not None:
            sugg = ", ".join(w.suggestions or ()) or "nothing"
            out.append(f"  user's list: {', '.join(w.user_list)} -> the robot adds: {sugg}")
        out.append("")
    t = result.totals
    out.append(
        _paint(f"Total over {t.weeks} week{'s' if t.weeks != 1 else ''}: ", BOLD, color)
        + _figures(t.tp, t.fp, t.fn)
        + f"  false alarms/week {t.false_alarms_per_week:.2f}"
    )
    which = paper_experiment(result.scenario)
    if which is not None:
        paper = PAPER_RESULTS[which[0]]
        out.append(
            f"{_paper_label(which[1])}:   "
            + _figures(paper["tp"], paper["fp"], paper["fn"])
            + f"  false alarms/week {paper['fp'] / paper['weeks']:.2f}"
        )
    n = result.noise.get("patrol")
    if n is not None and n.views:
        pct = 100 * n.errors / n.objects if n.objects else 0.0
        spur = 100 * n.spurious / n.objects if n.objects else 0.0
        out.append(
            f"Perception on patrol: {n.views} views, {n.objects} objects, {n.errors} missed or "
            f"mislabelled ({pct:.1f}%: {n.missed} missed, {n.confused} mislabelled), "
            f"{n.spurious} spurious ({spur:.1f}%)"
        )
        if which is not None and which[0] == "paper-exp1":
            out.append("  paper, Exp. 1: 54 views, 155 objects, 68 (43.8%), 35 spurious (22.6%)")
    if not color:
        out.append(
            "Markers: !item false alarm (reported, not missing); "
            "?item missed (missing, not reported)"
        )
    else:
        out.append(
            f"Colours: {_paint('false alarm', RED, True)} (reported, not missing); "
            f"{_paint('missed', BLUE, True)} (missing, not reported)"
        )
    return "\n".join(out)


def _pm(s: Spread, digits: int = 2) -> str:
    return f"{s.mean:.{digits}f} ± {s.sd:.{digits}f}"


def format_summary(summary: Summary, color: bool = False, scenario: Scenario | None = None) -> str:
    """Many seeds: mean ± sd of recall, precision, F1 and false alarms per week.

    Parameters
    ----------
    summary : Summary
    color : bool, default False
        ANSI colours (terminal) instead of plain text.
    scenario : Scenario, optional
        The scenario the runs used. When its household is one of the paper's
        experiments (see :func:`paper_experiment`), the paper's own figures follow
        the table; without it they are left out, since a summary holds no household.
    """
    seeds = summary.seeds
    span = f"{len(seeds)} seeds" + (f" ({seeds[0]}..{seeds[-1]})" if seeds else "")
    out = [_paint(_header(dict(summary.settings), summary.scenario, span), BOLD, color), ""]
    head = ["week", "recall", "precision", "F1", "false alarms/week"]
    rows = []
    for i, w in enumerate(summary.weeks):
        rows.append(
            [
                str(i + 1),
                *(_pm(w[k]) for k in ("recall", "precision", "f1", "false_alarms_per_week")),
            ]
        )
    t = summary.total
    rows.append(
        ["all", *(_pm(t[k]) for k in ("recall", "precision", "f1", "false_alarms_per_week"))]
    )
    out += _table(rows, head, color)
    which = paper_experiment(scenario) if scenario is not None else None
    if which is not None:
        paper = PAPER_RESULTS[which[0]]
        tp, fp, fn = paper["tp"], paper["fp"], paper["fn"]
        out.append("")
        out.append(
            f"{_paper_label(which[1])}: recall {tp}/{tp + fn} = {tp / (tp + fn):.2f}, precision "
            f"{tp / (tp + fp) if tp + fp else 1.0:.2f}, F1 {2 * tp / (2 * tp + fp + fn):.2f}, "
            f"false alarms/week {fp / paper['weeks']:.2f}"
        )
    n = summary.noise
    if n.get("objects"):
        out.append(
            f"Perception on patrol, mean per run: {n['views']:.0f} views, "
            f"{n['objects']:.1f} objects, "
            f"{n['errors']:.1f} missed or mislabelled ({100 * n['errors'] / n['objects']:.1f}%), "
            f"{n['spurious']:.1f} spurious ({100 * n['spurious'] / n['objects']:.1f}%)"
        )
    out.append("(± is the standard deviation over seeds; each seed's figures sum its weeks.)")
    return "\n".join(out)


class ProgressBar:
    """A one-line progress bar on ``stream`` (stderr), drawn only on a terminal.

    Call it as ``bar(done, total)``; it is silent when the stream is piped.
    """

    def __init__(self, label: str = "", stream: TextIO | None = None, width: int = 30) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.label = label
        self.width = width
        isatty = getattr(self.stream, "isatty", None)
        self.enabled = bool(isatty and isatty())
        self._start = time.perf_counter()
        self._last = 0.0

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if done < total and now - self._last < 0.1:
            return
        self._last = now
        frac = done / total if total else 1.0
        fill = round(frac * self.width)
        bar = "#" * fill + "." * (self.width - fill)
        el = now - self._start
        eta = el / frac - el if frac > 0 else 0.0
        self.stream.write(f"\r{self.label} [{bar}] {done}/{total}  {el:5.1f}s  eta {eta:5.1f}s")
        if done >= total:
            self.stream.write("\n")
        self.stream.flush()
