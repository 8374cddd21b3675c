"""The simulated household and the paper's three experiments (see ``docs/simulator.md``).

>>> from ctxmem.sim import run_experiment, format_run
>>> result = run_experiment(3, seed=0)
>>> result.weeks[0].truth_missing, result.weeks[0].truth_in_storage
(('apple', 'milk'), ('cereal', 'stapler'))
>>> "Week 1" in format_run(result, color=False)
True
"""

from __future__ import annotations

from ctxmem.sim.calibration import (
    Calibration,
    CalibrationBin,
    calibration,
    calibration_of,
    calibration_pairs,
    plot_reliability,
    wilson_interval,
)
from ctxmem.sim.metrics import Score, Spread, Totals, score
from ctxmem.sim.noise import NoiseCounts, NoiseModel, Perceiver
from ctxmem.sim.report import ProgressBar, format_run, format_summary
from ctxmem.sim.robot import SimulatedRobot
from ctxmem.sim.runner import (
    ReportRecord,
    RunResult,
    Summary,
    WeekRecord,
    apply_overrides,
    run_experiment,
    run_scenario,
    run_seeds,
    summarise,
)
from ctxmem.sim.scenario import (
    EXAMPLE_SCENARIO,
    HOUSEHOLD_SCENARIOS,
    LIMITS,
    NOISE_PRESETS,
    Event,
    Perception,
    Scenario,
    UserList,
    builtin_scenario,
    estimate_work,
    load_scenario,
    resolve_scenario,
    scenario_from_dict,
    scenario_to_dict,
)
from ctxmem.sim.sweep import SweepCell, SweepResult, plot_sweep, sweep
from ctxmem.sim.world import Truth, World

__all__ = [
    "EXAMPLE_SCENARIO",
    "HOUSEHOLD_SCENARIOS",
    "LIMITS",
    "NOISE_PRESETS",
    "Calibration",
    "CalibrationBin",
    "Event",
    "NoiseCounts",
    "NoiseModel",
    "Perceiver",
    "Perception",
    "ProgressBar",
    "ReportRecord",
    "RunResult",
    "Scenario",
    "Score",
    "SimulatedRobot",
    "Spread",
    "Summary",
    "SweepCell",
    "SweepResult",
    "Totals",
    "Truth",
    "UserList",
    "WeekRecord",
    "World",
    "apply_overrides",
    "builtin_scenario",
    "calibration",
    "calibration_of",
    "calibration_pairs",
    "estimate_work",
    "format_run",
    "format_summary",
    "load_scenario",
    "plot_reliability",
    "plot_sweep",
    "resolve_scenario",
    "run_experiment",
    "run_scenario",
    "run_seeds",
    "scenario_from_dict",
    "scenario_to_dict",
    "score",
    "summarise",
    "sweep",
    "wilson_interval",
]
