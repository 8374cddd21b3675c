"""What a durable reminder's database says now: the documents of ``ctxmem status`` and
``ctxmem history`` (also what the GUI and the bridges read).

:func:`status_document` is the current list with the reason for each item and when it
was last seen; :func:`history_document` the recorded events, optionally only those about
one item (the views of the contexts where it is expected or seen, and the reports that
named it). Both are plain JSON values with a ``format`` field that names their version.
"""

from __future__ import annotations

import difflib
from collections.abc import Sequence
from typing import Any

from ctxmem.encoding import normalize_name
from ctxmem.exceptions import ValidationError
from ctxmem.runtime.log import Event
from ctxmem.runtime.reminder import GroceryReminder

__all__ = ["HISTORY_FORMAT", "STATUS_FORMAT", "history_document", "status_document"]

#: The ``format`` field of :func:`status_document` (``ctxmem status --json``).
STATUS_FORMAT = "ctxmem.status/1"
#: The ``format`` field of :func:`history_document` (``ctxmem history --json``).
HISTORY_FORMAT = "ctxmem.history/1"


def _seen_labels(event: Event, keys: set[str] | None = None) -> set[str]:
    """The normalised labels an ``observe`` or ``teach`` event detected."""
    found = {normalize_name(d["label"]) for d in event.payload.get("detections", [])}
    return found if keys is None else found & keys


def _last_seen(events: Sequence[Event], min_confidence: float) -> dict[str, dict[str, Any]]:
    """Per normalised label: the day and context of the last patrol view that detected it."""
    out: dict[str, dict[str, Any]] = {}
    for e in events:
        if e.kind == "observe":
            for d in e.payload.get("detections", []):
                if d["confidence"] >= min_confidence:
                    out[normalize_name(d["label"])] = {
                        "day": e.day,
                        "context": e.payload["context"],
                    }
    return out


def status_document(reminder: GroceryReminder) -> dict[str, Any]:
    """What ``ctxmem status --json`` prints (see the guide, "Commands")."""
    events = reminder.history()
    seen = _last_seen(events, float(reminder.params.get("min_confidence", 0.0)))
    report = reminder.report
    items = []
    for i in () if report is None else report.items:
        why = dict(i.explanation)
        last = seen.get(normalize_name(i.name))  # now, not as of the report (the explanation's)
        items.append(
            {
                "name": i.name,
                "to_do": "check" if i.unchecked else ("fetch" if i.in_storage else "buy"),
                "probability": i.probability,
                "strength": i.strength,
                "last_seen": last,
                "expected_in": list(why.get("expected_in", [])),
                "in_storage": i.in_storage,
                "spare_in": why.get("spare_in"),
                "last_checked": i.last_checked,
                "explanation": why,
            }
        )
    return {
        "format": STATUS_FORMAT,
        "database": reminder.path,
        "events": reminder.last_seq,
        "reasoner": reminder.params.get("reasoner"),
        "learned": reminder.ltcm.is_learned(),
        "contexts": {
            "patrolled": list(reminder.patrolled_contexts),
            "storage": list(reminder.storage_contexts),
        },
        "last_closed_day": reminder.last_closed_day,
        "last_day": max((e.day for e in events if e.day is not None), default=None),
        "report_day": None if report is None else report.day,
        "missing": [] if report is None else list(report.missing),
        "to_buy": [] if report is None else list(report.missing),  # its old name: goes in 0.3
        "in_storage": [] if report is None else list(report.in_storage),
        "unchecked": [] if report is None else list(report.unchecked),
        "items": items,
    }


def _item_key(reminder: GroceryReminder, item: str) -> tuple[str, str]:
    """The normalised key and the taught spelling of ``item``, or :class:`ValidationError`."""
    key = normalize_name(item)
    if not key:
        raise ValidationError(f"The '--item' option must be an item name. Got {item!r} instead.")
    labels = {normalize_name(label): label for label in reminder.vocabulary.labels}
    if key not in labels:
        close = difflib.get_close_matches(key, list(labels), n=3, cutoff=0.6)
        hint = (
            f"; did you mean {', '.join(repr(labels[c]) for c in close)}?"
            if close
            else f" (it knows {len(labels)})"
        )
        raise ValidationError(
            f"The '--item' option must be an item the household was taught. Got {item!r}, "
            f"which it does not know, instead{hint}"
        )
    return key, labels[key]


def _expected_contexts(reminder: GroceryReminder, events: Sequence[Event], key: str) -> set[str]:
    """The patrolled contexts where the item is expected: the learned model's, else the
    contexts taught with it."""
    if reminder.ltcm.is_learned():
        return {
            c
            for c in reminder.patrolled_contexts
            if key in {normalize_name(n) for n in reminder.ltcm.items_of(c)}
        }
    return {
        e.payload["context"]
        for e in events
        if e.kind == "teach"
        and _seen_labels(e, {key})
        and e.payload["context"] not in reminder.storage_contexts
    }


def _report_names(event: Event) -> set[str]:
    report = event.payload.get("report") or {}
    return {normalize_name(i["name"]) for i in report.get("items", [])}


def _event_entry(event: Event, key: str | None) -> dict[str, Any]:
    entry: dict[str, Any] = {
        "seq": event.seq,
        "kind": event.kind,
        "day": event.day,
        "time": event.time.isoformat(),
        "payload": event.payload,
    }
    if key is not None and event.kind == "observe":
        entry["saw_item"] = bool(_seen_labels(event, {key}))
    return entry


def history_document(
    reminder: GroceryReminder,
    item: str | None = None,
    kind: str | None = None,
    day: int | None = None,
) -> dict[str, Any]:
    """What ``ctxmem history --json`` prints (see the guide, "Commands")."""
    key = label = None
    if item is not None:
        key, label = _item_key(reminder, item)
    events = reminder.history(kind=kind, day=day)
    if key is not None:
        expected = _expected_contexts(reminder, reminder.history(kind="teach"), key)
        events = tuple(
            e
            for e in events
            if (
                e.kind == "observe" and (_seen_labels(e, {key}) or e.payload["context"] in expected)
            )
            or (e.kind == "end_day" and key in _report_names(e))
        )
    return {
        "format": HISTORY_FORMAT,
        "database": reminder.path,
        "item": label,
        "kind": kind,
        "day": day,
        "events": [_event_entry(e, key) for e in events],
    }
