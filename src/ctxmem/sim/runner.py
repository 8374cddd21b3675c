"""Run a scenario: one seed (:func:`run_experiment`), many (:func:`run_seeds`), and summaries.

A run is a pure function of the scenario, its settings and the seed: every
random stream (teaching noise, patrol noise, storage-look noise, the patrol
policy's draws, SUSTAIN's presentation order) is spawned from
``numpy.random.SeedSequence(seed)``. So ``ctxmem simulate --seed 7`` and the
matching cell of ``ctxmem sweep`` give the same run, on any machine, in any
worker.

The calendar
------------
Week ``w`` day ``d`` is handed to the reminder as the logical day
``(w - 1) * P + d``, with ``P`` the week's length rounded up to a multiple of
``stcm_days`` for a tumbling window, so that every week's windows start on its
day 1 as the paper's did. The headline figures are scored on the list the
robot hands over at the end of each week — the report after the week's last
day when the STCM is processed then (always, for the paper's 2-day STCM and
6-day week), else the week's latest report — against the truth after the
week's last day.

Examples
--------
>>> r = run_experiment(1, seed=0)
>>> [(w.week, w.truth_missing) for w in r.weeks][:1]
[(1, ('banana', 'cereal', 'milk'))]
>>> 0.0 <= r.totals.f1 <= 1.0
True
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ctxmem._parallel import map_tasks
from ctxmem._render import FIGURES, html_table, lines, text, text_table
from ctxmem._validation import describe
from ctxmem.encoding import Detection
from ctxmem.exceptions import ValidationError
from ctxmem.reasoning import REASONERS
from ctxmem.reasoning.patrol import PATROL_POLICIES, make_patrol
from ctxmem.runtime import GroceryReminder
from ctxmem.sim.metrics import Score, Spread, Totals, score, spread
from ctxmem.sim.noise import NoiseCounts, NoiseModel, Perceiver
from ctxmem.sim.robot import SimulatedRobot
from ctxmem.sim.scenario import NOISE_PRESETS, Perception, Scenario, resolve_scenario
from ctxmem.sim.world import World

__all__ = [
    "OVERRIDES",
    "ReportRecord",
    "RunResult",
    "Summary",
    "WeekRecord",
    "apply_overrides",
    "logical_day",
    "run_experiment",
    "run_scenario",
    "run_seeds",
    "summarise",
]

#: Settings a run may override, with what each replaces in the scenario.
OVERRIDES: tuple[str, ...] = (
    "stcm_days",
    "visits_per_day",
    "views_per_context",
    "weeks",
    "patrol",
    "reasoner",
    "window",
    "check_within",
    "noise",
    "perception",
)

#: Makes the perception of one stream: (rates, household labels, rng) -> Perceiver.
PerceiverFactory = Callable[[Perception, Sequence[str], np.random.Generator], Perceiver]


# -- records -------------------------------------------------------------------------------


def _scored(
    missing: tuple[str, ...],
    in_storage: tuple[str, ...],
    truth_missing: tuple[str, ...],
    truth_in_storage: tuple[str, ...],
    score: Score,
) -> dict[str, Any]:
    """The JSON fields a report and a week share: the lists, the truth and the score."""
    return {
        "missing": list(missing),
        "in_storage": list(in_storage),
        "truth_missing": list(truth_missing),
        "truth_in_storage": list(truth_in_storage),
        **_lists(score),
    }


def _lists(score: Score) -> dict[str, list[str]]:
    """The items of ``score``: true and false positives, false negatives."""
    return {"tp": list(score.tp), "fp": list(score.fp), "fn": list(score.fn)}


@dataclass(frozen=True, slots=True)
class ReportRecord:
    """One report of the robot, with the truth at that moment and its score.

    Attributes
    ----------
    week, day : int
        1-based week and day of the week the report closed.
    logical_day : int
        The day index the reminder was given.
    missing, in_storage : tuple of str
        The robot's report: to buy, and gone with a spare in storage.
    truth_missing, truth_in_storage : tuple of str
        The truth (see :class:`~ctxmem.sim.world.Truth`).
    score : Score
        ``missing`` against ``truth_missing``.
    storage_score : Score
        ``in_storage`` against ``truth_in_storage``.
    visits : tuple of str
        The contexts visited in the days this report covers.
    items : tuple of dict
        The reasoner's full records (:meth:`~ctxmem.predict.MissingItem.to_dict`):
        strength or probability, and the explanation of each reported item.
    p_gone : tuple of (str, float)
        P(gone from the patrolled contexts) of every tracked item when the report
        closed, sorted by name, from a reasoner with ``missing_probabilities()``
        (the probabilistic one); empty for a reasoner without (the product one).
        :mod:`ctxmem.sim.calibration` scores these against the truth.
    """

    week: int
    day: int
    logical_day: int
    missing: tuple[str, ...]
    in_storage: tuple[str, ...]
    truth_missing: tuple[str, ...]
    truth_in_storage: tuple[str, ...]
    score: Score
    storage_score: Score
    visits: tuple[str, ...]
    items: tuple[dict[str, Any], ...] = ()
    p_gone: tuple[tuple[str, float], ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """JSON form (``p_gone`` as a mapping of item to probability)."""
        return {
            "week": self.week,
            "day": self.day,
            "logical_day": self.logical_day,
            **_scored(
                self.missing, self.in_storage, self.truth_missing, self.truth_in_storage, self.score
            ),
            "visits": list(self.visits),
            "items": list(self.items),
            "p_gone": dict(self.p_gone),
        }


@dataclass(frozen=True, slots=True)
class WeekRecord:
    """The list handed over at the end of a week, scored against the truth after its last day.

    Attributes
    ----------
    week : int
    day : int or None
        The day of the week of the report the list came from (``None``: no
        report that week, the list is empty).
    missing, in_storage, truth_missing, truth_in_storage : tuple of str
    score, storage_score : Score
    user_list : tuple of str or None
        The list the user uploaded that week, if any.
    suggestions : tuple of str or None
        The robot's items the user's list lacks.
    """

    week: int
    day: int | None
    missing: tuple[str, ...]
    in_storage: tuple[str, ...]
    truth_missing: tuple[str, ...]
    truth_in_storage: tuple[str, ...]
    score: Score
    storage_score: Score
    user_list: tuple[str, ...] | None = None
    suggestions: tuple[str, ...] | None = None

    @property
    def totals(self) -> Totals:
        """This week's figures."""
        return Totals.of([self.score])

    def to_dict(self) -> dict[str, Any]:
        """JSON form."""
        return {
            "week": self.week,
            "day": self.day,
            **_scored(
                self.missing, self.in_storage, self.truth_missing, self.truth_in_storage, self.score
            ),
            "storage": _lists(self.storage_score),
            "figures": self.totals.to_dict(),
            "user_list": None if self.user_list is None else list(self.user_list),
            "suggestions": None if self.suggestions is None else list(self.suggestions),
        }


@dataclass(frozen=True)
class RunResult:
    """Everything one seeded run produced.

    Attributes
    ----------
    scenario : Scenario
        The scenario as run (overrides applied).
    seed : int
    reports : tuple of ReportRecord
        Every report, in order.
    weeks : tuple of WeekRecord
        The end-of-week lists.
    totals : Totals
        Summed over the weeks (the headline figures).
    noise : dict of str to NoiseCounts
        What the noise model produced: ``teaching``, ``patrol`` (the paper's
        155 / 68 / 35 are patrol figures) and ``storage`` (looks at report time).
    visits : tuple of (int, int, str)
        Every patrol visit: (week, day, context).
    """

    scenario: Scenario
    seed: int
    reports: tuple[ReportRecord, ...]
    weeks: tuple[WeekRecord, ...]
    totals: Totals
    noise: Mapping[str, NoiseCounts] = field(default_factory=dict)
    visits: tuple[tuple[int, int, str], ...] = ()

    def settings(self) -> dict[str, Any]:
        """The settings of the run (what overrides may change)."""
        s = self.scenario
        return {
            "stcm_days": s.stcm_days,
            "visits_per_day": s.visits_per_day,
            "views_per_context": s.views_per_context,
            "weeks": s.weeks,
            "days_per_week": s.days_per_week,
            "patrol": s.patrol,
            "reasoner": s.reasoner,
            "window": s.window,
            "check_within": s.check_within,
            "perception": s.perception.to_dict(),
        }

    def to_dict(self) -> dict[str, Any]:
        """One JSON document: ``reports``, ``weeks``, ``totals``, ``noise``, settings."""
        return {
            "scenario": self.scenario.name,
            "seed": self.seed,
            "settings": self.settings(),
            "reports": [r.to_dict() for r in self.reports],
            "weeks": [w.to_dict() for w in self.weeks],
            "totals": self.totals.to_dict(),
            "noise": {k: v.to_dict() for k, v in self.noise.items()},
        }

    def __repr__(self) -> str:
        """The headline figures and each week's list, at most 100 columns wide."""
        return run_text(self)

    def _repr_html_(self) -> str:
        """An HTML table of the weeks for Jupyter (every name escaped)."""
        return run_html(self)


# -- how a run shows itself ------------------------------------------------------------------


def _run_title(result: RunResult) -> str:
    s = result.scenario
    return f"RunResult · {s.name} · seed {result.seed} · {s.reasoner} reasoner, {s.patrol} patrol"


def figures_line(totals: Totals) -> str:
    """The headline figures of ``totals`` on one line (recall, precision, F1, alarms)."""
    return " · ".join(f"{name} {getattr(totals, key):.2f}" for key, name in FIGURES)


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
    """A run's headline figures and its weekly lists, in at most 100 columns.

    The truth column of the HTML table is left out: it is the list less its false alarms,
    plus the items missed.
    """
    head, rows = _week_rows(result)
    head, rows = head[:3] + head[4:], [r[:3] + r[4:] for r in rows]
    return lines(_run_title(result), figures_line(result.totals)) + "\n" + text_table(head, rows)


def run_html(result: RunResult) -> str:
    """A run's weekly lists as an HTML table, its headline figures in the caption."""
    head, rows = _week_rows(result)
    caption = f"{_run_title(result)} · {figures_line(result.totals)}"
    return html_table(head, rows, caption=caption)


# -- settings ------------------------------------------------------------------------------


def apply_overrides(scenario: Scenario, **overrides: Any) -> Scenario:
    """``scenario`` with the given settings replaced (``None`` values are ignored).

    ``noise`` names a preset of :data:`~ctxmem.sim.scenario.NOISE_PRESETS`;
    ``perception`` is a :class:`~ctxmem.sim.scenario.Perception` or a mapping
    of its fields. Names of patrol policies and reasoners are checked against
    their registries, so a run never starts with a setting it cannot honour.

    Raises
    ------
    ValidationError
        An unknown override, preset, policy or reasoner (ScenarioError for an
        invalid value of a scenario field).
    """
    changes: dict[str, Any] = {}
    for key, value in overrides.items():
        if key not in OVERRIDES:
            raise ValidationError(
                f"The {key!r} parameter of run_experiment is not a setting; "
                f"use one of {', '.join(OVERRIDES)}. Got {describe(value)} instead."
            )
        if value is None:
            continue
        if key == "noise":
            if value not in NOISE_PRESETS:
                raise ValidationError(
                    f"The 'noise' parameter of run_experiment must be one of "
                    f"{', '.join(map(repr, NOISE_PRESETS))}. Got {describe(value)} instead."
                )
            changes["perception"] = NOISE_PRESETS[value]
        elif key == "perception":
            if isinstance(value, Perception):
                changes["perception"] = value
            elif isinstance(value, Mapping) and set(value) <= {
                "miss",
                "confuse",
                "spurious_per_visit",
            }:
                changes["perception"] = Perception(**value)
            else:
                raise ValidationError(
                    "The 'perception' parameter of run_experiment must be a Perception or a "
                    "mapping of 'miss', 'confuse', 'spurious_per_visit'. "
                    f"Got {describe(value)} instead."
                )
        else:
            changes[key] = value
    out = scenario.replace(**changes) if changes else scenario
    check_runnable(out)
    return out


def check_runnable(scenario: Scenario) -> None:
    """Raise if the scenario names a patrol policy or reasoner nobody registered."""
    if scenario.patrol not in PATROL_POLICIES:
        raise ValidationError(
            f"The 'patrol' setting of scenario {scenario.name!r} must be one of "
            f"{', '.join(map(repr, sorted(PATROL_POLICIES)))}. Got {scenario.patrol!r} instead."
        )
    if scenario.reasoner not in REASONERS:
        raise ValidationError(
            f"The 'reasoner' setting of scenario {scenario.name!r} must be one of "
            f"{', '.join(map(repr, sorted(REASONERS)))}. Got {scenario.reasoner!r} instead."
        )


def logical_day(scenario: Scenario, week: int, day: int) -> int:
    """The reminder's day index of ``day`` of ``week`` (see the module's notes)."""
    s = scenario.stcm_days
    period = scenario.days_per_week
    if scenario.window == "tumbling":
        period = math.ceil(period / s) * s
    return (week - 1) * period + day


# -- running -------------------------------------------------------------------------------


def _streams(seed: int) -> tuple[list[np.random.Generator], int]:
    ss = np.random.SeedSequence(seed)
    teach, patrol_noise, storage_noise, patrol, sustain = ss.spawn(5)
    gens = [np.random.default_rng(x) for x in (teach, patrol_noise, storage_noise, patrol)]
    return gens, int(sustain.generate_state(1)[0])


def _check_seed(seed: Any) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or int(seed) < 0:
        raise ValidationError(
            f"The 'seed' parameter of run_experiment must be an integer >= 0. "
            f"Got {describe(seed)} instead."
        )
    return int(seed)


def _p_gone(reasoner: object) -> tuple[tuple[str, float], ...]:
    """Every tracked item's P(gone), sorted by name; ``()`` for a reasoner without them.

    Only read: ``missing_probabilities`` changes no state and draws nothing, so a run
    with these recorded is the run without them.
    """
    probabilities = getattr(reasoner, "missing_probabilities", None)
    if not callable(probabilities):
        return ()
    return tuple(sorted((str(k), float(v)) for k, v in probabilities().items()))


def run_scenario(
    scenario: Scenario,
    seed: int,
    *,
    perceiver: PerceiverFactory = NoiseModel,
    reminder: GroceryReminder | None = None,
) -> RunResult:
    """Run ``scenario`` once with ``seed``.

    Parameters
    ----------
    scenario : Scenario
    seed : int
    perceiver : callable, default NoiseModel
        Makes each noise stream (tests inject scripted perception here).
    reminder : GroceryReminder, optional
        An untaught reminder to drive (default: one built from the scenario's settings).
    """
    seed = _check_seed(seed)
    check_runnable(scenario)
    (g_teach, g_patrol_noise, g_storage, g_patrol), sustain_seed = _streams(seed)
    labels = scenario.labels
    noise = {
        "teaching": perceiver(scenario.perception, labels, g_teach),
        "patrol": perceiver(scenario.perception, labels, g_patrol_noise),
        "storage": perceiver(scenario.perception, labels, g_storage),
    }
    world = World(scenario)

    def camera_of(p: Perceiver) -> Callable[[str], list[Detection]]:
        return lambda context: p.view(world.objects(context))

    if reminder is None:
        reminder = GroceryReminder(
            stcm_days=scenario.stcm_days,
            window=scenario.window,  # type: ignore[arg-type]  # checked by Scenario
            reasoner=scenario.reasoner,
            storage=scenario.storage_contexts,
            seed=sustain_seed,
            check_within=scenario.check_within,
        )
    robot = SimulatedRobot(
        reminder,
        camera_of(noise["patrol"]),
        make_patrol(scenario.patrol),
        g_patrol,
        storage_camera=camera_of(noise["storage"]),
    )
    robot.teach(
        scenario.all_contexts, scenario.views_per_context, camera=camera_of(noise["teaching"])
    )

    reports: list[ReportRecord] = []
    weeks: list[WeekRecord] = []
    visits: list[tuple[int, int, str]] = []
    for week in range(1, scenario.weeks + 1):
        world.start_week()
        latest: ReportRecord | None = None
        since: list[str] = []
        for day in range(1, scenario.days_per_week + 1):
            world.start_day(week, day)
            lday = logical_day(scenario, week, day)
            seen = robot.patrol_day(lday, scenario.visits_per_day)
            visits.extend((week, day, c) for c in seen)
            since.extend(seen)
            report = robot.end_day(lday)
            if report is not None:
                truth = world.truth()  # read only now, to score what the robot decided
                latest = ReportRecord(
                    week=week,
                    day=day,
                    logical_day=lday,
                    missing=tuple(sorted(report.missing)),
                    in_storage=tuple(sorted(report.in_storage)),
                    truth_missing=truth.missing,
                    truth_in_storage=truth.in_storage,
                    score=score(report.missing, truth.missing),
                    storage_score=score(report.in_storage, truth.in_storage),
                    visits=tuple(since),
                    items=tuple(i.to_dict() for i in report.items),
                    p_gone=_p_gone(robot.reminder.reasoner),
                )
                reports.append(latest)
                since = []
        truth = world.truth()
        user = scenario.user_list
        user_items = user.items if user is not None and user.week == week else None
        suggestions = robot.hand_over(user_items)
        handed = (latest.missing, latest.in_storage) if latest is not None else ((), ())
        weeks.append(
            WeekRecord(
                week=week,
                day=None if latest is None else latest.day,
                missing=handed[0],
                in_storage=handed[1],
                truth_missing=truth.missing,
                truth_in_storage=truth.in_storage,
                score=score(handed[0], truth.missing),
                storage_score=score(handed[1], truth.in_storage),
                user_list=user_items,
                suggestions=suggestions,
            )
        )
        robot.after_shopping()
    return RunResult(
        scenario=scenario,
        seed=seed,
        reports=tuple(reports),
        weeks=tuple(weeks),
        totals=Totals.of([w.score for w in weeks]),
        noise={k: v.counts for k, v in noise.items()},
        visits=tuple(visits),
    )


def run_experiment(
    experiment: int | str | Path | Scenario, seed: int = 0, **overrides: Any
) -> RunResult:
    """Run one of the paper's experiments (1, 2, 3) or a scenario file once.

    Parameters
    ----------
    experiment : int, str, Path or Scenario
        1, 2, 3, a built-in name (``"paper-exp1"``), a JSON file or a Scenario.
    seed : int, default 0
    **overrides
        Settings replacing the scenario's: ``stcm_days``, ``visits_per_day``,
        ``views_per_context``, ``weeks``, ``patrol``, ``reasoner``, ``window``,
        ``noise`` (a preset name) or ``perception``. ``None`` keeps the
        scenario's value.

    Returns
    -------
    RunResult

    Raises
    ------
    ScenarioError, ValidationError
        Before anything runs.
    """
    scenario = apply_overrides(resolve_scenario(experiment), **overrides)
    return run_scenario(scenario, seed)


def _run_one(scenario: Scenario, seed: int) -> RunResult:
    return run_scenario(scenario, seed)


def run_seeds(
    experiment: int | str | Path | Scenario,
    seeds: Iterable[int],
    *,
    workers: int | None = 1,
    dask: str | Any | None = None,
    progress: Callable[[int, int], None] | None = None,
    **overrides: Any,
) -> list[RunResult]:
    """Run ``experiment`` once per seed; results in the order of ``seeds``.

    Parameters
    ----------
    experiment : int, str, Path or Scenario
    seeds : iterable of int
    workers : int or None, default 1
        Worker processes (``None``: all cores; 1 runs in this process).
    dask : str or distributed.Client, optional
        Run on a Dask cluster instead (scheduler address or client).
    progress : callable, optional
        ``progress(done, total)`` after each finished run.
    **overrides
        As for :func:`run_experiment`.
    """
    scenario = apply_overrides(resolve_scenario(experiment), **overrides)
    seeds = [_check_seed(s) for s in seeds]
    return map_tasks(
        _run_one, [(scenario, s) for s in seeds], workers=workers, dask=dask, progress=progress
    )


# -- many seeds ----------------------------------------------------------------------------

_FIGURES: tuple[str, ...] = ("recall", "precision", "f1", "false_alarms_per_week")


@dataclass(frozen=True)
class Summary:
    """Mean and spread over seeds of the headline figures, per week and in total.

    Attributes
    ----------
    scenario : str
    seeds : tuple of int
    settings : dict
    weeks : tuple of dict
        Per week: figure name -> :class:`~ctxmem.sim.metrics.Spread` (the
        week's ``false_alarms_per_week`` is its false alarms).
    total : dict
        Figure name -> Spread of the per-seed totals over all weeks.
    noise : dict
        Mean patrol noise counts per run (``objects``, ``missed``, …).
    """

    scenario: str
    seeds: tuple[int, ...]
    settings: Mapping[str, Any]
    weeks: tuple[Mapping[str, Spread], ...]
    total: Mapping[str, Spread]
    noise: Mapping[str, float]

    def to_dict(self) -> dict[str, Any]:
        """JSON form."""
        return {
            "scenario": self.scenario,
            "seeds": list(self.seeds),
            "settings": dict(self.settings),
            "weeks": [
                {"week": i + 1, **{k: v.to_dict() for k, v in w.items()}}
                for i, w in enumerate(self.weeks)
            ],
            "total": {k: v.to_dict() for k, v in self.total.items()},
            "noise": dict(self.noise),
        }


def _figures(t: Totals) -> dict[str, float]:
    return {k: float(getattr(t, k)) for k in _FIGURES}


def summarise(results: Sequence[RunResult]) -> Summary:
    """Mean and spread of recall, precision, F1 and false alarms per week over ``results``.

    Raises
    ------
    ValidationError
        ``results`` is empty or mixes scenarios.
    """
    if not results:
        raise ValidationError("The 'results' parameter of summarise must not be empty. Got [].")
    first = results[0]
    names = {r.scenario.name for r in results}
    if len(names) > 1:
        raise ValidationError(
            "The 'results' parameter of summarise must come from one scenario. "
            f"Got {sorted(names)}."
        )
    n_weeks = len(first.weeks)
    weeks = []
    for i in range(n_weeks):
        per = [_figures(r.weeks[i].totals) for r in results if len(r.weeks) > i]
        weeks.append({k: spread([p[k] for p in per]) for k in _FIGURES})
    per_total = [_figures(r.totals) for r in results]
    total = {k: spread([p[k] for p in per_total]) for k in _FIGURES}
    keys = ("views", "objects", "missed", "confused", "errors", "spurious")
    noise = {
        k: float(np.mean([r.noise["patrol"].to_dict()[k] for r in results if "patrol" in r.noise]))
        for k in keys
    }
    return Summary(
        scenario=first.scenario.name,
        seeds=tuple(r.seed for r in results),
        settings=first.settings(),
        weeks=tuple(weeks),
        total=total,
        noise=noise,
    )
