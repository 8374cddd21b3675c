"""The GUI end to end in headless Chromium: ``ctxmem serve`` in a subprocess, the page driven
as a user drives it (teach, learn, simulated days, the list and its reasons, the user's list,
reset after shopping, the robot's buttons with and without the access code), and the
screenshot script of the docs.
"""

from __future__ import annotations

import importlib.util
import re
import shutil
from collections.abc import Iterator
from io import BytesIO
from pathlib import Path
from typing import Any

import pytest
from tests.gui.browser import INSTALL_CHROMIUM, INSTALL_PLAYWRIGHT, REPO, Server, serve

if shutil.which("chromium") is None:
    pytest.skip(INSTALL_CHROMIUM, allow_module_level=True)
sync_api = pytest.importorskip("playwright.sync_api", reason=INSTALL_PLAYWRIGHT)
expect = sync_api.expect
expect.set_options(timeout=20_000)  # a generous ceiling for each wait, never a sleep

GONE = r"(Almost certainly|Very likely|Probably|Maybe) gone \((\d{1,3})%\)\."


@pytest.fixture(scope="module")
def database(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """``ctxmem serve --db`` on an empty database, no robot, a perceiver for photos."""
    db = tmp_path_factory.mktemp("gui-db") / "home.db"
    with serve("--db", str(db), "--perceiver", "tests.gui._support:perceive") as server:
        yield server


def open_page(
    browser: Any,
    server: Server,
    *,
    token: bool = True,
    watch: tuple[list[str], list[str]] | None = None,
) -> Any:
    """A new tab on the page (its own session storage), loaded and showing the status;
    ``watch``: lists that receive every request outside ``server`` and every error the page
    reports."""
    page = browser.new_page()
    if watch is not None:
        outside, errors = watch
        own = server.url + "/"
        page.on("request", lambda r: None if r.url.startswith(own) else outside.append(r.url))
        page.on("pageerror", lambda e: errors.append(str(e)))
        # (A refused request is logged too, as "Failed to load resource": not a script error.)
        page.on(
            "console",
            lambda m: (
                errors.append(m.text)
                if m.type == "error" and not m.text.startswith("Failed to load resource")
                else None
            ),
        )
    page.add_init_script(RECORD_ANNOUNCEMENTS)
    page.goto(server.url + ("/?token=" + server.token if token else "/"))
    expect(page.locator("#status-day")).not_to_have_text("Loading…")
    return page


# Every text the live region (role=status) took, in order, so that a test sees what was
# announced even when a later announcement replaced it.
RECORD_ANNOUNCEMENTS = """
window.announced = [];
document.addEventListener("DOMContentLoaded", () => {
  const region = document.getElementById("live-region");
  new MutationObserver(() => {
    if (region.textContent) window.announced.push(region.textContent);
  }).observe(region, { childList: true, characterData: true, subtree: true });
});
"""


def announced(page: Any, *parts: str) -> None:
    """Wait until one announcement holds every one of ``parts``."""
    page.wait_for_function(
        "(parts) => window.announced.some((text) => parts.every((p) => text.includes(p)))",
        arg=list(parts),
        timeout=20_000,
    )


def press(page: Any, selector: str) -> None:
    """Click a button and wait until what it started (the request and the refresh) is done."""
    button = page.locator(selector)
    button.click()
    expect(button).not_to_have_attribute("aria-busy", "true")


def picture(colour: tuple[int, int, int]) -> dict[str, Any]:
    """A small PNG photo of one colour, as a file for an upload field."""
    from PIL import Image

    out = BytesIO()
    Image.new("RGB", (64, 48), colour).save(out, format="PNG")
    return {"name": "place.png", "mimeType": "image/png", "buffer": out.getvalue()}


def item(page: Any, name: str) -> Any:
    return page.locator(f'#list-to-buy li[data-item="{name}"]')


# -- the simulated home, end to end -----------------------------------------------------------


def test_demo_teach_learn_days_list_reset(browser: Any, demo: Server) -> None:
    """Teach one more picture, learn, let days pass until the item the household ran out of
    first (cereal, gone from day 2) is on the list with its reason and timeline; compare the
    user's list; empty the list after shopping."""
    outside: list[str] = []  # requests anywhere but the page's own server (a CDN, a font)
    errors: list[str] = []  # the page's script errors
    page = open_page(browser, demo, watch=(outside, errors))
    expect(page.locator("#demo-controls")).to_be_visible()
    expect(page.locator("#demo-note")).to_contain_text("simulated home")
    expect(page.locator("#learn-state")).to_contain_text("The robot knows the places")

    # Teach one more picture of the kitchen from the simulated robot's camera, then learn.
    page.fill("#teach-place-input", "kitchen")
    press(page, "#teach-button")
    expect(page.locator("#teach-result")).to_contain_text(
        "Picture saved for the kitchen (6 pictures of it now)."
    )
    expect(page.locator("#teach-error")).to_be_hidden()
    expect(page.locator("#teach-places-known")).to_contain_text("kitchen (6 pictures)")
    press(page, "#learn-button")
    expect(page.locator("#learn-result")).to_have_text(
        re.compile(r"The robot learned 3 places: .+\. It knows \d+ items\.")
    )
    assert demo.status()["contexts"]["views"]["kitchen"] == 6

    # One visit: the camera shows the place it looked at, with what it saw.
    press(page, "#demo-next-visit")
    visit = page.locator("#demo-result")
    expect(visit).to_have_text(re.compile(r"Day 1: the robot looked in the .+"))
    expect(page.locator("#camera-caption")).to_have_text(re.compile(r"In the .+ on day 1\."))
    camera = page.locator("#camera-img")
    expect(camera).to_be_visible()
    expect(camera).to_have_attribute("src", re.compile(r"/api/camera\.jpg"))
    page.wait_for_function("document.getElementById('camera-img').naturalWidth > 0")

    # Days pass until cereal (the scenario removes it on day 2) is on the list.
    cereal = item(page, "cereal")
    for day in range(1, 7):
        press(page, "#demo-next-day")
        expect(page.locator("#demo-result")).to_contain_text(f"Day {day} is over")
        if "cereal" in demo.api("GET", "/api/report", token=False)["missing"]:
            break
    else:
        pytest.fail("cereal never came on the list in the first week")
    expect(cereal).to_be_visible()
    expect(page.locator("#list-to-buy-empty")).to_be_hidden()
    expect(page.locator("#list-summary")).to_have_text(re.compile(r"\d+ items? to buy\."))
    announced(page, "New on the list: ", "cereal")
    expect(page.locator("#status-list-day")).to_have_text(
        f"The list was last made at the end of day {day}."
    )

    # Its reason, in words, agrees with the report.
    report = demo.api("GET", "/api/report", token=False)
    (row,) = [i for i in report["items"] if i["name"] == "cereal"]
    why = cereal.locator("[data-testid=item-explanation]")
    expect(why).to_have_text(
        re.compile(
            "^"
            + GONE
            + r" (Last seen in the kitchen on day \d+\.|The robot has not seen it on its rounds\.)"
            + r" Usually in the kitchen\.$"
        )
    )
    percent = int(re.search(GONE, why.inner_text()).group(2))  # type: ignore[union-attr]
    p_gone = row["probability"]  # shown rounded half up, 100% only when certain
    assert percent == (100 if p_gone >= 1 else min(99, int(p_gone * 100 + 0.5)))
    if row["last_seen"] is not None:
        expect(why).to_contain_text(f"Last seen in the kitchen on day {row['last_seen']['day']}.")

    # Its timeline: the looks into the kitchen that did not see it, and the list naming it.
    history_button = cereal.locator("[data-testid=item-history-button]")
    history_button.click()
    expect(history_button).to_have_attribute("aria-expanded", "true")
    timeline = cereal.locator("[data-testid=item-history]")
    expect(timeline.locator("table")).to_be_visible()
    rows = timeline.locator("tbody tr")
    expect(rows.filter(has_text="Not seen").filter(has_text="kitchen").first).to_be_visible()
    expect(rows.filter(has_text="Put on the list").first).to_be_visible()

    # The user's own list: what the robot would add, and the item it does not know.
    page.fill("#user-list-text", "milk\nbread")
    press(page, "#user-list-submit")
    result = page.locator("#user-list-result")
    expect(result).to_be_visible()
    to_buy = demo.api("GET", "/api/report", token=False)["missing"]
    adds = sorted(set(to_buy) - {"milk"})
    expect(result.locator("[data-testid=user-list-adds] li")).to_have_text(adds, ignore_case=True)
    expect(result.locator("[data-testid=user-list-unknown] li")).to_have_text(["bread"])
    expect(page.locator("#user-list-error")).to_be_hidden()

    # After shopping: the confirm step, then an empty list.
    page.click("#reset-button")
    dialog = page.locator("#reset-dialog")
    expect(dialog).to_be_visible()
    expect(page.locator("#reset-cancel")).to_be_focused()  # the safe choice first
    press(page, "#reset-confirm")
    expect(dialog).to_be_hidden()
    expect(page.locator("#reset-result")).to_contain_text("The list is empty.")
    expect(page.locator("#list-to-buy li")).to_have_count(0)
    expect(page.locator("#list-to-buy-empty")).to_have_text("Nothing to buy.")
    expect(page.locator("#list-summary")).to_have_text("The robot thinks you have everything.")
    expect(page.locator("#status-list-day")).to_have_text("There is no list at the moment.")
    assert demo.status()["list"]["missing"] == []

    # All of it offline: nothing asked of any other server, and no script error.
    assert outside == [], f"the page asked other servers: {outside}"
    assert errors == [], f"the page's script failed: {errors}"
    page.close()


# -- a database, as ctxmem run patrols it -----------------------------------------------------


def test_database_teach_photos_learn_patrol_list_reset(browser: Any, database: Server) -> None:
    """Teach two places from photos, learn, let a patrol (another writer of the database)
    record days: the missing item comes on the page by itself; compare a list; reset."""
    from ctxmem.encoding import Detection
    from ctxmem.runtime import GroceryReminder

    page = open_page(browser, database)
    expect(page.locator("#demo-controls")).to_be_hidden()
    expect(page.locator("#status-day")).to_have_text("The robot has not started its rounds yet.")
    expect(page.locator("#list-to-buy-empty")).to_contain_text("No list yet")

    # The perceiver sees milk in a red photo and an apple in any other.
    for place, colour in (("kitchen", (200, 30, 30)), ("office", (30, 30, 200))):
        for n in (1, 2):
            page.fill("#teach-place-input", place)
            page.set_input_files("#upload-photo", files=[picture(colour)])
            expect(page.locator("#upload-photo-name")).to_contain_text("Chosen: place.png")
            press(page, "#upload-photo-button")
            seen = "milk" if place == "kitchen" else "apple"
            expect(page.locator("#teach-result")).to_have_text(
                f"Picture saved for the {place} ({n} picture{'s' if n > 1 else ''} of it now). "
                f"The robot saw: {seen}."
            )
            expect(page.locator("#upload-photo-name")).to_have_text("No photo chosen.")
    # A file that is no photo is refused in words, and nothing is taught.
    page.fill("#teach-place-input", "kitchen")
    page.set_input_files(
        "#upload-photo",
        files=[{"name": "notes.png", "mimeType": "image/png", "buffer": b"not a picture"}],
    )
    press(page, "#upload-photo-button")
    expect(page.locator("#teach-error")).to_contain_text("The photo cannot be read")
    expect(page.locator("#teach-result")).to_be_hidden()
    assert database.status()["contexts"]["views"] == {"kitchen": 2, "office": 2}

    press(page, "#learn-button")
    expect(page.locator("#learn-result")).to_have_text(
        "The robot learned 2 places: kitchen and office. It knows 2 items."
    )
    expect(page.locator("#learn-state")).to_contain_text("The robot knows the places")

    # A patrol: the milk is seen on day 1, then no longer.
    db = database.status()["database"]
    with GroceryReminder.open(db) as patrol:
        for day in range(1, 5):
            patrol.observe([Detection("milk")] if day == 1 else [], "kitchen", day)
            patrol.observe([Detection("apple")], "office", day)
            report = patrol.end_day(day)
    assert report is not None and list(report.missing) == ["milk"]

    milk = item(page, "milk")
    expect(milk).to_be_visible()  # the page hears of it by itself
    expect(page.locator("#status-day")).to_have_text("Today is day 4.")
    expect(milk.locator("[data-testid=item-name]")).to_have_text("Milk")
    expect(milk.locator("[data-testid=item-explanation]")).to_contain_text(
        "Usually in the kitchen."
    )
    announced(page, "New on the list: milk.")

    page.fill("#user-list-text", "apple\nbread")
    press(page, "#user-list-submit")
    expect(page.locator("[data-testid=user-list-adds] li")).to_have_text(["milk"])
    expect(page.locator("[data-testid=user-list-unknown] li")).to_have_text(["bread"])

    # The same from a text file: the milk on it, the robot adds nothing.
    page.set_input_files(
        "#user-list-file",
        files=[{"name": "list.txt", "mimeType": "text/plain", "buffer": b"bread\nmilk\n"}],
    )
    expect(page.locator("#user-list-file-name")).to_contain_text("Chosen: list.txt.")
    press(page, "#user-list-submit")
    expect(page.locator("#user-list-result")).to_contain_text("The robot would add nothing")
    expect(page.locator("[data-testid=user-list-adds]")).to_have_count(0)
    expect(page.locator("[data-testid=user-list-unknown] li")).to_have_text(["bread"])
    expect(page.locator("#user-list-file-name")).to_have_text("No file chosen.")

    page.click("#reset-button")
    press(page, "#reset-confirm")
    expect(page.locator("#list-to-buy li")).to_have_count(0)
    expect(page.locator("#list-summary")).to_have_text("The robot thinks you have everything.")
    assert database.status()["list"]["missing"] == []
    page.close()


def test_database_without_robot_switches_the_robot_buttons_off(
    browser: Any, database: Server
) -> None:
    page = open_page(browser, database)
    note = page.locator("#robot-disabled-note")
    expect(note).to_be_visible()
    expect(note).to_contain_text("No robot is connected, so these buttons are switched off.")
    for selector in (
        "#goto-select",
        "#goto-button",
        "#drive-forward",
        "#drive-back",
        "#drive-left",
        "#drive-right",
        "#stop-button",
        "#teach-button",
    ):
        expect(page.locator(selector)).to_be_disabled()
    # Visibly off, not only for a screen reader: a dashed border that working buttons lack.
    style = "(el) => getComputedStyle(el).borderTopStyle"
    assert page.locator("#goto-button").evaluate(style) == "dashed"
    assert page.locator("#learn-button").evaluate(style) != "dashed"
    expect(page.locator("#teach-camera-note")).to_have_text(
        "There is no robot camera connected: use a photo instead."
    )
    expect(page.locator("#camera-empty")).to_have_text(
        "No picture: no robot camera is connected to this page."
    )
    page.close()


# -- the robot's buttons and the access code --------------------------------------------------


def robot_at(server: Server) -> Any:
    return server.status()["robot"]["at"]


def test_manual_control_with_and_without_the_access_code(browser: Any, demo: Server) -> None:
    # With the code from the printed address: go, drive a little, stop.
    page = open_page(browser, demo)
    expect(page).to_have_url(demo.url + "/")  # the code is dropped from the address bar
    expect(page.locator("#robot-token-note")).to_be_hidden()
    expect(page.locator("#robot-disabled-note")).to_be_hidden()
    page.select_option("#goto-select", "home_office")
    press(page, "#goto-button")
    expect(page.locator("#robot-result")).to_have_text("The robot arrived in the home office.")
    expect(page.locator("#robot-state")).to_have_text("The robot is in the home office.")
    expect(page.locator("#camera-caption")).to_contain_text("home office")
    assert robot_at(demo) == "home_office"

    press(page, "#drive-forward")
    expect(page.locator("#robot-result")).to_have_text("Moved forward. The robot has stopped.")
    assert demo.status()["robot"]["linear"] in (0, 0.0, None)
    page.click("#stop-button")
    expect(page.locator("#robot-result")).to_have_text("The robot has stopped.")
    expect(page.locator("#robot-error")).to_be_hidden()
    page.close()

    # Without it (a new tab, opened without ?token=): the page asks and the robot stays.
    page = open_page(browser, demo, token=False)
    expect(page.locator("#robot-token-note")).to_be_visible()
    page.select_option("#goto-select", "kitchen")
    press(page, "#goto-button")
    expect(page.locator("#robot-error")).to_have_text(
        "This needs the access code printed by ctxmem serve."
    )
    panel = page.locator("#token-panel")
    expect(panel).to_be_visible()
    expect(page.locator("#token-field")).to_be_focused()
    assert robot_at(demo) == "home_office"
    page.click("#stop-button")
    expect(page.locator("#robot-error")).to_have_text(
        "This needs the access code printed by ctxmem serve."
    )

    # A wrong code is refused just the same.
    page.fill("#token-field", "not-the-code-at-all")
    page.click("#token-save")
    expect(panel).to_be_hidden()
    press(page, "#goto-button")
    expect(panel).to_be_visible()
    expect(page.locator("#robot-error")).to_be_visible()
    assert robot_at(demo) == "home_office"

    # The printed code pasted in: the robot moves.
    page.fill("#token-field", demo.token)
    page.click("#token-save")
    expect(panel).to_be_hidden()
    announced(page, "Access code saved.")
    expect(page.locator("#robot-token-note")).to_be_hidden()
    press(page, "#goto-button")
    expect(page.locator("#robot-result")).to_have_text("The robot arrived in the kitchen.")
    expect(page.locator("#robot-error")).to_be_hidden()
    assert robot_at(demo) == "kitchen"
    page.close()


# -- the screenshot of the docs ---------------------------------------------------------------


def test_screenshot_script_writes_the_main_screen(browser: Any, tmp_path: Path) -> None:
    from PIL import Image

    path = REPO / "benchmarks" / "gui_screenshot.py"
    spec = importlib.util.spec_from_file_location("gui_screenshot", path)
    assert spec is not None and spec.loader is not None
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    out = tmp_path / "gui.png"
    assert script.main(["--out", str(out), "--days", "2"], browser=browser) == 0
    with Image.open(out) as image:
        assert image.format == "PNG"
        assert image.size == (1280, 800)
        # Not a blank page: the picture has many colours (text, the camera view, buttons).
        assert len(image.convert("RGB").getcolors(maxcolors=1_000_000) or ()) > 50
