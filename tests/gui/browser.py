"""What the GUI's browser tests share: ``ctxmem serve`` in a subprocess, and Debian's Chromium
driven by Playwright (which never downloads a browser of its own here).

The test modules skip, saying how to install what is missing (``INSTALL_CHROMIUM``,
``INSTALL_PLAYWRIGHT``), without Chromium or Playwright.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import select
import signal
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[2]
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
INSTALL_CHROMIUM = (
    "the browser tests need Debian's Chromium: apt-get install -y --no-install-recommends chromium"
)
INSTALL_PLAYWRIGHT = "the browser tests need Playwright: pip install -e '.[gui,test]'"
START_TIMEOUT = 60.0  # seconds ctxmem serve may take to answer (the demo teaches first)
URL_LINE = re.compile(r"ctxmem serve: (http://[^/\s]+)/\?token=(\S+)")


@dataclass
class Server:
    """A running ``ctxmem serve``: its base URL, the access code it printed, its process."""

    url: str
    token: str
    process: subprocess.Popen[str]
    output: list[str] = field(default_factory=list)

    def api(self, method: str, path: str, body: Any = None, *, token: bool = True) -> Any:
        """Call the API (JSON in, JSON out), with the access code unless ``token`` is false."""
        data = None if body is None else json.dumps(body).encode()
        request = urllib.request.Request(self.url + path, data=data, method=method)
        if data is not None:
            request.add_header("Content-Type", "application/json")
        if token:
            request.add_header("Authorization", "Bearer " + self.token)
        with urllib.request.urlopen(request, timeout=30) as response:
            return json.loads(response.read())

    def status(self) -> Any:
        return self.api("GET", "/api/status", token=False)


def _read_line(process: subprocess.Popen[str], deadline: float) -> str | None:
    """One line of ``process``'s output, or None once it ended or the deadline passed."""
    assert process.stdout is not None
    while time.monotonic() < deadline:
        ready, _, _ = select.select([process.stdout], [], [], 0.2)
        if ready:
            line = process.stdout.readline()
            return line if line else None
        if process.poll() is not None:
            return None
    return None


@contextlib.contextmanager
def serve(*args: str, env: dict[str, str] | None = None) -> Iterator[Server]:
    """``ctxmem serve ARGS --port 0 --no-browser`` on this computer; yields it once its
    ``/api/status`` answers, and stops it by its process id (SIGTERM, then SIGKILL)."""
    command = [sys.executable, "-m", "ctxmem", "serve", *args, "--port", "0", "--no-browser"]
    environment = {**os.environ, "PYTHONUNBUFFERED": "1", **(env or {})}
    environment.pop("CTXMEM_TOKEN", None)
    process = subprocess.Popen(
        command,
        cwd=REPO,
        env=environment,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    output: list[str] = []
    try:
        deadline = time.monotonic() + START_TIMEOUT
        match = None
        while match is None:
            line = _read_line(process, deadline)
            if line is None:
                raise RuntimeError(
                    f"ctxmem serve did not print its address: {' '.join(command[3:])}\n"
                    + "".join(output)
                )
            output.append(line)
            match = URL_LINE.search(line)
        server = Server(match.group(1), match.group(2), process, output)
        while True:
            try:
                server.status()
                break
            except (urllib.error.URLError, ConnectionError):
                if time.monotonic() > deadline or process.poll() is not None:
                    raise RuntimeError("ctxmem serve did not answer:\n" + "".join(output)) from None
                time.sleep(0.1)
        yield server
    finally:
        if process.poll() is None:
            process.send_signal(signal.SIGTERM)
            try:
                process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait(timeout=10)
        if process.stdout is not None:
            process.stdout.close()


@contextlib.contextmanager
def chromium(executable: str, *, width: int = 1280, height: int = 800) -> Iterator[Any]:
    """A fresh headless Chromium profile (a Playwright ``BrowserContext``) of Debian's browser."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p, tempfile.TemporaryDirectory(prefix="ctxmem-chromium-") as profile:
        context = p.chromium.launch_persistent_context(
            user_data_dir=profile,
            executable_path=executable,
            headless=True,
            args=CHROMIUM_ARGS,
            viewport={"width": width, "height": height},
        )
        try:
            yield context
        finally:
            context.close()


def axe_violations(page: Any, tags: Sequence[str] | None = None) -> list[dict[str, Any]]:
    """axe-core's violations on ``page`` (its default rules, or those of ``tags``)."""
    from axe_playwright_python.sync_playwright import Axe

    options: dict[str, Any] = {"resultTypes": ["violations"]}
    if tags is not None:
        options["runOnly"] = {"type": "tag", "values": list(tags)}
    violations: list[dict[str, Any]] = Axe().run(page, options=options).response["violations"]
    return violations


def describe(violations: Sequence[dict[str, Any]]) -> str:
    """Violations in words, one a line: impact, rule, what it asks, where."""
    return (
        "\n".join(
            f"{v['impact']}: {v['id']}: {v['help']} at "
            + ", ".join(str(node["target"]) for node in v["nodes"])
            for v in violations
        )
        or "none"
    )


def serious_violations(page: Any) -> tuple[list[dict[str, Any]], str]:
    """axe-core's serious and critical violations on ``page``, and every violation in words."""
    violations = axe_violations(page)
    serious = [v for v in violations if v["impact"] in ("serious", "critical")]
    return serious, describe(violations)
