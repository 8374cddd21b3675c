"""ctxmem: contextual memory for household robots.

The core (SUSTAIN, the conceptual-space encoding, short- and long-term
contextual memory, the missing-item reasoners and the grocery list) needs only
numpy. Perception (torch, OpenCV), the simulator's plots (matplotlib) and
distributed sweeps (dask) load only when used.

What a robot integrator holds is at the top::

    from ctxmem import Detection, GroceryReminder

They are loaded on first use (``import ctxmem`` alone stays cheap, for the command line).

References
----------
.. [1] A. Ayub, C. L. Nehaniv, K. Dautenhahn, "Don't Forget to Buy Milk:
   Contextually Aware Grocery Reminder Household Robot", 2022.
.. [2] B. C. Love, D. L. Medin, T. M. Gureckis, "SUSTAIN: A Network Model of
   Category Learning", Psychological Review 111(2), 2004.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

__all__ = ["Detection", "GroceryReminder", "MissingReport", "__version__"]

#: The names at the top, and the module each is defined in. They are looked up by name, so that
#: the modules below, which import ``ctxmem`` for its version, import nothing above them;
#: ``__init__.pyi`` gives type checkers their types.
_TOP: dict[str, str] = {
    "Detection": "ctxmem.encoding",
    "GroceryReminder": "ctxmem.runtime",
    "MissingReport": "ctxmem.predict",
}


def __getattr__(name: str) -> Any:
    """``ctxmem.GroceryReminder`` and the other names of :data:`__all__`, loaded on first use."""
    if name in _TOP:
        value = getattr(importlib.import_module(_TOP[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_TOP])
