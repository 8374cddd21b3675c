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
import shutil
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))  # the launchers the browser tests use (tests/gui/browser.py)

from tests.gui.browser import INSTALL_CHROMIUM, chromium, serve  # noqa: E402

WIDTH, HEIGHT = 1280, 800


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


def main(argv: Sequence[str] | None = None, *, browser: Any = None) -> int:
    """Write the screenshot; ``browser``: a Playwright ``BrowserContext`` to use (by default
    a fresh Chromium of its own)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=REPO / "docs" / "img" / "gui.png")
    ap.add_argument("--days", type=int, default=4, help="simulated days before the picture")
    ap.add_argument("--seed", type=int, default=0, help="the simulated home's seed")
    args = ap.parse_args(argv)
    with serve("--demo", "--seed", str(args.seed)) as server:
        for _ in range(args.days):
            server.api("POST", "/api/demo/next-day")
        # The camera shows the kitchen, the place with the most things in it.
        server.api("POST", "/api/robot/goto", {"context": "kitchen"})
        if browser is not None:
            screenshot(browser, server.url, server.token, args.out)
        else:
            executable = shutil.which("chromium")
            if executable is None:
                raise SystemExit(INSTALL_CHROMIUM)
            with chromium(executable, width=WIDTH, height=HEIGHT) as context:
                screenshot(context, server.url, server.token, args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
