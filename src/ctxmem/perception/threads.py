"""How many CPU threads torch gives perception, and how its idle threads wait.

torch's CPU build runs its parallel loops on OpenMP threads. By default an
OpenMP thread that runs out of work *spins* for a while before it sleeps. On a
robot whose cores are shared with navigation, speech or a second process, the
spinning threads fight the other programs for the cores: on 2 shared cores a
yolov3-tiny forward at 2 threads ran several times *slower* than at 1 thread.
With ``OMP_WAIT_POLICY=PASSIVE`` idle threads sleep at once, and 2 threads are
then never slower than 1 (``docs/perception.md``, "Speed", has the figures).

OpenMP reads ``OMP_WAIT_POLICY`` once, when torch is imported: setting it later
changes nothing. Hence the policy here:

- :func:`prefer_passive_wait` sets ``OMP_WAIT_POLICY=PASSIVE`` unless it is set
  already, and only while torch is not imported yet; the ``ctxmem`` command calls
  it before anything imports torch. A program of your own calls it (or sets the
  variable in its environment) before its first ``import torch``.
- :func:`recommended_threads` is torch's own default when the policy is passive
  and 1 otherwise, so the default is never worse than one thread under load;
  :func:`set_threads` applies it, or a count of your choosing.

This module imports torch only inside :func:`set_threads`.
"""

from __future__ import annotations

import os
import sys

from ctxmem._validation import must
from ctxmem.exceptions import ValidationError

__all__ = [
    "WAIT_POLICY_ENV",
    "passive_wait",
    "prefer_passive_wait",
    "recommended_threads",
    "set_threads",
]

WAIT_POLICY_ENV = "OMP_WAIT_POLICY"
"""The environment variable OpenMP reads, when torch is imported, for how idle threads wait."""


def passive_wait() -> bool:
    """Whether ``OMP_WAIT_POLICY`` is ``PASSIVE`` (any case) in this process's environment.

    It describes torch's threads only if the variable had this value when torch
    was imported (OpenMP reads it then, once).

    Examples
    --------
    >>> import os
    >>> passive_wait() == (os.environ.get("OMP_WAIT_POLICY", "").strip().upper() == "PASSIVE")
    True
    """
    return os.environ.get(WAIT_POLICY_ENV, "").strip().upper() == "PASSIVE"


def prefer_passive_wait() -> bool:
    """Set ``OMP_WAIT_POLICY=PASSIVE`` if it is unset and torch is not imported yet.

    A value already in the environment is kept (``ACTIVE`` is yours to choose),
    and once torch is imported nothing is changed, since OpenMP would not read it.

    Returns
    -------
    bool
        Whether the policy is now passive (:func:`passive_wait`).
    """
    if "torch" not in sys.modules:
        os.environ.setdefault(WAIT_POLICY_ENV, "PASSIVE")
    return passive_wait()


def _cores() -> int:
    """CPU cores this process may run on (its affinity where the OS tells it)."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return max(1, os.cpu_count() or 1)


def recommended_threads() -> int:
    """The torch thread count ctxmem recommends here: never worse than 1 under load.

    The cores this process may use when the wait policy is passive
    (:func:`passive_wait`), else 1: spinning OpenMP threads on shared cores are
    slower than a single thread.

    Examples
    --------
    >>> recommended_threads() >= 1
    True
    """
    return _cores() if passive_wait() else 1


def set_threads(n: int | None = None) -> int:
    """Set the number of threads torch uses on the CPU (``torch.set_num_threads``).

    Parameters
    ----------
    n : int, optional
        At least 1. Default: :func:`recommended_threads`. More than 1 with the
        wait policy not passive is allowed but can be slower than 1 when other
        programs use the cores.

    Returns
    -------
    int
        The thread count before the call, to restore it later.

    Raises
    ------
    ValidationError
        If ``n`` is not a positive integer (nothing is changed).
    MissingDependencyError
        If torch is not installed.

    Examples
    --------
    >>> before = set_threads(1)
    >>> import torch
    >>> torch.get_num_threads()
    1
    >>> _ = set_threads(before)
    """
    if n is not None and (isinstance(n, bool) or not isinstance(n, int) or n < 1):
        raise ValidationError(must("n", "set_threads", "a positive integer or None", n))
    from ctxmem._optional import require

    torch = require("torch", "perception")
    before = int(torch.get_num_threads())
    torch.set_num_threads(recommended_threads() if n is None else n)
    return before
