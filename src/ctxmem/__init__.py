"""ctxmem: contextual memory for household robots.

The core (SUSTAIN, the conceptual-space encoding, short- and long-term
contextual memory, the missing-item reasoners and the grocery list) needs only
numpy. Perception (torch, OpenCV), the simulator's plots (matplotlib) and
distributed sweeps (dask) load only when used.

References
----------
.. [1] A. Ayub, C. L. Nehaniv, K. Dautenhahn, "Don't Forget to Buy Milk:
   Contextually Aware Grocery Reminder Household Robot", 2022.
.. [2] B. C. Love, D. L. Medin, T. M. Gureckis, "SUSTAIN: A Network Model of
   Category Learning", Psychological Review 111(2), 2004.
"""

from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["__version__"]
