"""Reasoners and patrol policies side by side on the same seeds: ``ctxmem compare``.

Every arm (a reasoner with a patrol policy) runs the same scenario with the same
seeds. A run's randomness is split into independent streams (teaching noise,
patrol noise, storage noise, patrol choices, SUSTAIN's order), so arms that share
a patrol policy that does not look at beliefs (``random``, ``cyclic``) make the
*same visits* and see the *same noise*; an active policy visits elsewhere by
design, but its noise streams are the same. Differences are therefore paired:
for each seed, arm minus the first arm (the baseline).

Examples
--------
>>> from ctxmem.sim.compare import compare
>>> c = compare(1, range(2), [("product", "random"), ("probabilistic", "random")])
>>> [a.label for a in c.arms]
['product + random', 'probabilistic + random']
>>> c.arms[0].results[0].visits == c.arms[1].results[0].visits  # same visits, paired
True
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ctxmem._render import FIGURES as TABLE_FIGURES
from ctxmem._render import html_table, lines, text_table
from ctxmem._validation import must
from ctxmem.exceptions import ValidationError
from ctxmem.sim.metrics import Spread, spread
from ctxmem.sim.runner import RunResult, Summary, apply_overrides, run_seeds, summarise
from ctxmem.sim.scenario import Scenario, resolve_scenario

__all__ = ["Arm", "Comparison", "compare", "format_comparison"]

FIGURES: tuple[str, ...] = ("recall", "precision", "f1", "false_alarms_per_week")


@dataclass(frozen=True)
class Arm:
    """One reasoner with one patrol policy, run on every seed of the comparison."""

    reasoner: str
    patrol: str
    results: tuple[RunResult, ...]
    summary: Summary

    @property
    def label(self) -> str:
        """``"reasoner + patrol"``."""
        return f"{self.reasoner} + {self.patrol}"

    def per_seed(self, figure: str) -> list[float]:
        """A headline figure of each seed's totals, in seed order."""
        return [float(getattr(r.totals, figure)) for r in self.results]


@dataclass(frozen=True)
class Comparison:
    """Arms run on the same scenario and seeds; the first arm is the baseline."""

    scenario: str
    seeds: tuple[int, ...]
    arms: tuple[Arm, ...]

    def difference(self, arm: int, figure: str) -> Spread:
        """Per-seed ``arm − baseline`` of ``figure`` (paired), as a :class:`Spread`."""
        a, b = self.arms[arm].per_seed(figure), self.arms[0].per_seed(figure)
        return spread([x - y for x, y in zip(a, b, strict=True)])

    def wins(self, arm: int, figure: str) -> tuple[int, int, int]:
        """Seeds where ``arm`` beats, ties and trails the baseline on ``figure``.

        For false alarms, fewer is better.
        """
        sign = -1.0 if figure == "false_alarms_per_week" else 1.0
        a, b = self.arms[arm].per_seed(figure), self.arms[0].per_seed(figure)
        d = [sign * (x - y) for x, y in zip(a, b, strict=True)]
        return (
            sum(v > 1e-12 for v in d),
            sum(abs(v) <= 1e-12 for v in d),
            sum(v < -1e-12 for v in d),
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON form: each arm's summary, and paired differences from the baseline."""
        return {
            "scenario": self.scenario,
            "seeds": list(self.seeds),
            "baseline": self.arms[0].label,
            "arms": [
                {
                    "reasoner": a.reasoner,
                    "patrol": a.patrol,
                    "summary": a.summary.to_dict(),
                    "per_seed": {f: a.per_seed(f) for f in FIGURES},
                    "difference": {
                        f: {
                            **self.difference(i, f).to_dict(),
                            "ci95": _ci95(self.difference(i, f)),
                            "wins_ties_losses": list(self.wins(i, f)),
                        }
                        for f in FIGURES
                    },
                }
                for i, a in enumerate(self.arms)
            ],
        }

    def __repr__(self) -> str:
        """The arms side by side, at most 100 columns wide."""
        return comparison_text(self)

    def _repr_html_(self) -> str:
        """An HTML table of the arms for Jupyter (every name escaped)."""
        return comparison_html(self)


def _ci95(s: Spread) -> float:
    """Half-width of the normal-approximation 95 % interval of a mean difference."""
    return 1.96 * s.sd / math.sqrt(s.n) if s.n > 1 else math.nan


# -- how a comparison shows itself -----------------------------------------------------------


def _pm(s: Spread) -> str:
    return f"{s.mean:.2f} ± {s.sd:.2f}"


def _comparison_rows(c: Comparison, short: bool = False) -> tuple[list[str], list[list[str]]]:
    names = [name for _, name in TABLE_FIGURES]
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
        rows.append([arm.label, *(_pm(arm.summary.total[k]) for k, _ in TABLE_FIGURES), diff])
    return head, rows


def _comparison_title(c: Comparison) -> str:
    seeds = f"{len(c.seeds)} seeds ({min(c.seeds)}..{max(c.seeds)})" if c.seeds else "no seed"
    return f"Comparison · {c.scenario} · {seeds} · same seeds, paired · mean ± sd over seeds"


def comparison_text(c: Comparison) -> str:
    """The arms side by side, with the paired F1 difference, in at most 100 columns."""
    head, rows = _comparison_rows(c, short=True)
    return lines(_comparison_title(c)) + "\n" + text_table(head, rows)


def comparison_html(c: Comparison) -> str:
    """The arms side by side as an HTML table."""
    head, rows = _comparison_rows(c)
    return html_table(head, rows, caption=_comparison_title(c))


def compare(
    experiment: int | str | Path | Scenario,
    seeds: Iterable[int],
    arms: Sequence[tuple[str, str]],
    *,
    workers: int | None = 1,
    progress: Callable[[int, int], None] | None = None,
    **overrides: Any,
) -> Comparison:
    """Run each ``(reasoner, patrol)`` arm on the same ``seeds``.

    Parameters
    ----------
    experiment : int, str, Path or Scenario
    seeds : iterable of int
    arms : sequence of (reasoner, patrol)
        The first one is the baseline of the paired differences.
    workers : int or None, default 1
    progress : callable, optional
        ``progress(done, total)`` over all arms' runs.
    **overrides
        Scenario settings, as for :func:`~ctxmem.sim.runner.run_experiment`.

    Raises
    ------
    ValidationError
        No arm, a malformed arm, or an unknown reasoner or policy (before anything runs).
    """
    arms = list(arms)
    if not arms:
        raise ValidationError(must("arms", "compare", "a non-empty sequence", arms))
    for arm in arms:
        if not (isinstance(arm, tuple) and len(arm) == 2 and all(isinstance(a, str) for a in arm)):
            raise ValidationError(must("arms", "compare", "(reasoner, patrol) pairs", arm))
    base = resolve_scenario(experiment)
    scenarios = [apply_overrides(base, reasoner=r, patrol=p, **overrides) for r, p in arms]
    seed_list = tuple(seeds)
    total = len(seed_list) * len(arms)
    out: list[Arm] = []
    for i, ((reasoner, patrol), sc) in enumerate(zip(arms, scenarios, strict=True)):

        def step(done: int, _n: int, offset: int = i * len(seed_list)) -> None:
            if progress is not None:
                progress(offset + done, total)

        results = run_seeds(sc, seed_list, workers=workers, progress=step)
        out.append(Arm(reasoner, patrol, tuple(results), summarise(results)))
    return Comparison(base.name, seed_list, tuple(out))


def format_comparison(c: Comparison, color: bool = False) -> str:
    """The arms side by side (mean ± sd over seeds), then paired differences."""
    names = {
        "recall": "recall",
        "precision": "precision",
        "f1": "F1",
        "false_alarms_per_week": "false alarms/week",
    }
    head = ["arm", *names.values()]
    rows = [
        [
            a.label,
            *(f"{a.summary.total[f].mean:.2f} ± {a.summary.total[f].sd:.2f}" for f in FIGURES),
        ]
        for a in c.arms
    ]
    widths = [max(len(r[k]) for r in [head, *rows]) for k in range(len(head))]

    def line(cells: Sequence[str]) -> str:
        return " | ".join(cell.ljust(w) for cell, w in zip(cells, widths, strict=True)).rstrip()

    bold = ("\033[1m", "\033[0m") if color else ("", "")
    lines = [
        f"{bold[0]}{c.scenario}{bold[1]} · {len(c.seeds)} seeds "
        f"({min(c.seeds)}..{max(c.seeds)}) · same seeds, paired",
        "",
        line(head),
        "-+-".join("-" * w for w in widths),
        *(line(r) for r in rows),
    ]
    if len(c.arms) > 1:
        lines += [
            "",
            f"paired difference from {c.arms[0].label} (mean ± 95% CI; seeds better/same/worse):",
        ]
        for i, a in enumerate(c.arms[1:], start=1):
            parts = []
            for f in ("f1", "recall", "false_alarms_per_week"):
                d = c.difference(i, f)
                w, t, lo = c.wins(i, f)
                parts.append(f"{names[f]} {d.mean:+.3f} ± {_ci95(d):.3f} ({w}/{t}/{lo})")
            lines.append(f"  {a.label}: " + "; ".join(parts))
    return "\n".join(lines)
