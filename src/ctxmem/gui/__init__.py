"""The GUI: ``ctxmem serve``, a web page and a REST API on a durable reminder.

:mod:`ctxmem.gui.backend` does the work (a database, or the simulated demo household),
:mod:`ctxmem.gui.app` is the REST API and the page (FastAPI, the ``gui`` extra), and
:mod:`ctxmem.gui.render` draws the camera view. Importing this package needs only the
core: FastAPI and Pillow are imported where they are used.
"""

from __future__ import annotations

__all__: list[str] = []
