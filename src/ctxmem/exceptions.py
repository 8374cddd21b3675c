"""The exceptions ctxmem raises.

Every error ctxmem raises on purpose derives from :class:`CtxmemError`, so
``except ctxmem.exceptions.CtxmemError`` catches them all. The tree::

    CtxmemError
    ├── ValidationError (also ValueError)      bad argument: shape, dtype, range, NaN/inf
    │   ├── ShapeError                          an array of the wrong shape or rank
    │   ├── UnknownLabelError (also KeyError)   an object category the vocabulary lacks
    │   ├── UnknownContextError (also KeyError) a context nobody taught
    │   └── ScenarioError                       a malformed scenario file
    ├── NotFittedError (also RuntimeError)     predicting before learning
    ├── EmptyMemoryError (also RuntimeError)   learning with nothing taught
    ├── WeightsError (also ValueError)         a corrupt, truncated or mismatched weight file
    ├── StoreError (also RuntimeError)         the durable store cannot be read or written
    │   ├── DiskFullError                       the disk holding the database is full
    │   └── DriverBusyError                     another process drives the robot of this database
    ├── RobotError (also RuntimeError)         the robot's middleware cannot be reached
    └── MissingDependencyError (also ImportError) an optional extra is not installed

    CtxmemWarning (also UserWarning)           something works but probably not as meant
    └── NearDuplicateViewsWarning               a category taught from near-identical views

A call that raises leaves the object it was called on unchanged.
"""

from __future__ import annotations

__all__ = [
    "CtxmemError",
    "CtxmemWarning",
    "DiskFullError",
    "DriverBusyError",
    "EmptyMemoryError",
    "MissingDependencyError",
    "NearDuplicateViewsWarning",
    "NotFittedError",
    "RobotError",
    "ScenarioError",
    "ShapeError",
    "StoreError",
    "UnknownContextError",
    "UnknownLabelError",
    "ValidationError",
    "WeightsError",
]


class CtxmemError(Exception):
    """Base class of every error ctxmem raises on purpose."""


class ValidationError(CtxmemError, ValueError):
    """An argument fails its documented constraint."""


class ShapeError(ValidationError):
    """An array argument has the wrong rank or shape."""


class UnknownLabelError(ValidationError, KeyError):
    """An object category that the vocabulary does not hold."""

    def __str__(self) -> str:  # KeyError would repr() the message
        return str(self.args[0]) if self.args else ""


class UnknownContextError(ValidationError, KeyError):
    """A context that was never taught."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class ScenarioError(ValidationError):
    """A scenario file that does not have the documented shape."""


class NotFittedError(CtxmemError, RuntimeError):
    """A model was asked to predict before it learned anything."""


class EmptyMemoryError(CtxmemError, RuntimeError):
    """Learning was asked for while nothing had been taught."""


class WeightsError(CtxmemError, ValueError):
    """A weight file is corrupt, truncated, or does not match the model."""


class StoreError(CtxmemError, RuntimeError):
    """The durable store cannot be opened, read or written."""


class DiskFullError(StoreError):
    """The disk (or the quota) holding a database, its copy or a file beside it is full.

    Nothing was written; free some space and do it again.
    """


class DriverBusyError(StoreError):
    """Another process already drives the robot of this database (``ctxmem run``, say).

    Attributes
    ----------
    pid : int or None
        The process that holds the database's driver lock, when it says.
    host : str or None
        The machine it runs on.
    since : str or None
        When it took the lock (ISO 8601).
    """

    def __init__(
        self,
        message: str,
        *,
        pid: int | None = None,
        host: str | None = None,
        since: str | None = None,
    ) -> None:
        super().__init__(message)
        self.pid = pid
        self.host = host
        self.since = since


class RobotError(CtxmemError, RuntimeError):
    """The robot's middleware (a ROS master, say) cannot be reached or refused a request."""


class MissingDependencyError(CtxmemError, ImportError):
    """An optional dependency is needed; the message names the extra to install."""


class CtxmemWarning(UserWarning):
    """Base class of every warning ctxmem issues (``warnings.simplefilter`` on it)."""


class NearDuplicateViewsWarning(CtxmemWarning):
    """A category was taught from views so alike that they say nothing about its spread."""


class IndistinguishablePlacesWarning(CtxmemWarning):
    """Two places were taught with identical views, which SUSTAIN cannot tell apart: it
    recruits one more cluster at each such view."""
