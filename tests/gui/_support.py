"""What the GUI's tests share: a taught database, pictures, a perceiver, a live server."""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Iterator
from io import BytesIO
from pathlib import Path
from typing import Any

from ctxmem.encoding import Detection as D
from ctxmem.robot.fetch_adapter import Frame

#: Why a GUI test module is skipped.
NEEDS_GUI = "the GUI needs pip install 'ctxmem[gui]'"
ROBOT_CODE = "robot-code-123"
USER_CODE = "user-code-456"


def taught_database(path: Path, *, learned: bool = True) -> Path:
    """A database taught a kitchen and an office (three views each), learned; the paper's
    product rule, whose reports these tests pin."""
    from ctxmem.runtime import GroceryReminder

    with GroceryReminder.open(path, storage=(), reasoner="product") as r:
        for _ in range(3):
            r.teach("kitchen", [D("milk"), D("apple")])
            r.teach("office", [D("book")])
        if learned:
            r.learn_contexts()
    return path


def picture(width: int = 64, height: int = 48, fmt: str = "PNG") -> bytes:
    """A small picture file."""
    from PIL import Image

    out = BytesIO()
    Image.new("RGB", (width, height), (200, 30, 30)).save(out, format=fmt)
    return out.getvalue()


def perceive(frame: Frame) -> list[D]:
    """A perceiver: a red picture holds milk, any other an apple (with boxes)."""
    red = int(frame.image[..., 0].mean()) > 150
    return [D("milk" if red else "apple", 0.9, (2.0, 2.0, 20.0, 20.0))]


def history(db: Path) -> list[tuple[int, str, Any]]:
    """Every event of ``db``: (seq, kind, payload)."""
    from ctxmem.runtime import GroceryReminder

    with GroceryReminder.open(db, read_only=True) as r:
        return [(e.seq, e.kind, e.payload) for e in r.history()]


@contextlib.contextmanager
def live_server(app: Any) -> Iterator[str]:
    """``app`` served by uvicorn on a free port in a thread; yields its base URL."""
    import uvicorn

    from ctxmem.cli.gui import _bind

    sock = _bind("127.0.0.1", 0)
    port = sock.getsockname()[1]
    server = uvicorn.Server(
        uvicorn.Config(
            app, log_level="warning", access_log=False, lifespan="off", timeout_graceful_shutdown=2
        )
    )
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    try:
        for _ in range(200):
            if server.started:
                break
            threading.Event().wait(0.05)
        yield f"http://127.0.0.1:{port}"
    finally:
        app.state.backend.events.close()
        server.should_exit = True
        thread.join(timeout=10)
        sock.close()


def read_events(
    url: str, until: str, started: threading.Event, found: list[Any], timeout: float = 20.0
) -> None:
    """Read the event stream at ``url`` into ``found`` until an event named ``until``
    (``started`` is set once the stream is open)."""
    import json

    import httpx

    event = None
    with httpx.stream("GET", url, timeout=timeout) as response:
        started.set()
        for line in response.iter_lines():
            if line.startswith("event: "):
                event = line[7:]
            elif line.startswith("data: ") and event is not None:
                found.append((event, json.loads(line[6:])))
                if event == until:
                    return
