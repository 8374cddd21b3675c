"""The GUI's page for people with poor sight or no mouse: axe-core finds nothing serious or
critical in any of its states, and the keyboard alone reaches and works every control, with
the focus always visible.
"""

from __future__ import annotations

import shutil
from typing import Any

import pytest
from tests.gui.browser import (
    INSTALL_CHROMIUM,
    INSTALL_PLAYWRIGHT,
    Server,
    axe_violations,
    describe,
    serious_violations,
    serve,
)

if shutil.which("chromium") is None:
    pytest.skip(INSTALL_CHROMIUM, allow_module_level=True)
sync_api = pytest.importorskip("playwright.sync_api", reason=INSTALL_PLAYWRIGHT)
pytest.importorskip(
    "axe_playwright_python",
    reason="the accessibility tests need axe-core: pip install -e '.[gui,test]'",
)
expect = sync_api.expect
expect.set_options(timeout=20_000)  # a generous ceiling for each wait, never a sleep

# The main controls, in the order Tab should reach them: the simulated home's buttons at the
# top, then the left column (teach, learn, the user's list, reset), the manual control in the
# middle, and the list's own buttons on the right. (The simulated home has no perception for
# photos: its photo controls are switched off, so Tab passes them by.)
TAB_ORDER = [
    "demo-next-visit",
    "demo-next-day",
    "teach-place-input",
    "teach-button",
    "learn-button",
    "show-list-button",
    "user-list-text",
    "user-list-file",
    "user-list-submit",
    "reset-button",
    "goto-select",
    "goto-button",
    "drive-forward",
    "drive-left",
    "drive-right",
    "drive-back",
    "stop-button",
    "item-history-button",
]
FOCUSED = """() => {
  const e = document.activeElement;
  const style = getComputedStyle(e);
  return {
    id: e.id || e.dataset.testid || e.tagName.toLowerCase(),
    outline: style.outlineStyle,
    outlineWidth: parseFloat(style.outlineWidth) || 0,
    shadow: style.boxShadow,
  };
}"""


def open_page(browser: Any, server: Server, *, token: bool = True) -> Any:
    page = browser.new_page()
    page.goto(server.url + ("/?token=" + server.token if token else "/"))
    expect(page.locator("#status-day")).not_to_have_text("Loading…")
    return page


def no_serious_violations(page: Any, state: str) -> None:
    serious, everything = serious_violations(page)
    assert not serious, f"axe-core, {state}: serious or critical violations. All:\n{everything}"


def focused(page: Any) -> dict[str, Any]:
    info: dict[str, Any] = page.evaluate(FOCUSED)
    return info


def tab_to(page: Any, target: str, *, backwards: bool = False, limit: int = 60) -> None:
    """Press Tab (or Shift+Tab) until the element with id ``target`` has the focus."""
    for _ in range(limit):
        page.keyboard.press("Shift+Tab" if backwards else "Tab")
        if focused(page)["id"] == target:
            return
    pytest.fail(f"{limit} presses of Tab never reached #{target}")


def wait_done(page: Any, selector: str) -> None:
    expect(page.locator(selector)).not_to_have_attribute("aria-busy", "true")


# -- axe-core ---------------------------------------------------------------------------------


def test_axe_finds_nothing_serious_in_the_demo(browser: Any, demo: Server) -> None:
    page = open_page(browser, demo)
    no_serious_violations(page, "after load")

    for day in (1, 2):
        page.click("#demo-next-day")
        expect(page.locator("#demo-result")).to_contain_text(f"Day {day} is over")
        wait_done(page, "#demo-next-day")
    expect(page.locator("#list-to-buy li").first).to_be_visible()
    page.locator("[data-testid=item-history-button]").first.click()
    expect(page.locator("[data-testid=item-history] table").first).to_be_visible()
    page.fill("#user-list-text", "milk\nbread")
    page.click("#user-list-submit")
    expect(page.locator("[data-testid=user-list-unknown]")).to_be_visible()
    no_serious_violations(page, "with the list, a timeline and the user's list compared")

    page.click("#reset-button")
    expect(page.locator("#reset-dialog")).to_be_visible()
    no_serious_violations(page, "with the reset confirmation open")
    page.click("#reset-cancel")

    page.set_viewport_size({"width": 768, "height": 1024})
    no_serious_violations(page, "on a tablet (768 px wide)")
    page.close()

    page = open_page(browser, demo, token=False)
    page.click("#goto-button")
    expect(page.locator("#token-panel")).to_be_visible()
    no_serious_violations(page, "asking for the access code")
    page.close()


def test_axe_finds_nothing_serious_without_a_robot(browser: Any, tmp_path: Any) -> None:
    with serve("--db", str(tmp_path / "home.db")) as server:
        page = open_page(browser, server)
        expect(page.locator("#robot-disabled-note")).to_be_visible()
        no_serious_violations(page, "a new database, no robot (its buttons switched off)")
        page.close()


def test_contrast_is_7_to_1_and_the_type_large(browser: Any, demo: Server) -> None:
    """The page's promise to older eyes: WCAG AAA contrast (axe-core's enhanced contrast
    rule), type of 20 px or more, every control 48 px tall or more, three columns on a
    desktop and one on a tablet, never wider than the screen."""
    demo.api("POST", "/api/demo/next-day")
    demo.api("POST", "/api/demo/next-day")  # an item on the list
    page = open_page(browser, demo)
    expect(page.locator("#list-to-buy li").first).to_be_visible()
    page.locator("[data-testid=item-history-button]").first.click()
    expect(page.locator("[data-testid=item-history] table").first).to_be_visible()
    everything = axe_violations(page, ["wcag2a", "wcag2aa", "wcag2aaa", "best-practice"])
    contrast = [v for v in everything if v["id"] == "color-contrast-enhanced"]
    assert not contrast, f"below 7:1. All violations:\n{describe(everything)}"

    assert page.evaluate("parseFloat(getComputedStyle(document.body).fontSize)") >= 20
    small = page.evaluate(
        """() => [...document.querySelectorAll('button, select, input, textarea, a')]
          .filter((e) => e.getClientRects().length && !e.closest('nav'))
          .map((e) => [e.id || e.dataset.testid || e.textContent.trim(),
                       e.getBoundingClientRect().height])
          .filter(([, height]) => height < 48)"""
    )
    assert small == [], f"controls under 48 px tall: {small}"

    boxes = """() => ['actions', 'camera', 'list'].map((id) => {
      const r = document.getElementById(id).getBoundingClientRect();
      return { x: r.x, y: r.y, right: r.right, bottom: r.bottom };
    })"""
    actions, camera, listed = page.evaluate(boxes)
    assert actions["right"] <= camera["x"] and camera["right"] <= listed["x"]  # side by side
    page.set_viewport_size({"width": 768, "height": 1024})
    page.wait_for_function("document.getElementById('camera').getBoundingClientRect().x < 100")
    actions, camera, listed = page.evaluate(boxes)
    assert actions["bottom"] <= camera["y"] and camera["bottom"] <= listed["y"]  # stacked
    assert page.evaluate("document.documentElement.scrollWidth") <= 768
    page.close()


# -- the keyboard alone ------------------------------------------------------------------------


def test_tab_reaches_every_control_in_order_with_the_focus_visible(
    browser: Any, demo: Server
) -> None:
    demo.api("POST", "/api/demo/next-day")
    demo.api("POST", "/api/demo/next-day")  # an item on the list, with its button
    page = open_page(browser, demo)
    expect(page.locator("[data-testid=item-history-button]").first).to_be_visible()

    reached: list[str] = []
    for _ in range(80):
        page.keyboard.press("Tab")
        now = focused(page)
        if now["id"] == "body":  # past the last control
            break
        visible = (now["outline"] != "none" and now["outlineWidth"] > 0) or now["shadow"] != "none"
        assert visible, f"the focus on #{now['id']} is not visible: {now}"
        reached.append(now["id"])
    order = [name for name in reached if name in TAB_ORDER]
    firsts = list(dict.fromkeys(order))
    assert firsts == TAB_ORDER, f"Tab went {reached}"
    # the photo controls are off, and a sentence says why
    expect(page.locator("#upload-photo-button")).to_be_disabled()
    expect(page.locator("#upload-photo")).to_be_disabled()
    expect(page.locator("#teach-camera-note")).to_contain_text("Photos cannot be used here")
    page.close()


def test_the_keyboard_works_the_page(browser: Any, demo: Server) -> None:
    page = open_page(browser, demo)
    result = page.locator("#demo-result")

    # Enter and Space press a button.
    tab_to(page, "demo-next-day")
    page.keyboard.press("Enter")
    expect(result).to_contain_text("Day 1 is over")
    wait_done(page, "#demo-next-day")
    page.keyboard.press("Space")
    expect(result).to_contain_text("Day 2 is over")
    wait_done(page, "#demo-next-day")
    to_buy = demo.status()["list"]["missing"]
    assert to_buy, "the simulated home has an item to buy after two days"
    expect(page.locator("#list-to-buy li")).to_have_count(len(to_buy))

    # "Show my list" takes the focus to the list.
    tab_to(page, "show-list-button")
    page.keyboard.press("Enter")
    expect(page.locator("#list-title")).to_be_focused()

    # An item's timeline opens and closes with Enter.
    tab_to(page, "item-history-button")
    button = page.locator("[data-testid=item-history-button]").first
    expect(button).to_be_focused()
    page.keyboard.press("Enter")
    expect(button).to_have_attribute("aria-expanded", "true")
    expect(page.locator("[data-testid=item-history] table").first).to_be_visible()
    page.keyboard.press("Enter")
    expect(button).to_have_attribute("aria-expanded", "false")

    # The list redrawn meanwhile (news from the server) leaves the focus on that item.
    name = page.locator("#list-to-buy li").first.get_attribute("data-item")
    page.evaluate(
        """() => {
          window.listRedrawn = false;
          new MutationObserver(() => { window.listRedrawn = true; })
            .observe(document.getElementById('list-to-buy'), { childList: true });
        }"""
    )
    demo.api("POST", "/api/user-list", {"items": ["bread"]})  # recorded: the page refetches
    page.wait_for_function("window.listRedrawn === true", timeout=20_000)
    item_button = f'#list-to-buy li[data-item="{name}"] [data-testid=item-history-button]'
    expect(page.locator(item_button)).to_be_focused()

    # Escape closes the reset confirmation, keeping the list; the focus returns to its button.
    tab_to(page, "reset-button", backwards=True)
    page.keyboard.press("Enter")
    dialog = page.locator("#reset-dialog")
    expect(dialog).to_be_visible()
    expect(page.locator("#reset-cancel")).to_be_focused()
    page.keyboard.press("Escape")
    expect(dialog).to_be_hidden()
    expect(page.locator("#reset-button")).to_be_focused()
    assert demo.status()["list"]["missing"] == to_buy

    # ... and the keyboard confirms it too.
    page.keyboard.press("Enter")
    expect(dialog).to_be_visible()
    tab_to(page, "reset-confirm", backwards=True, limit=3)
    page.keyboard.press("Enter")
    expect(dialog).to_be_hidden()
    expect(page.locator("#reset-result")).to_contain_text("The list is empty.")
    expect(page.locator("#list-to-buy li")).to_have_count(0)
    assert demo.status()["list"]["missing"] == []
    page.close()


def test_the_keyboard_gives_the_access_code(browser: Any, demo: Server) -> None:
    page = open_page(browser, demo, token=False)
    start = demo.status()["robot"]["at"]
    tab_to(page, "goto-select")
    choice = page.locator("#goto-select")
    page.keyboard.press("Home")
    for _ in range(choice.locator("option").count()):
        if choice.input_value() != start:  # a place the robot is not in
            break
        page.keyboard.press("ArrowDown")
    place = choice.input_value()
    page.keyboard.press("Tab")
    expect(page.locator("#goto-button")).to_be_focused()
    page.keyboard.press("Enter")
    expect(page.locator("#token-panel")).to_be_visible()
    assert demo.status()["robot"]["at"] != place
    page.keyboard.press("Escape")  # nothing happens to the panel: its field keeps the focus
    expect(page.locator("#token-field")).to_be_focused()
    page.keyboard.press("Tab")  # "Use this code", then "Not now" closes the panel
    page.keyboard.press("Tab")
    expect(page.locator("#token-cancel")).to_be_focused()
    page.keyboard.press("Enter")
    expect(page.locator("#token-panel")).to_be_hidden()
    expect(page.locator("#goto-button")).to_be_focused()  # back where the user was
    assert demo.status()["robot"]["at"] != place
    page.keyboard.press("Enter")
    expect(page.locator("#token-panel")).to_be_visible()
    expect(page.locator("#token-field")).to_be_focused()
    page.keyboard.type(demo.token)
    page.keyboard.press("Enter")
    expect(page.locator("#token-panel")).to_be_hidden()
    expect(page.locator("#goto-button")).to_be_focused()
    page.keyboard.press("Enter")
    expect(page.locator("#robot-result")).to_contain_text("The robot arrived in")
    assert demo.status()["robot"]["at"] == place
    page.close()
