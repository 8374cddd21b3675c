"""The runtime: the reminder a robot holds, and the database that keeps it.

:class:`GroceryReminder` ties the model and a reasoner together (teach, learn, observe,
end of day, the list); :meth:`GroceryReminder.open` makes one that a SQLite database
keeps across restarts and crashes (:mod:`ctxmem.runtime.log` is the file,
:mod:`ctxmem.runtime.journal` keeps the two in step); :func:`check_database` checks such
a file and :func:`backup_database` copies it whole, even while it is written;
:func:`status_document` and :func:`history_document` are what it says now.
"""

from __future__ import annotations

from ctxmem.runtime.backup import Backup, backup_database
from ctxmem.runtime.check import DatabaseCheck, check_database
from ctxmem.runtime.grocery import GroceryList, ListComparison
from ctxmem.runtime.log import (
    APPLICATION_ID,
    KINDS,
    MEMORY,
    SCHEMA_VERSION,
    SNAPSHOT_EVERY,
    SNAPSHOT_KEY_ENV,
    Event,
    code_version,
    snapshot_key_path,
)
from ctxmem.runtime.reminder import MAX_EPOCHS, GroceryReminder, Look
from ctxmem.runtime.status import (
    HISTORY_FORMAT,
    STATUS_FORMAT,
    history_document,
    status_document,
)

__all__ = [
    "APPLICATION_ID",
    "HISTORY_FORMAT",
    "KINDS",
    "MAX_EPOCHS",
    "MEMORY",
    "SCHEMA_VERSION",
    "SNAPSHOT_EVERY",
    "SNAPSHOT_KEY_ENV",
    "STATUS_FORMAT",
    "Backup",
    "DatabaseCheck",
    "Event",
    "GroceryList",
    "GroceryReminder",
    "ListComparison",
    "Look",
    "backup_database",
    "check_database",
    "code_version",
    "history_document",
    "snapshot_key_path",
    "status_document",
]
