"""The mutation score of the model and reasoning layers, from mutmut's results.

Run from the repository root after ``mutmut run`` (see ``[tool.mutmut]`` in
``pyproject.toml``)::

    python benchmarks/mutation_score.py                  # per module and per layer
    python benchmarks/mutation_score.py --survivors      # and the diff of every survivor
    python benchmarks/mutation_score.py --module ctxmem.stcm --survivors

A mutant is *detected* when mutmut reports it killed, timed out, crashed the interpreter
or caught by the type checker; it *survived* when the tests ran and passed, and "no tests"
(no test reaches its function) counts as survived. Mutants mutmut has not run yet are shown
and left out of every score.

The score is printed twice: over every mutant, and over the mutants that can change what
the code does. Two kinds are left out of the second, each counted by its reason:

``message``
    The mutant changes only the text of an error message. It is found mechanically: the
    one difference between the function and its mutant is a string literal (changed, or
    replaced by ``None``), and that literal lies inside a ``raise`` statement, or is an
    argument of a call that only formats it into the message of an error it may raise
    (:data:`MESSAGE_ARGUMENTS` lists those functions and the argument positions), or is
    assigned to a local ``owner`` or ``caller`` (every use of which names the caller in
    such a message). The exception's type and every state are those of the original.
``equivalent``
    Mutants that cannot change behaviour, listed one by one in :data:`EQUIVALENT` with the
    reason. An entry whose mutant is no longer generated, or no longer the change it names
    (the source moved), is reported as stale and not applied.
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import libcst as cst

#: Functions whose arguments at these positions (or of these keywords) are only formatted
#: into the message of the error the function may raise.
MESSAGE_ARGUMENTS: dict[str, tuple[set[int], set[str]]] = {
    # ctxmem._validation: the message itself, and the parameter and owner it names
    "must": ({0, 1, 2, 3}, {"name", "owner", "constraint", "value"}),
    "describe": ({0}, {"value"}),
    "check_int": ({1, 2}, {"name", "owner"}),
    "check_number": ({1, 2}, {"name", "owner"}),
    "check_in": ({1, 2}, {"name", "owner"}),
    "check_probability": ({1, 2}, {"name", "owner"}),
    "check_bool": ({1, 2}, {"name", "owner"}),
    "as_float_array": ({1, 2}, {"name", "owner"}),
    # ctxmem.ltcm: the caller a NotFittedError / UnknownContextError names
    "check_learned": ({0}, {"caller"}),
    "_require_context": ({1}, {"caller"}),
    # ctxmem.reasoning.probabilistic: the caller a NotFittedError names
    "_require_bound": ({0}, {"caller"}),
    # ctxmem.encoding: the parameter and owner of the detections' errors
    "_check_label": ({1, 2}, {"name", "owner"}),
    "_checked": ({2, 3}, {"name", "owner"}),
    "_encode": ({3, 4}, {"name", "owner"}),
    # ctxmem.predict and ctxmem.reasoning.decision: the owner of the arguments' errors
    "_check_model": ({2}, {"owner"}),
    "_check_p": ({1}, {"owner"}),
    "_check_past": ({2}, {"owner"}),
}

#: Locals that only ever go into error messages: the caller, the options listed.
MESSAGE_LOCALS = frozenset({"owner", "caller", "shown"})

#: Mutants that cannot change behaviour: name -> (the change, as it reads in the mutant's
#: source, and why it changes nothing).
EQUIVALENT: dict[str, tuple[str, str]] = {
    # ctxmem.reasoning.patrol: state that the first call of a policy sets before reading it
    "ctxmem.reasoning.patrol.xǁActivePatrolǁ__init____mutmut_31": (
        '""',
        "_generation '' instead of None: the first call resets the waits to the day, as"
        " setdefault has just set them",
    ),
    "ctxmem.reasoning.patrol.xǁActivePatrolǁ__init____mutmut_32": (
        '""',
        "_shadow_generation '' instead of None: differs from any generation, as None does",
    ),
    "ctxmem.reasoning.patrol.xǁScheduledPatrolǁ__init____mutmut_42": (
        '""',
        "_day '' instead of None: differs from any day, so the first call restarts the tour",
    ),
    "ctxmem.reasoning.patrol.xǁScheduledPatrolǁ__init____mutmut_43": (
        "None",
        "_index None instead of 0: the first call sets it to 0 before reading it",
    ),
    "ctxmem.reasoning.patrol.xǁScheduledPatrolǁ__init____mutmut_44": (
        "1",
        "_index 1 instead of 0: the first call sets it to 0 before reading it",
    ),
    # ctxmem.reasoning.decision
    "ctxmem.reasoning.decision.x__by_size__mutmut_1": (
        "1.0",
        "a default of the private _by_size: both callers pass past_tp",
    ),
    "ctxmem.reasoning.decision.x__by_size__mutmut_2": (
        "1.0",
        "a default of the private _by_size: both callers pass past_total",
    ),
    "ctxmem.reasoning.decision.x__by_size__mutmut_12": (
        '"STABLE"',
        "numpy reads the sort kind case-insensitively",
    ),
    "ctxmem.reasoning.decision.x__expected_f1__mutmut_1": (
        "1.0",
        "a default of the private _expected_f1: every caller passes past_tp",
    ),
    "ctxmem.reasoning.decision.x__expected_f1__mutmut_2": (
        "1.0",
        "a default of the private _expected_f1: every caller passes past_total",
    ),
    "ctxmem.reasoning.decision.x__expected_f1__mutmut_9": (
        "None",
        "counts 0..k as int64 are exact and become float64 in the sums that follow",
    ),
    "ctxmem.reasoning.decision.x__expected_f1__mutmut_11": (
        "np.arange(k + 1, )",
        "counts 0..k as int64 are exact and become float64 in the sums that follow",
    ),
    "ctxmem.reasoning.decision.x__expected_f1__mutmut_16": (
        "None",
        "counts 0..n as int64 are exact and become float64 in the sums that follow",
    ),
    "ctxmem.reasoning.decision.x__expected_f1__mutmut_18": (
        "np.arange(outside.shape[0], )",
        "counts 0..n as int64 are exact and become float64 in the sums that follow",
    ),
    "ctxmem.reasoning.decision.x__expected_f1__mutmut_40": (
        "np.broadcast_shapes(den.shape)",
        "den's shape (k + 1, m) is already the broadcast of num's (k + 1, 1) with it",
    ),
    "ctxmem.reasoning.decision.x__poisson_binomial_prefixes__mutmut_12": (
        "nxt[:-1] = prev * (1.0 - pi)",
        "nxt is all zeros there: adding to it is assigning",
    ),
    "ctxmem.reasoning.decision.x_best_f1_set__mutmut_24": (
        ">",
        "differs only for a value exactly 1e-12 below the highest, the tie tolerance's own"
        " edge, which no probabilities are known to produce",
    ),
    "ctxmem.reasoning.decision.x_cost_set__mutmut_16": (
        "None",
        "low_inclusive=None is falsy, as False is: the same open bound",
    ),
    "ctxmem.reasoning.decision.x_cost_set__mutmut_31": (
        "None",
        "low_inclusive=None is falsy, as False is: the same open bound",
    ),
    # ctxmem.stcm and ctxmem.ltcm
    "ctxmem.stcm.xǁShortTermMemoryǁextend__mutmut_9": (
        "2",
        "the day before any held view: -2 as -1, below every Observation's day (>= 0)",
    ),
    "ctxmem.ltcm.xǁLongTermMemoryǁitems_of__mutmut_17": (
        "None",
        "low_inclusive=None is falsy, as False is: the same open bound",
    ),
    # ctxmem.predict
    "ctxmem.predict.x__log_mean_exp__mutmut_17": (
        "1.0",
        "the shift of an all -inf column is overwritten by the final np.where's -inf",
    ),
    "ctxmem.predict.x__log_mean_exp__mutmut_18": (
        "None",
        "np.errstate(divide=None) lets a warning through; the values are the same",
    ),
    "ctxmem.predict.x__log_z__mutmut_3": (
        "None",
        "np.errstate(invalid=None) lets a warning through; the values are the same",
    ),
    "ctxmem.predict.x_window_missing__mutmut_105": (
        "1.0",
        "the filler for a zero factor's log only reaches items with a zero factor, whose"
        " strength is set to 0",
    ),
    "ctxmem.predict.x_window_missing__mutmut_50": (
        "2",
        "the block size: the same sums, in blocks of another size",
    ),
    "ctxmem.predict.x_window_missing__mutmut_52": (
        "8000001",
        "the block size: the same sums, in blocks of another size",
    ),
    "ctxmem.predict.x_window_missing__mutmut_57": (
        "2",
        "the block size: the same sums, in blocks of another size",
    ),
    "ctxmem.predict.x_window_missing__mutmut_60": (
        "None",
        "zero factors counted in floats: only whether the count is 0 is read",
    ),
    "ctxmem.predict.x_window_missing__mutmut_62": (
        "np.zeros(c.shape[1], )",
        "zero factors counted in floats: only whether the count is 0 is read",
    ),
    "ctxmem.predict.x_window_missing__mutmut_92": (
        "-=",
        "zero factors counted down: only whether the count is 0 is read",
    ),
    # ctxmem.reasoning.belief
    "ctxmem.reasoning.belief.x__entropy__mutmut_4": (
        "None",
        "no upper clip of p: a probability is at most 1 already",
    ),
    "ctxmem.reasoning.belief.x__entropy__mutmut_9": (
        "2.0",
        "an upper clip of p at 2: a probability is at most 1 already",
    ),
    "ctxmem.reasoning.belief.x__entropy__mutmut_13": (
        "None",
        "no upper clip of 1 - p: it is at most 1 already",
    ),
    "ctxmem.reasoning.belief.x__entropy__mutmut_20": (
        "2.0",
        "an upper clip of 1 - p at 2: it is at most 1 already",
    ),
    "ctxmem.reasoning.belief.x__factor__mutmut_9": (
        "None",
        "np.errstate(invalid=None) lets a warning through; the values are the same",
    ),
    "ctxmem.reasoning.belief.x__visit_gains__mutmut_31": (
        "np.broadcast_shapes(here.shape, q.shape)",
        "here has the broadcast shape at every call: (n, C) per block, (E,) per pair",
    ),
    "ctxmem.reasoning.belief.x__visit_gains__mutmut_32": (
        "np.broadcast_shapes(here.shape, present.shape, )",
        "here has the broadcast shape at every call: (n, C) per block, (E,) per pair",
    ),
    "ctxmem.reasoning.belief.x__visit_gains__mutmut_41": (
        "2",
        "range(visits + 2): one count more than visits, of chance comb(visits, visits + 1) = 0",
    ),
    "ctxmem.reasoning.belief.x__visit_gains__mutmut_110": (
        "2.0",
        "the divisor where P(k) = 0, where P(gone, k) <= P(k) is 0 too: 0 either way",
    ),
    "ctxmem.reasoning.belief.x_day_transition__mutmut_19": (
        "None",
        "log-sum-exp of a 1-D array over axis None is over its one axis",
    ),
    # ctxmem.reasoning.probabilistic
    "ctxmem.reasoning.probabilistic.xǁProbabilisticReasonerǁ_visit_values_all__mutmut_13": (
        "np.count_nonzero(differs) == np.count_nonzero(None)",
        "no rate differs: both paths value no pair of its own",
    ),
    "ctxmem.reasoning.probabilistic.xǁProbabilisticReasonerǁ_visit_values_all__mutmut_17": (
        ">=",
        "the path without a common rate, one pair more often: the same values",
    ),
    "ctxmem.reasoning.probabilistic.xǁProbabilisticReasonerǁ_visit_values_all__mutmut_18": (
        "/",
        "the path without a common rate, a little more often: the same values",
    ),
    "ctxmem.reasoning.probabilistic.xǁProbabilisticReasonerǁ_visit_values_all__mutmut_19": (
        "5",
        "the path without a common rate, a little more often: the same values",
    ),
    "ctxmem.reasoning.probabilistic.xǁProbabilisticReasonerǁ_visit_values_all__mutmut_32": (
        "2",
        "the block size: the same sums, in blocks of another size",
    ),
    "ctxmem.reasoning.probabilistic.xǁProbabilisticReasonerǁ_visit_values_all__mutmut_34": (
        "131073",
        "the block size: the same sums, in blocks of another size",
    ),
    "ctxmem.reasoning.probabilistic.xǁProbabilisticReasonerǁ_visit_values_all__mutmut_39": (
        "2",
        "the block size: the same sums, in blocks of another size",
    ),
    "ctxmem.reasoning.probabilistic.xǁProbabilisticReasonerǁ_visit_values_all__mutmut_63": (
        "None",
        "decision=None: the general branch of _visit_gains, whose P(k) loss(P(gone | k))"
        " is the decision branch's min((1 - t) P(gone, k), t P(present, k))",
    ),
    "ctxmem.reasoning.probabilistic.xǁProbabilisticReasonerǁ_visit_values_all__mutmut_88": (
        "None",
        "decision=None: the general branch of _visit_gains, the same risk (see mutmut_63)",
    ),
    "ctxmem.reasoning.probabilistic.xǁProbabilisticReasonerǁ_visit_values_all__mutmut_100": (
        "None",
        "decision=None: the general branch of _visit_gains, the same risk (see mutmut_63)",
    ),
    "ctxmem.reasoning.probabilistic.xǁProbabilisticReasonerǁvisit_values__mutmut_26": (
        "None",
        "decision=None: the general branch of _visit_gains, the same risk (see mutmut_63)",
    ),
    "ctxmem.reasoning.probabilistic.xǁProbabilisticReasonerǁbest_visit__mutmut_26": (
        "None",
        "decision=None: the general branch of _visit_gains, the same risk (see mutmut_63)",
    ),
    "ctxmem.reasoning.probabilistic.xǁProbabilisticReasonerǁbest_visit__mutmut_47": (
        "np.finfo(None)",
        "np.finfo(None) is float64's (numpy >= 1.25 warns that it will refuse it)",
    ),
    "ctxmem.reasoning.probabilistic.xǁProbabilisticReasonerǁspares__mutmut_13": (
        "None",
        "np.errstate(divide=None) lets a warning through; the values are the same",
    ),
    "ctxmem.reasoning.probabilistic.xǁProbabilisticReasonerǁspares__mutmut_41": (
        "None",
        "a view as its own dtype: only whether an entry is > 0 is read",
    ),
    "ctxmem.reasoning.probabilistic.xǁProbabilisticReasonerǁspares__mutmut_43": (
        "np.asarray(views[ctx], )",
        "a view as its own dtype: only whether an entry is > 0 is read",
    ),
    "ctxmem.reasoning.probabilistic.xǁProbabilisticReasonerǁspares__mutmut_46": (
        "None",
        "detections held as 0.0 and 1.0: np.where reads them as False and True",
    ),
    "ctxmem.reasoning.probabilistic.xǁProbabilisticReasonerǁspares__mutmut_48": (
        "np.zeros(n, )",
        "detections held as 0.0 and 1.0: np.where reads them as False and True",
    ),
    "ctxmem.reasoning.probabilistic.xǁProbabilisticReasonerǁ_count_moves__mutmut_7": (
        "None",
        "np.errstate(divide=None) lets a warning through; the values are the same",
    ),
    "ctxmem.reasoning.probabilistic.xǁProbabilisticReasonerǁ_count_moves__mutmut_8": (
        "None",
        "np.errstate(invalid=None) lets a warning through; the values are the same",
    ),
    "ctxmem.reasoning.probabilistic.xǁProbabilisticReasonerǁ_count_moves__mutmut_9": (
        'np.errstate(invalid="ignore")',
        "np.errstate without divide lets a warning through; the values are the same",
    ),
    "ctxmem.reasoning.probabilistic.xǁProbabilisticReasonerǁ_count_moves__mutmut_10": (
        'np.errstate(divide="ignore", )',
        "np.errstate without invalid lets a warning through; the values are the same",
    ),
    "ctxmem.reasoning.probabilistic.xǁProbabilisticReasonerǁ_count_moves__mutmut_18": (
        "None",
        "the filler where a predicted location is 0, which it never is (the location floor)",
    ),
    "ctxmem.reasoning.probabilistic.xǁProbabilisticReasonerǁ_count_moves__mutmut_22": (
        ">=",
        "the filler where a predicted location is 0, which it never is (the location floor)",
    ),
    "ctxmem.reasoning.probabilistic.xǁProbabilisticReasonerǁ_count_moves__mutmut_25": (
        "1.0",
        "the filler where a predicted location is 0, which it never is (the location floor)",
    ),
    "ctxmem.reasoning.probabilistic.xǁProbabilisticReasonerǁ_count_moves__mutmut_58": (
        "None",
        "no lower clip of the move rate: its estimate is never negative",
    ),
    "ctxmem.reasoning.probabilistic.xǁProbabilisticReasonerǁ_learn_run_out__mutmut_25": (
        "None",
        "no lower clip of the run-out rate: its estimate is never negative",
    ),
    "ctxmem.reasoning.probabilistic.xǁProbabilisticReasonerǁ_probabilities_on__mutmut_29": (
        "None",
        "with_logs=None is falsy, as False is",
    ),
    "ctxmem.reasoning.probabilistic.xǁProbabilisticReasonerǁ_probabilities_on__mutmut_35": (
        "with_logs",
        "with_logs left out (True): the last day's logs are computed too, and not read",
    ),
    "ctxmem.reasoning.probabilistic.xǁProbabilisticReasonerǁ_probabilities_on__mutmut_37": (
        "True",
        "with_logs=True: the last day's logs are computed too, and not read",
    ),
    "ctxmem.reasoning.probabilistic.xǁProbabilisticReasonerǁdecision_threshold__mutmut_20": (
        "None",
        "no upper clip at 0.99: tp <= both terms of the record's total, so tp / total <= 1/2",
    ),
    "ctxmem.reasoning.probabilistic.xǁProbabilisticReasonerǁdecision_threshold__mutmut_26": (
        "1.99",
        "an upper clip at 1.99: tp / total <= 1/2 already",
    ),
    "ctxmem.reasoning.probabilistic.xǁProbabilisticReasonerǁreport__mutmut_43": (
        "or True",
        "argmax over the contexts of no rows is an empty array too",
    ),
    "ctxmem.reasoning.probabilistic.xǁProbabilisticReasonerǁreport__mutmut_58": (
        "or True",
        "max over the contexts of no rows is an empty array too",
    ),
    "ctxmem.reasoning.probabilistic.xǁProbabilisticReasonerǁreport__mutmut_72": (
        "np.bincount(at, )",
        "every reported item is expected in its most likely context: a bin for every row",
    ),
    "ctxmem.reasoning.probabilistic.xǁProbabilisticReasonerǁreport__mutmut_74": (
        "None",
        "slicing from None is slicing from 0",
    ),
    "ctxmem.reasoning.probabilistic.xǁProbabilisticReasonerǁreport__mutmut_84": (
        "None",
        "zip of sequences of one length: strict or not",
    ),
    "ctxmem.reasoning.probabilistic.xǁProbabilisticReasonerǁreport__mutmut_93": (
        "zip(",
        "zip of sequences of one length: strict or not",
    ),
    "ctxmem.reasoning.probabilistic.xǁProbabilisticReasonerǁreport__mutmut_94": (
        "False",
        "zip of sequences of one length: strict or not",
    ),
    # ctxmem.reasoning.product
    "ctxmem.reasoning.product.xǁProductReasonerǁreport__mutmut_32": (
        "MissingReport(day, self.name, )",
        "the items a MissingReport defaults to are the () passed",
    ),
}

#: The layers, by module name prefix.
LAYERS: dict[str, tuple[str, ...]] = {
    "model": (
        "ctxmem.sustain",
        "ctxmem._sustain",
        "ctxmem._catlearn",
        "ctxmem.encoding",
        "ctxmem.stcm",
        "ctxmem.ltcm",
        "ctxmem.predict",
    ),
    "reasoning": ("ctxmem.reasoning.",),
}

# mutmut's exit codes, as mutmut.stats reads them
DETECTED = {1: "killed", 3: "killed", 36: "timeout", -24: "timeout", 24: "timeout"}
DETECTED |= {152: "timeout", 255: "timeout", -11: "segfault", -9: "segfault"}
DETECTED |= {37: "caught by type check"}
SURVIVED = {0: "survived", 5: "no tests", 33: "no tests"}


@dataclass
class Tally:
    """The mutants of one module or layer, by outcome."""

    statuses: Counter[str] = field(default_factory=Counter)
    excluded: Counter[str] = field(default_factory=Counter)  # reason -> detected or not
    excluded_survived: Counter[str] = field(default_factory=Counter)

    def add(self, other: Tally) -> None:
        self.statuses.update(other.statuses)
        self.excluded.update(other.excluded)
        self.excluded_survived.update(other.excluded_survived)

    @property
    def run(self) -> int:
        return sum(n for s, n in self.statuses.items() if s not in ("not checked", "other"))

    @property
    def detected(self) -> int:
        return sum(self.statuses[s] for s in set(DETECTED.values()))

    def score(self) -> float:
        return self.detected / self.run if self.run else float("nan")

    def counted_score(self) -> float:
        out = sum(self.excluded.values())
        detected = self.detected - (out - sum(self.excluded_survived.values()))
        total = self.run - out
        return detected / total if total else float("nan")


def _message_position(call: cst.Call, arg: cst.Arg) -> bool:
    func = call.func
    name = func.attr.value if isinstance(func, cst.Attribute) else getattr(func, "value", None)
    if name not in MESSAGE_ARGUMENTS:
        return False
    positions, keywords = MESSAGE_ARGUMENTS[name]
    if arg.keyword is not None:
        return arg.keyword.value in keywords
    return list(call.args).index(arg) in positions


def _is_string(node: cst.CSTNode) -> bool:
    return isinstance(node, (cst.SimpleString, cst.FormattedString, cst.ConcatenatedString))


def _is_none(node: cst.CSTNode) -> bool:
    return isinstance(node, cst.Name) and node.value == "None"


def _message_local(node: cst.CSTNode) -> bool:
    """Whether ``node`` assigns to locals that only name things in error messages."""
    targets = [t.target for t in node.targets] if isinstance(node, cst.Assign) else []
    return bool(targets) and all(
        isinstance(t, cst.Name) and t.value in MESSAGE_LOCALS for t in targets
    )


def _in_message(path: list[cst.CSTNode]) -> bool:
    """Whether the node under ``path`` only goes into an error message."""
    if any(isinstance(node, cst.Raise) or _message_local(node) for node in path):
        return True
    return any(
        isinstance(outer, cst.Call)
        and isinstance(inner, cst.Arg)
        and _message_position(outer, inner)
        for outer, inner in itertools.pairwise(path)
    )


def only_message(path: list[cst.CSTNode], old: cst.CSTNode, new: cst.CSTNode) -> bool:
    """Whether changing ``old`` (under ``path``, outermost first) to ``new`` changes only
    the text of an error message.

    It does when the change lies inside a ``raise`` statement, a message argument
    (:data:`MESSAGE_ARGUMENTS`) or the value of a message local (:data:`MESSAGE_LOCALS`),
    ``new`` is a string literal or ``None``, and ``old`` is a string literal or a value
    that is formatted whole: a message argument itself, an f-string's ``{value}``, or the
    whole value of a message local. (Not a part of an expression: ``None`` would make
    ``{2.0 * tp!r}`` raise a TypeError.)
    """
    if not (_is_string(new) or _is_none(new)) or not path or not _in_message(path):
        return False
    if _is_string(old):
        return True
    parent = path[-1]
    if isinstance(parent, cst.FormattedStringExpression):
        return True
    if _message_local(parent):
        return old is getattr(parent, "value", None)
    return (
        isinstance(parent, cst.Arg)
        and len(path) > 1
        and isinstance(path[-2], cst.Call)
        and _message_position(path[-2], parent)
    )


def first_difference(
    a: cst.CSTNode, b: cst.CSTNode, path: list[cst.CSTNode]
) -> tuple[list[cst.CSTNode], cst.CSTNode, cst.CSTNode]:
    """The innermost pair of nodes that differ between two trees alike but for one change,
    and the path of ``a``'s ancestors to it (outermost first, ``a``'s parent last)."""
    if type(a) is type(b):
        ca, cb = a.children, b.children
        if len(ca) == len(cb):
            diffs = [(x, y) for x, y in zip(ca, cb, strict=True) if not x.deep_equals(y)]
            if len(diffs) == 1:
                return first_difference(*diffs[0], [*path, a])
    return path, a, b


def read_mutant(name: str, source: Path) -> tuple[cst.FunctionDef, cst.FunctionDef]:
    from mutmut.mutation.diff_apply import (
        read_functions_from_index,
        read_mutant_function,
        read_mutants_module,
        read_original_function,
    )

    functions = read_functions_from_index(name, source)
    if functions is None:
        module = read_mutants_module(source)
        functions = (read_original_function(module, name), read_mutant_function(module, name))
    return functions


def mutant_code(name: str, source: Path) -> tuple[str, str]:
    """The changed node of ``name``: its code in the original and in the mutant."""
    orig, mutant = read_mutant(name, source)
    _, old, new = first_difference(orig, mutant, [])
    code = cst.Module([]).code_for_node
    return code(old).strip(), code(new).strip()


def classify(name: str, source: Path) -> str | None:
    """Why ``name`` is left out of the score (``"message"``, ``"equivalent"``), or None."""
    orig, mutant = read_mutant(name, source)
    path, old, new = first_difference(orig, mutant, [])
    if only_message(path, old, new):
        return "message"
    if name in EQUIVALENT:
        return "equivalent"
    return None


def mutants(root: Path) -> Iterator[tuple[str, str, Path, int | None, int]]:
    """(module, mutant name, source path, exit code, line) of every mutant mutmut generated."""
    base = root / "mutants"
    for meta in sorted(base.rglob("*.py.meta")):
        source = meta.relative_to(base).with_suffix("")
        module = ".".join(source.with_suffix("").parts)
        module = module.removeprefix("src.").removesuffix(".__init__")
        data = json.loads(meta.read_text(encoding="utf-8"))
        spans = data.get("source_span_by_key", {})
        for name, code in sorted(data["exit_code_by_key"].items()):
            yield module, name, source, code, spans.get(name, [0])[0]


def status_of(code: int | None) -> str:
    if code is None:
        return "not checked"
    return DETECTED.get(code) or SURVIVED.get(code) or "other"


def layer_of(module: str) -> str | None:
    for layer, prefixes in LAYERS.items():
        if any(module == p or module.startswith(p) for p in prefixes):
            return layer
    return None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--module", help="only modules starting with this name")
    parser.add_argument("--survivors", action="store_true", help="print each survivor's change")
    parser.add_argument("--excluded", action="store_true", help="print each excluded mutant")
    args = parser.parse_args(argv)
    root = Path.cwd()
    if not (root / "mutants").is_dir():
        print("no mutants/ folder here: run mutmut from the repository root first", file=sys.stderr)
        return 2
    sys.path.insert(0, str(root))

    by_module: dict[str, Tally] = {}
    seen: set[str] = set()
    survivors: list[tuple[str, str, str, str, str]] = []
    for module, name, source, code, line in mutants(root):
        if layer_of(module) is None or (args.module and not module.startswith(args.module)):
            continue
        seen.add(name)
        tally = by_module.setdefault(module, Tally())
        status = status_of(code)
        tally.statuses[status] += 1
        if status == "not checked":
            continue
        reason = classify(name, source)
        if reason == "equivalent":
            old, new = mutant_code(name, source)
            if EQUIVALENT[name][0] not in new:
                print(f"stale equivalent entry {name}: the mutant now reads {new!r}")
                reason = None
        if reason is not None:
            tally.excluded[reason] += 1
            if status in SURVIVED.values():
                tally.excluded_survived[reason] += 1
            if args.excluded:
                print(f"{reason:10} {status:9} {name}: {' -> '.join(mutant_code(name, source))}")
        elif status in SURVIVED.values():
            survivors.append((status, name, f"{source}:{line}", *mutant_code(name, source)))

    for name in sorted(set(EQUIVALENT) - seen):
        if not args.module or name.startswith(args.module):
            print(f"stale equivalent entry {name}: no such mutant")

    head = (
        f"{'module':34} {'mutants':>7} {'killed':>6} {'survived':>8} {'no tests':>8} "
        f"{'timeout':>7} {'message':>7} {'equiv':>5} {'not run':>7} {'score':>6} {'counted':>7}"
    )

    def row(label: str, t: Tally) -> str:
        s = t.statuses
        return (
            f"{label:34} {sum(s.values()):7} {s['killed']:6} {s['survived']:8} "
            f"{s['no tests']:8} {s['timeout']:7} {t.excluded['message']:7} "
            f"{t.excluded['equivalent']:5} {s['not checked']:7} {t.score():6.1%} "
            f"{t.counted_score():7.1%}"
        )

    print(head)
    layers: dict[str, Tally] = {}
    for module in sorted(by_module, key=lambda m: (layer_of(m), m)):
        print(row(module, by_module[module]))
        layers.setdefault(layer_of(module) or "", Tally()).add(by_module[module])
    print()
    for layer, tally in layers.items():
        print(row(f"layer: {layer}", tally))
    if args.survivors:
        print()
        for status, name, where, old, new in survivors:
            print(f"{status}: {name} ({where})\n    {old!r}\n -> {new!r}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
