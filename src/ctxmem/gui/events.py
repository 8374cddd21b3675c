"""The GUI's event stream: what changed, published to every page that listens.

An :class:`EventBus` numbers each :class:`Event` it publishes and puts it in the
queue of every :class:`Subscription`; ``GET /api/events`` streams one
subscription to each page. A reader that falls behind loses events (its
subscription says so) rather than holding the publisher up.

Examples
--------
>>> bus = EventBus()
>>> sub = bus.subscribe()
>>> bus.publish("status", {"kind": "teach"}).seq
1
>>> sub.get(timeout=0.1)
Event(seq=1, name='status', data={'kind': 'teach'})
>>> bus.close()
>>> sub.get(timeout=0.1) is None, sub.closed
(True, True)
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from ctxmem._validation import check_int

__all__ = ["Event", "EventBus", "Subscription"]


@dataclass(frozen=True, slots=True)
class Event:
    """One event of the GUI's stream.

    Attributes
    ----------
    seq : int
        Its number, from 1, in the order published.
    name : str
        ``view``, ``report``, ``list``, ``robot`` or ``status``.
    data : dict
        JSON values.
    """

    seq: int
    name: str
    data: dict[str, Any] = field(default_factory=dict)


class Subscription:
    """The events published since :meth:`EventBus.subscribe`, one reader's queue.

    ``get`` returns ``None`` on a timeout and after the bus closed
    (:attr:`closed` tells which).
    """

    def __init__(self, bus: EventBus, size: int) -> None:
        self._bus = bus
        self._queue: queue.Queue[Event | None] = queue.Queue(maxsize=size)
        self.closed = False
        #: Whether events were dropped because the reader fell behind.
        self.overflowed = False

    def _put(self, event: Event | None) -> None:
        try:
            self._queue.put_nowait(event)
        except queue.Full:
            self.overflowed = True
            if event is None:  # the end must arrive: make room for it
                with self._queue.mutex:
                    self._queue.queue.clear()
                self._queue.put_nowait(None)

    def get(self, timeout: float) -> Event | None:
        """The next event, or ``None`` after ``timeout`` seconds or once the bus closed."""
        if self.closed:
            return None
        try:
            event = self._queue.get(timeout=timeout)
        except queue.Empty:
            return None
        if event is None:
            self.closed = True
        return event

    def close(self) -> None:
        """Stop receiving events."""
        self._bus._unsubscribe(self)
        self.closed = True


class EventBus:
    """Publishes :class:`Event` objects to every :class:`Subscription`; thread-safe."""

    def __init__(self, queue_size: int = 1000) -> None:
        self._lock = threading.Lock()
        self._seq = 0
        self._subscribers: list[Subscription] = []
        self._queue_size = check_int(queue_size, "queue_size", "EventBus", low=1)
        self._closed = False

    @property
    def seq(self) -> int:
        """The number of the last event published (0 before any)."""
        return self._seq

    def publish(self, name: str, data: Mapping[str, Any] | None = None) -> Event:
        """Publish one event to every subscriber; returns it."""
        with self._lock:
            self._seq += 1
            event = Event(self._seq, name, dict(data or {}))
            for sub in self._subscribers:
                sub._put(event)
        return event

    def subscribe(self) -> Subscription:
        """A new subscription, receiving every event published from now on."""
        sub = Subscription(self, self._queue_size)
        with self._lock:
            if self._closed:
                sub._put(None)
            else:
                self._subscribers.append(sub)
        return sub

    def _unsubscribe(self, sub: Subscription) -> None:
        with self._lock:
            if sub in self._subscribers:
                self._subscribers.remove(sub)

    def close(self) -> None:
        """End every subscription (each reader's ``get`` returns ``None`` from then on)."""
        with self._lock:
            self._closed = True
            subs, self._subscribers = self._subscribers, []
        for sub in subs:
            sub._put(None)
