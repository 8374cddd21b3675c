"""Regenerate the GUI's screenshot in the docs (docs/img/gui.png) from the simulated home.

Starts ``ctxmem serve --demo`` on a free port of this computer, lets the simulated robot
patrol a few days through the API and sends it to the kitchen, opens the page at 1280x800 in
Debian's headless Chromium (driven by Playwright, which downloads no browser) and saves the
screen as a PNG:

    python benchmarks/gui_screenshot.py [--out docs/img/gui.png] [--days 4] [--seed 0]

Needs ``pip install -e '.[gui,test]'`` and ``apt-get install -y --no-install-recommends
chromium``.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import select
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
WIDTH, HEIGHT = 1280, 800
START_TIMEOUT = 60.0  # seconds the server may take to start answering
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
URL_LINE = re.compile(r"ctxmem serve: (http://[^/\s]+)/\?token=(\S+)")


@contextmanager
def demo_server(seed: int) -> Iterator[tuple[str, str]]:
    """``ctxmem serve --demo`` on a free loopback port: yields (base URL, access code)."""
    command = [sys.executable, "-m", "ctxmem", "serve", "--demo", "--seed", str(seed)]
    command += ["--port", "0", "--no-browser"]
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    env.pop("CTXMEM_TOKEN", None)
    process = subprocess.Popen(
        command,
        cwd=REPO,
        env=env,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    assert process.stdout is not None
    try:
        deadline = time.monotonic() + START_TIMEOUT
        output, match = "", None
        while match is None:
            ready, _, _ = select.select([process.stdout], [], [], 0.2)
            line = process.stdout.readline() if ready else ""
            output += line
            match = URL_LINE.search(line)
            if (ready and not line) or time.monotonic() > deadline:
                raise RuntimeError("ctxmem serve --demo did not start:\n" + output)
        url, token = match.group(1), match.group(2)
        while True:
            try:
                urllib.request.urlopen(url + "/api/status", timeout=5).close()
                break
            except (urllib.error.URLError, ConnectionError):
                if time.monotonic() > deadline:
                    raise RuntimeError("ctxmem serve --demo did not answer:\n" + output) from None
                time.sleep(0.1)
        yield url, token
    finally:
        if process.poll() is None:
            process.send_signal(signal.SIGTERM)
            try:
                process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait(timeout=10)
        process.stdout.close()


def post(url: str, token: str, body: Any = None) -> Any:
    data = b"" if body is None else json.dumps(body).encode()
    request = urllib.request.Request(url, data=data, method="POST")
    request.add_header("Authorization", "Bearer " + token)
    if body is not None:
        request.add_header("Content-Type", "application/json")
    with urllib.request.urlopen(request, timeout=60) as response:
        return json.loads(response.read())


def screenshot(context: Any, url: str, token: str, out: Path) -> None:
    """Open the page with its access code in a tab of ``context`` and save the screen."""
    from playwright.sync_api import expect

    page = context.new_page()
    try:
        page.set_viewport_size({"width": WIDTH, "height": HEIGHT})
        page.goto(f"{url}/?token={token}")
        expect(page.locator("#status-day")).not_to_have_text("Loading…", timeout=20_000)
        expect(page.locator("#camera-img")).to_be_visible(timeout=20_000)
        page.wait_for_function(
            "document.getElementById('camera-img').naturalWidth > 0", timeout=20_000
        )
        # Open the first item's timeline, as a user would after reading the list.
        first = page.locator("[data-testid=item-history-button]").first
        if first.count():
            first.click()
            expect(page.locator("[data-testid=item-history] table").first).to_be_visible(
                timeout=20_000
            )
        page.evaluate("document.activeElement && document.activeElement.blur()")
        out.parent.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(out))
    finally:
        page.close()


@contextmanager
def chromium() -> Iterator[Any]:
    """Debian's headless Chromium with a fresh profile (a Playwright ``BrowserContext``)."""
    from playwright.sync_api import sync_playwright

    executable = shutil.which("chromium")
    if executable is None:
        raise SystemExit("needs Chromium: apt-get install -y --no-install-recommends chromium")
    with sync_playwright() as p, tempfile.TemporaryDirectory(prefix="ctxmem-chromium-") as profile:
        context = p.chromium.launch_persistent_context(
            user_data_dir=profile,
            executable_path=executable,
            headless=True,
            args=CHROMIUM_ARGS,
            viewport={"width": WIDTH, "height": HEIGHT},
        )
        try:
            yield context
        finally:
            context.close()


def main(argv: Sequence[str] | None = None, *, browser: Any = None) -> int:
    """Write the screenshot; ``browser``: a Playwright ``BrowserContext`` to use (by default
    a fresh Chromium of its own)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=REPO / "docs" / "img" / "gui.png")
    ap.add_argument("--days", type=int, default=4, help="simulated days before the picture")
    ap.add_argument("--seed", type=int, default=0, help="the simulated home's seed")
    args = ap.parse_args(argv)
    with demo_server(args.seed) as (url, token):
        for _ in range(args.days):
            post(url + "/api/demo/next-day", token)
        # The camera shows the kitchen, the place with the most things in it.
        post(url + "/api/robot/goto", token, {"context": "kitchen"})
        if browser is not None:
            screenshot(browser, url, token, args.out)
        else:
            with chromium() as context:
                screenshot(context, url, token, args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
