/* Grocery helper: the page of `ctxmem serve`.
 *
 * Plain JavaScript (ES2020), no framework, no build step, no request outside the page's own
 * server: it talks only to the REST API of ctxmem serve (fetch + EventSource).
 *
 * Hooks for browser tests (ids unless said otherwise):
 *   status-day            today's day ("Today is day 3.")
 *   status-list-day       when the list was last made
 *   demo-controls         the simulated-home banner (demo only): demo-note (the line saying
 *                         it is simulated), demo-state, demo-next-visit, demo-next-day,
 *                         demo-result, demo-error
 *   live-region           role=status, aria-live=polite: every announcement of the page
 *   token-panel           shown after a 401; token-field (input), token-save (button),
 *                         token-cancel (hides the panel), token-error
 *   teach-place-input     name of the place to teach (datalist teach-place-suggestions)
 *   teach-button          take a picture from the robot's camera and teach it
 *   teach-camera-note     why teach-button is off (no camera)
 *   upload-photo          file input for a photo (upload-photo-name: which one is chosen);
 *                         upload-photo-button teaches from it
 *   teach-result, teach-error
 *   learn-button, learn-state, learn-result, learn-error
 *   show-list-button      moves the focus to the list (list-title)
 *   user-list-text        textarea, one item a line (the demo puts its household's list in it);
 *                         user-list-known (the items the robot knows); user-list-file
 *                         (user-list-file-name: which file is chosen)
 *   user-list-submit      compare; user-list-result (what the robot would add, unknown items),
 *                         user-list-error
 *   reset-button          opens reset-dialog; reset-confirm / reset-cancel; reset-result,
 *                         reset-error
 *   camera-img            the camera picture; camera-empty (no picture yet); camera-caption
 *   manual-control        the manual control card; robot-disabled-note (why it is off);
 *                         robot-token-note (no access code yet);
 *                         robot-state; goto-select, goto-button; drive-forward, drive-back,
 *                         drive-left, drive-right (drive-off-note when the robot cannot be
 *                         driven by hand); stop-button; robot-result, robot-error
 *   list-title            heading of the list (focus target)
 *   list-summary          one sentence: how many items to buy / to fetch
 *   list-to-buy           <ul> of the items to buy; list-to-buy-empty when none
 *   list-in-storage       <ul> of the items with a spare at home; list-in-storage-empty;
 *                         both inside in-storage-part, hidden in a home with no storage place
 *   each item             <li class="item" data-item="RAW NAME" data-testid="item">, holding
 *                         [data-testid=item-name], [data-testid=item-explanation] (the "why"),
 *                         [data-testid=item-history-button] and [data-testid=item-history]
 *   list-error
 */
"use strict";

// -- settings ------------------------------------------------------------------------------

const CAMERA_REFRESH_MS = 2000; // the camera picture is reloaded this often
const CAMERA_MISSING_EVERY = 5; // ... but only every 5th time while there is none
const POLL_MS = 3000; // when the event stream fails, /api/status is polled this often
const NUDGE_MS = 1000; // one press of a drive arrow moves the robot this long
const NUDGE_LINEAR = 0.25; // m/s forward or back
const NUDGE_ANGULAR = 0.6; // rad/s when turning
const HISTORY_SHOWN = 20; // an item's timeline shows its last this-many events
const ANNOUNCE_JOIN_MS = 1500; // announcements this close together are read as one
const PHOTO_LIMIT = 10 * 1024 * 1024; // the server takes photos up to 10 MiB
const LIST_LIMIT = 64 * 1024; // and list files up to 64 KiB
const TOKEN_KEY = "ctxmem.token";

const state = {
  token: null, // the access code (sessionStorage)
  status: null, // the last /api/status
  report: null, // the last /api/report
  listNames: null, // names on the list at the last render (to announce changes)
  lastView: null, // the last `view` event: {day, context, labels}
  events: null, // the EventSource, or null
  pollTimer: null,
  nudgeTimer: null,
  refreshing: false,
  refreshAgain: false,
  announced: "", // the live region's last text, and when it was set
  announcedAt: 0,
  announceTimer: null,
  userListFilled: false, // the demo's own list was put in the textarea once
  cameraMissing: false, // the last camera request found no picture
  cameraTicks: 0,
};

const $ = (id) => document.getElementById(id);

// -- words ---------------------------------------------------------------------------------

/** A name as people write it: "storage_space" -> "storage space". */
function humanise(name) {
  return String(name).replace(/[_-]+/g, " ").replace(/\s+/g, " ").trim();
}

/** An item's name as a heading: "cereal_box" -> "Cereal box". */
function itemTitle(name) {
  const words = humanise(name);
  return words.charAt(0).toUpperCase() + words.slice(1);
}

/** A place with its article where it reads better: "kitchen" -> "the kitchen". */
function thePlace(name) {
  const words = humanise(name);
  // Names with a capital ("Anna's room") or an article already read well alone.
  if (/^(the|a|an|my|our)\s/i.test(words) || /[A-Z]/.test(words.charAt(0)) || /'s\b/.test(words)) {
    return words;
  }
  return "the " + words;
}

/** "a", "a and b", "a, b and c" (joiner "and" or "or"). */
function joinWords(words, joiner = "and") {
  const list = Array.from(words);
  if (list.length <= 1) return list.join("");
  return list.slice(0, -1).join(", ") + " " + joiner + " " + list[list.length - 1];
}

function plural(n, one, many) {
  return n === 1 ? `1 ${one}` : `${n} ${many}`;
}

/** A chance that an item is gone, in words: 0.82 -> "Very likely gone (82%)". */
function chanceWords(p) {
  const percent = p >= 1 ? 100 : Math.min(99, Math.round(p * 100));
  let words = "Maybe gone";
  if (p >= 0.95) words = "Almost certainly gone";
  else if (p >= 0.75) words = "Very likely gone";
  else if (p >= 0.5) words = "Probably gone";
  return `${words} (${percent}%)`;
}

/** The "why" of one item of /api/report, as sentences. */
function explainItem(item) {
  const why = item.explanation || {};
  const parts = [];
  if (item.to_do === "check") {
    parts.push(item.last_checked === null || item.last_checked === undefined
      ? "Not checked yet since the last shopping."
      : `Not checked since day ${item.last_checked}.`);
  }
  if (item.probability !== null && item.probability !== undefined) {
    parts.push(chanceWords(item.probability) + ".");
  } else {
    parts.push(notSeenSentence(why));
  }
  const last = item.last_seen || why.last_seen;
  if (last && last.context !== undefined) {
    parts.push(`Last seen in ${thePlace(last.context)} on day ${last.day}.`);
  } else {
    parts.push("The robot has not seen it on its rounds.");
  }
  const expected = item.expected_in || why.expected_in || [];
  if (expected.length) {
    parts.push(`Usually in ${joinWords(expected.map(thePlace), "or")}.`);
  }
  const spare = item.spare_in || why.spare_in;
  if (spare) {
    parts.push(`A spare is in ${thePlace(spare)}.`);
  } else if (item.in_storage) {
    parts.push("A spare is in storage.");
  }
  return parts.join(" ");
}

/** For an item without a probability: how often the robot looked where it belongs. */
function notSeenSentence(why) {
  const visits = why.visits_to_expected;
  const since = Array.isArray(why.window) ? why.window[0] : null;
  if (typeof visits === "number" && visits > 0 && since !== null) {
    return `Missing from its usual place: not seen in ${plural(visits, "look", "looks")} ` +
      `there since day ${since}.`;
  }
  return "Missing from its usual place.";
}

// -- talking to the server -----------------------------------------------------------------

class ApiError extends Error {
  constructor(status, code, detail) {
    super(detail);
    this.status = status;
    this.code = code;
    this.detail = detail;
  }
}

// What the API's parameters are, in the words of the page.
const PARAMETER_WORDS = {
  name: "The name", context: "The place", linear: "The speed", angular: "The turning speed",
  items: "The list", user_list: "The list", image: "The photo", file: "The file",
};

/**
 * The server writes refusals as "The 'x' parameter of POST /api/... must be C. Got V
 * instead." Say that without the parameter and the address: "The place must be C; it was V."
 * Any other message is kept as it is.
 */
const REFUSAL = new RegExp(
  "^The '([^']+)' (?:parameter|option|field) of .+? " + // the parameter and the address
  "must be ([\\s\\S]+?)\\. " + // what it must be
  "Got ([\\s\\S]+?) instead\\.?$", // what it was
);

function plainDetail(detail) {
  const match = REFUSAL.exec(detail);
  if (!match) return detail;
  const subject = PARAMETER_WORDS[match[1]] || "This";
  return `${subject} must be ${match[2]}; it was ${match[3]}.`;
}

/** Plain words for an error without a usable detail. */
function fallbackDetail(status) {
  if (status === 401) return "This needs the access code printed by ctxmem serve.";
  if (status === 413) return "That file is too large.";
  if (status === 503) return "There is no robot or camera connected.";
  return `The server could not do this (error ${status}).`;
}

/**
 * Call the API. `options.json` is sent as JSON, `options.body` as is (FormData or text).
 * Returns the decoded JSON; throws ApiError with the server's `detail` in plain words.
 */
async function api(method, path, options = {}) {
  const headers = { Accept: "application/json" };
  let body = options.body;
  if (options.json !== undefined) {
    headers["Content-Type"] = "application/json";
    body = JSON.stringify(options.json);
  } else if (typeof body === "string") {
    headers["Content-Type"] = "text/plain; charset=utf-8";
  }
  if (method !== "GET" && state.token) {
    headers.Authorization = "Bearer " + state.token;
  }
  let response;
  try {
    response = await fetch(path, { method, headers, body, cache: "no-store" });
  } catch (e) {
    throw new ApiError(0, "network",
      "The page cannot reach ctxmem serve. Check that it is still running.");
  }
  let data = null;
  try {
    data = await response.json();
  } catch (e) {
    data = null;
  }
  if (!response.ok) {
    // A 401 always gets the page's own sentence: the user needs to know where the code is.
    const detail = response.status !== 401 && data && typeof data.detail === "string" &&
      data.detail ? plainDetail(data.detail) : fallbackDetail(response.status);
    throw new ApiError(response.status, data && data.error, detail);
  }
  return data;
}

// -- the access code -----------------------------------------------------------------------

/** Take `?token=` from the address once, drop it from the address bar, keep it for the tab. */
function readToken() {
  const url = new URL(window.location.href);
  const fromUrl = url.searchParams.get("token");
  if (fromUrl) {
    saveToken(fromUrl);
    url.searchParams.delete("token");
    history.replaceState(history.state, "", url.pathname + url.search + url.hash);
  } else {
    try {
      state.token = sessionStorage.getItem(TOKEN_KEY);
    } catch (e) {
      state.token = null; // storage blocked: the code lives only as long as the page
    }
  }
}

function saveToken(token) {
  state.token = token.trim() || null;
  try {
    if (state.token) sessionStorage.setItem(TOKEN_KEY, state.token);
    else sessionStorage.removeItem(TOKEN_KEY);
  } catch (e) {
    // Storage blocked: keep the code in memory only.
  }
}

let tokenAskedBy = null; // the control that had the focus when the code was asked for

function askForToken() {
  const panel = $("token-panel");
  const wasHidden = panel.hidden;
  panel.hidden = false;
  $("token-error").hidden = true;
  if (wasHidden) {
    tokenAskedBy = document.activeElement;
    $("token-field").focus();
  }
}

/** Hide the access-code panel; the focus goes back to the button that needed the code. */
function closeTokenPanel() {
  $("token-panel").hidden = true;
  const back = tokenAskedBy;
  tokenAskedBy = null;
  if (back && back !== document.body && document.contains(back) && !back.disabled) back.focus();
}

function onTokenSubmit(event) {
  event.preventDefault();
  const value = $("token-field").value.trim();
  if (!value) {
    showText("token-error", "Paste the access code first.");
    return;
  }
  saveToken(value);
  $("token-field").value = "";
  applyRobotAvailability();
  closeTokenPanel();
  announce("Access code saved. Please press the button again.");
}

// -- messages ------------------------------------------------------------------------------

/**
 * Say `text` in the live region (screen readers read it out; everyone sees it). Messages
 * that come together (an action's result, then the list change it caused) are joined, so
 * the second does not cut the first off.
 */
function announce(text) {
  const region = $("live-region");
  const now = Date.now();
  const join = now - state.announcedAt < ANNOUNCE_JOIN_MS && state.announced &&
    !state.announced.endsWith(text);
  const joined = join ? state.announced + " " + text : text;
  state.announced = joined;
  if (!join) state.announcedAt = now; // a joined message does not prolong the window
  window.clearTimeout(state.announceTimer);
  // Clearing first makes the same message be announced again.
  region.textContent = "";
  state.announceTimer = window.setTimeout(() => {
    region.textContent = joined;
  }, 50);
}

function showText(id, text) {
  const element = $(id);
  element.textContent = text;
  element.hidden = false;
}

function hide(...ids) {
  for (const id of ids) $(id).hidden = true;
}

/** Show what went wrong next to the control (`area`-error) and announce it. */
function showError(area, error) {
  const detail = error instanceof ApiError ? error.detail : String(error.message || error);
  hide(area + "-result");
  showText(area + "-error", detail);
  announce("Problem: " + detail);
  if (error instanceof ApiError && error.status === 401) askForToken();
}

function showResult(area, text) {
  hide(area + "-error");
  showText(area + "-result", text);
  announce(text);
}

/**
 * Run `action` for a button press: while it runs the button is busy and ignores presses
 * (so one press is one request), its area's old messages go, and an error is shown next to
 * it. The button is not `disabled` meanwhile: that would throw the keyboard focus off it.
 */
async function press(button, area, action) {
  if (button.getAttribute("aria-busy") === "true") return;
  button.setAttribute("aria-busy", "true");
  button.setAttribute("aria-disabled", "true");
  hide(area + "-error");
  try {
    await action();
  } catch (error) {
    showError(area, error);
  } finally {
    button.removeAttribute("aria-busy");
    button.removeAttribute("aria-disabled");
  }
}

// -- status and list -----------------------------------------------------------------------

/** Fetch /api/status and /api/report and show them (one refresh at a time). */
async function refresh() {
  if (state.refreshing) {
    state.refreshAgain = true;
    return;
  }
  state.refreshing = true;
  try {
    do {
      state.refreshAgain = false;
      const [status, report] = await Promise.all([
        api("GET", "/api/status"),
        api("GET", "/api/report"),
      ]);
      state.status = status;
      state.report = report;
      renderStatus(status);
      renderList(status, report);
      hide("list-error");
      $("connection-note").hidden = true;
    } while (state.refreshAgain);
  } catch (error) {
    const detail = error instanceof ApiError ? error.detail : String(error);
    showText("list-error", detail);
  } finally {
    state.refreshing = false;
  }
}

function renderStatus(status) {
  $("status-day").textContent = status.day === null || status.day === undefined
    ? "The robot has not started its rounds yet." : `Today is day ${status.day}.`;
  const listDay = status.list ? status.list.day : null;
  let listText = `The list was last made at the end of day ${listDay}.`;
  if (listDay === null || listDay === undefined) {
    // Days went by yet there is no list: most often it was emptied after shopping (which
    // also forgets the last closed day, so today's day tells whether the rounds started).
    const started = [status.last_closed_day, status.day].some((d) => d !== null && d !== undefined);
    listText = started ? "There is no list at the moment." : "No list made yet.";
  }
  $("status-list-day").textContent = listText;
  renderDemo(status);
  renderPlaces(status);
  renderKnownItems(status);
  renderRobot(status);
}

function renderDemo(status) {
  const demo = status.mode === "demo";
  $("demo-controls").hidden = !demo;
  if (demo && status.demo) {
    const d = status.demo;
    // The simulated calendar counts days within a week; the header counts all days.
    const ofWeek = d.days_per_week ? ` of ${d.days_per_week}` : "";
    const visits = d.visits_per_day
      ? `${d.visits_today} of ${plural(d.visits_per_day, "visit", "visits")} done today`
      : `${plural(d.visits_today, "visit", "visits")} today`;
    const over = status.day !== null && status.day === status.last_closed_day;
    $("demo-state").textContent = over
      ? `Week ${d.week}, day ${d.day}${ofWeek} is over. The next visit starts a new day.`
      : `Week ${d.week}, day ${d.day}${ofWeek}: ${visits}.`;
  }
}

/** Under the user's list: the items the robot knows (so the spelling can match). */
function renderKnownItems(status) {
  const items = Array.isArray(status.items) ? status.items : [];
  const known = $("user-list-known");
  known.hidden = !items.length;
  known.textContent = "The robot knows: " + joinWords(items.map(humanise)) + ".";
  // In the simulated home, start with the made-up household's own list, once.
  const text = $("user-list-text");
  const demoList = status.demo && Array.isArray(status.demo.user_list) ? status.demo.user_list : [];
  if (!state.userListFilled && demoList.length && !text.value) {
    text.value = demoList.join("\n");
    state.userListFilled = true;
  }
}

/** All the place names the page knows: patrolled, storage and taught ones. */
function knownPlaces(status) {
  const contexts = status.contexts || {};
  const names = [...(contexts.patrolled || []), ...(contexts.storage || [])];
  for (const name of Object.keys(contexts.views || {})) {
    if (!names.includes(name)) names.push(name);
  }
  return names;
}

function renderPlaces(status) {
  const contexts = status.contexts || {};
  const places = knownPlaces(status);
  const datalist = $("teach-place-suggestions");
  datalist.replaceChildren(...places.map((name) => new Option(humanise(name), name)));

  const views = contexts.views || {};
  const taught = Object.keys(views).filter((name) => views[name] > 0);
  $("teach-places-known").textContent = taught.length
    ? "Taught so far: " + joinWords(taught.map(
      (name) => `${humanise(name)} (${plural(views[name], "picture", "pictures")})`)) + "."
    : "No place taught yet.";

  $("learn-state").textContent = status.learned
    ? "The robot knows the places. Learn again after teaching more pictures."
    : "Not learned yet. When every place has a few pictures, press the button.";

  renderGotoChoices(places);
}

function renderGotoChoices(places) {
  const select = $("goto-select");
  const chosen = select.value;
  const same = select.options.length === places.length &&
    places.every((name, i) => select.options[i].value === name);
  if (!same) {
    select.replaceChildren(...places.map((name) => new Option(humanise(name), name)));
    if (places.includes(chosen)) select.value = chosen;
  }
}

/** Names on the list, to tell what is new. */
function listNames(report) {
  return new Set((report.items || []).map((item) => item.name));
}

function renderList(status, report) {
  const items = report.items || [];
  const unchecked = items.filter((item) => item.to_do === "check");
  const toBuy = items.filter((item) => !item.in_storage && item.to_do !== "check");
  const inStorage = items.filter((item) => item.in_storage && item.to_do !== "check");
  fillItems("list-to-buy", toBuy);
  fillItems("list-in-storage", inStorage);
  fillItems("list-unchecked", unchecked);
  $("unchecked-part").hidden = !unchecked.length;
  $("list-to-buy-empty").hidden = toBuy.length > 0;
  $("list-in-storage-empty").hidden = inStorage.length > 0;
  // A home without a storage place has no spares to fetch: leave that part out.
  const storage = (status.contexts && status.contexts.storage) || [];
  $("in-storage-part").hidden = !storage.length && !inStorage.length;
  $("list-to-buy-empty").textContent = status.learned || items.length
    ? "Nothing to buy." : "No list yet: teach the places and let the robot learn them first.";
  $("list-summary").textContent = listSummary(toBuy.length, inStorage.length);
  announceListChanges(report);
}

function listSummary(buy, fetch) {
  if (!buy && !fetch) return "The robot thinks you have everything.";
  const parts = [];
  if (buy) parts.push(plural(buy, "item to buy", "items to buy"));
  if (fetch) parts.push(plural(fetch, "item to get from storage", "items to get from storage"));
  return joinWords(parts) + ".";
}

function announceListChanges(report) {
  const now = listNames(report);
  const before = state.listNames;
  state.listNames = now;
  if (before === null) return; // the first load is not news
  const added = [...now].filter((name) => !before.has(name)).map(humanise);
  const gone = [...before].filter((name) => !now.has(name)).map(humanise);
  const parts = [];
  if (added.length) parts.push(`New on the list: ${joinWords(added)}.`);
  if (gone.length) parts.push(`Off the list: ${joinWords(gone)}.`);
  if (parts.length) announce(parts.join(" "));
}

/** Replace the items of the <ul> `id`, keeping the timelines a user has opened. */
function fillItems(id, items) {
  const list = $(id);
  const open = new Set(
    [...list.querySelectorAll(".item-history:not([hidden])")].map(
      (el) => el.closest(".item").dataset.item),
  );
  // The keyboard focus on an item's button stays on that item's new button.
  const active = list.contains(document.activeElement) ? document.activeElement : null;
  const focused = active && active.closest(".item") ? active.closest(".item").dataset.item : null;
  list.replaceChildren(...items.map((item) => itemElement(item, open.has(item.name))));
  if (focused !== null) {
    const again = [...list.children].find((li) => li.dataset.item === focused);
    if (again) again.querySelector("[data-testid=item-history-button]").focus();
  }
}

let itemCounter = 0;

function itemElement(item, reopen) {
  const li = document.createElement("li");
  li.className = "item";
  li.dataset.item = item.name;
  li.dataset.testid = "item";

  const name = document.createElement("span");
  name.className = "item-name";
  name.dataset.testid = "item-name";
  name.textContent = itemTitle(item.name);

  const why = document.createElement("p");
  why.className = "item-why";
  why.dataset.testid = "item-explanation";
  why.textContent = explainItem(item);

  itemCounter += 1;
  const history = document.createElement("div");
  history.className = "item-history";
  history.id = "item-history-" + itemCounter;
  history.dataset.testid = "item-history";
  history.hidden = true;

  const button = document.createElement("button");
  button.type = "button";
  button.className = "button";
  button.dataset.testid = "item-history-button";
  button.setAttribute("aria-expanded", "false");
  button.setAttribute("aria-controls", history.id);
  // The visible words start the accessible name, so voice control finds the button by them.
  const which = document.createElement("span");
  which.className = "visually-hidden";
  which.textContent = ` of ${humanise(item.name)}`;
  button.append("What the robot saw", which);
  button.addEventListener("click", () => toggleHistory(button, history, item.name));

  li.append(name, why, button, history);
  if (reopen) toggleHistory(button, history, item.name);
  return li;
}

// -- an item's timeline --------------------------------------------------------------------

async function toggleHistory(button, box, name) {
  if (button.getAttribute("aria-expanded") === "true") {
    button.setAttribute("aria-expanded", "false");
    box.hidden = true;
    return;
  }
  button.setAttribute("aria-expanded", "true");
  box.hidden = false;
  box.textContent = "Loading…";
  try {
    const doc = await api("GET", "/api/items/" + encodeURIComponent(name));
    renderHistory(box, doc, name);
  } catch (error) {
    const detail = error instanceof ApiError ? error.detail : String(error);
    box.textContent = "Problem: " + detail;
  }
}

function renderHistory(box, doc, name) {
  const events = doc.events || [];
  if (!events.length) {
    box.textContent = "The robot has no record of it yet.";
    return;
  }
  const shown = events.slice(-HISTORY_SHOWN);
  // A table, not a nested list: each row is a day, a place and what happened.
  const table = document.createElement("table");
  const caption = document.createElement("caption");
  caption.textContent = events.length > shown.length
    ? `The last ${shown.length} of ${events.length} records, oldest first`
    : "What the robot recorded, oldest first";
  const head = document.createElement("tr");
  for (const title of ["Day", "Place", "What happened"]) {
    const th = document.createElement("th");
    th.scope = "col";
    th.textContent = title;
    head.append(th);
  }
  const thead = document.createElement("thead");
  thead.append(head);
  const tbody = document.createElement("tbody");
  for (const event of shown) tbody.append(historyRow(event, doc.item || name));
  table.append(caption, thead, tbody);
  box.replaceChildren(table);
}

/** One row of a timeline: a look into a place, or a list that named the item. */
function historyRow(event, name) {
  const payload = event.payload || {};
  let place = "";
  let what = humanise(event.kind);
  if (event.kind === "observe") {
    place = humanise(payload.context || "");
    if (event.saw_item) {
      const sure = detectionConfidence(payload.detections || [], name);
      what = "Seen" + (sure === null ? "" : ` (${Math.round(sure * 100)}% sure)`);
    } else {
      what = "Not seen";
    }
  } else if (event.kind === "end_day") {
    what = "Put on the list";
  }
  const row = document.createElement("tr");
  for (const text of [String(event.day ?? ""), place, what]) {
    const td = document.createElement("td");
    td.textContent = text;
    row.append(td);
  }
  return row;
}

function detectionConfidence(detections, name) {
  const key = String(name).trim().toLowerCase();
  let best = null;
  for (const d of detections) {
    if (String(d.label).trim().toLowerCase() === key && typeof d.confidence === "number") {
      best = best === null ? d.confidence : Math.max(best, d.confidence);
    }
  }
  return best;
}

// -- the camera ----------------------------------------------------------------------------

/** Load a fresh camera picture off-screen, then swap it in (no flicker). */
function refreshCamera() {
  const probe = new Image();
  probe.onload = () => {
    state.cameraMissing = false;
    const img = $("camera-img");
    img.src = probe.src;
    img.hidden = false;
    $("camera-empty").hidden = true;
  };
  probe.onerror = () => {
    // No picture yet (404) or the server is away: keep the last one if there was one.
    state.cameraMissing = true;
    if ($("camera-img").hidden) $("camera-empty").hidden = false;
  };
  probe.src = "/api/camera.jpg?t=" + Date.now();
}

/** The regular reload; while there is no picture at all, only every fifth time. */
function cameraTick() {
  state.cameraTicks += 1;
  if (!state.cameraMissing || state.cameraTicks % CAMERA_MISSING_EVERY === 0) refreshCamera();
}

function renderCameraCaption() {
  const view = state.lastView;
  const robot = state.status && state.status.robot;
  let caption = "";
  if (view && view.context) {
    const labels = (view.labels || []).map(humanise);
    caption = `In ${thePlace(view.context)}` +
      (view.day !== undefined && view.day !== null ? ` on day ${view.day}` : "") +
      (labels.length ? `. It sees: ${joinWords(labels)}.` : ". It sees nothing it knows.");
  } else if (robot && robot.at) {
    caption = `The robot is in ${thePlace(robot.at)}.`;
  }
  $("camera-caption").textContent = caption;
  $("camera-img").alt = caption
    ? "The robot's camera. " + caption
    : "The robot's camera, with the things it recognised marked.";
}

// -- the robot -----------------------------------------------------------------------------

const ROBOT_BUTTONS = [
  "goto-select", "goto-button", "drive-forward", "drive-back", "drive-left", "drive-right",
  "stop-button",
];

const DRIVE_BUTTONS = ["drive-forward", "drive-back", "drive-left", "drive-right"];

function robotCanMove() {
  const robot = state.status && state.status.robot;
  return Boolean(robot && robot.connected && robot.can_move);
}

function robotConnected() {
  const robot = state.status && state.status.robot;
  return Boolean(robot && robot.connected);
}

/** Switch the robot controls (and taking a picture) on or off, saying why when off. */
function applyRobotAvailability() {
  if (!state.status) return;
  const canMove = robotCanMove();
  const canDrive = canMove && state.status.robot.can_drive !== false;
  for (const id of ROBOT_BUTTONS) {
    const off = DRIVE_BUTTONS.includes(id) ? !canDrive : !canMove;
    $(id).disabled = off;
  }
  $("drive-off-note").hidden = !canMove || canDrive;
  $("robot-token-note").hidden = !canMove || Boolean(state.token);
  const note = $("robot-disabled-note");
  if (canMove) {
    note.hidden = true;
  } else {
    note.textContent = robotConnected()
      ? "The robot can look but cannot be moved from here, so these buttons are switched off."
      : "No robot is connected, so these buttons are switched off. " +
        "Everything else on this page still works.";
    note.hidden = false;
  }
  $("camera-empty").textContent = robotConnected()
    ? "No picture yet. A picture appears here as soon as the robot looks around."
    : "No picture: no robot camera is connected to this page.";
  const teach = $("teach-button");
  teach.disabled = !robotConnected();
  const cameraNote = $("teach-camera-note");
  const photos = state.status.can_teach_photo !== false;
  cameraNote.hidden = robotConnected() && photos;
  if (!robotConnected() && photos) {
    cameraNote.textContent = "There is no robot camera connected: use a photo instead.";
  } else if (robotConnected()) {
    cameraNote.textContent = "Photos cannot be used here: this page has no way to recognise " +
      "objects in a photo. Use the robot's camera instead.";
  } else {
    cameraNote.textContent = "This page has neither a robot camera nor a way to recognise " +
      "objects in a photo, so places cannot be taught here.";
  }
  // No perceiver for photos: the photo controls are off, as the robot's are without a robot.
  $("upload-photo").disabled = !photos;
  $("upload-photo-button").disabled = !photos;
}

function renderRobot(status) {
  applyRobotAvailability();
  const robot = status.robot || {};
  let text = "";
  if (robot.connected) {
    if (robot.busy) text = "The robot is moving.";
    else if (robot.at) text = `The robot is in ${thePlace(robot.at)}.`;
    else text = "The robot is standing still.";
  }
  $("robot-state").textContent = text;
  renderCameraCaption();
}

async function goTo() {
  const place = $("goto-select").value;
  if (!place) throw new Error("Choose a place first.");
  showResult("robot", `Going to ${thePlace(place)}…`);
  const answer = await api("POST", "/api/robot/goto", { json: { context: place } });
  showResult("robot", answer.arrived
    ? `The robot arrived in ${thePlace(answer.at || place)}.`
    : `The robot could not get to ${thePlace(place)}.`);
  if (state.lastView && state.lastView.context !== answer.at) state.lastView = null;
  refreshCamera();
}

/** One press of an arrow: drive for NUDGE_MS, then stop. */
async function nudge(linear, angular, words) {
  window.clearTimeout(state.nudgeTimer);
  state.nudgeTimer = null;
  await api("POST", "/api/robot/drive", { json: { linear, angular } });
  showResult("robot", `Moving ${words}.`);
  state.nudgeTimer = window.setTimeout(async () => {
    state.nudgeTimer = null;
    try {
      await api("POST", "/api/robot/stop");
      showResult("robot", `Moved ${words}. The robot has stopped.`);
      refreshCamera();
    } catch (error) {
      showError("robot", error);
    }
  }, NUDGE_MS);
}

/** Leaving the page in the middle of a nudge: stop the robot (the request outlives the page). */
function stopOnLeave() {
  if (state.nudgeTimer === null) return;
  window.clearTimeout(state.nudgeTimer);
  state.nudgeTimer = null;
  const headers = state.token ? { Authorization: "Bearer " + state.token } : {};
  fetch("/api/robot/stop", { method: "POST", headers, keepalive: true }).catch(() => {});
}

async function stopRobot() {
  window.clearTimeout(state.nudgeTimer);
  state.nudgeTimer = null;
  await api("POST", "/api/robot/stop");
  showResult("robot", "The robot has stopped.");
}

// -- teaching, learning, the user's list, reset --------------------------------------------

function placeToTeach() {
  const name = $("teach-place-input").value.trim();
  if (!name) {
    $("teach-place-input").focus();
    throw new Error("Type the name of the place first.");
  }
  return name;
}

function teachMessage(answer) {
  const labels = (answer.detections || []).map((d) => humanise(d.label));
  const seen = labels.length
    ? `The robot saw: ${joinWords(labels)}.`
    : "The robot did not recognise anything in it.";
  return `Picture saved for ${thePlace(answer.context)} ` +
    `(${plural(answer.views, "picture", "pictures")} of it now). ${seen}`;
}

async function teachFromCamera() {
  const name = placeToTeach();
  const answer = await api("POST", `/api/contexts/${encodeURIComponent(name)}/views`);
  showResult("teach", teachMessage(answer));
  refreshCamera();
  await refresh();
}

/** Empty a file input after its file was sent, and update the line saying which it was. */
function clearFile(id) {
  const input = $(id);
  input.value = "";
  input.dispatchEvent(new Event("emptied"));
}

/** Refuse a file over the server's limit at once, instead of after sending it. */
function checkSize(file, limit, what) {
  if (file.size > limit) {
    throw new Error(`The ${what} is too large (${sizeWords(file.size)}); ` +
      `the most it may be is ${sizeWords(limit)}.`);
  }
}

function sizeWords(bytes) {
  if (bytes >= 1024 * 1024) return `${(bytes / (1024 * 1024)).toFixed(1)} MB`;
  return `${Math.ceil(bytes / 1024)} KB`;
}

async function teachFromPhoto() {
  const name = placeToTeach();
  const file = $("upload-photo").files[0];
  if (!file) {
    $("upload-photo").focus();
    throw new Error("Choose a photo first.");
  }
  checkSize(file, PHOTO_LIMIT, "photo");
  const form = new FormData();
  form.append("image", file, file.name);
  const answer = await api("POST", `/api/contexts/${encodeURIComponent(name)}/views`, {
    body: form,
  });
  showResult("teach", teachMessage(answer));
  clearFile("upload-photo");
  await refresh();
}

async function learn() {
  const answer = await api("POST", "/api/learn");
  const places = (answer.contexts || []).map(humanise);
  const items = answer.items || [];
  showResult("learn", `The robot learned ${plural(places.length, "place", "places")}` +
    (places.length ? `: ${joinWords(places)}` : "") +
    `. It knows ${plural(items.length, "item", "items")}.`);
  await refresh();
}

function showList() {
  const title = $("list-title");
  const smooth = !window.matchMedia("(prefers-reduced-motion: reduce)").matches;
  title.scrollIntoView({ behavior: smooth ? "smooth" : "auto", block: "start" });
  title.focus({ preventScroll: true });
  announce($("list-summary").textContent || "The list is shown.");
  refresh();
}

/** The user's list as the request body: the chosen file, else the textarea's lines. */
function userListBody() {
  const file = $("user-list-file").files[0];
  if (file) {
    checkSize(file, LIST_LIMIT, "file");
    const form = new FormData();
    form.append("file", file, file.name);
    return { body: form };
  }
  const items = $("user-list-text").value.split(/\r?\n/).map((line) => line.trim())
    .filter((line) => line);
  if (!items.length) {
    $("user-list-text").focus();
    throw new Error("Write your list first, one item a line, or choose a file.");
  }
  return { json: { items } };
}

async function compareUserList() {
  const answer = await api("POST", "/api/user-list", userListBody());
  renderUserListResult(answer);
  clearFile("user-list-file");
}

function renderUserListResult(answer) {
  const box = $("user-list-result");
  const adds = (answer.robot_adds || []).map(humanise);
  const unknown = (answer.unknown || []).map(humanise);
  const parts = [];
  const head = document.createElement("p");
  head.textContent = adds.length
    ? `The robot would add ${plural(adds.length, "item", "items")}:`
    : "The robot would add nothing: your list has everything it noticed.";
  parts.push(head);
  if (adds.length) parts.push(wordList(adds, "user-list-adds"));
  if (unknown.length) {
    const note = document.createElement("p");
    note.textContent = "The robot does not know these, so it cannot check them:";
    parts.push(note, wordList(unknown, "user-list-unknown"));
  }
  box.replaceChildren(...parts);
  hide("user-list-error");
  box.hidden = false;
  let said = adds.length ? `The robot would add: ${joinWords(adds)}.` : head.textContent;
  if (unknown.length) said += ` It does not know: ${joinWords(unknown)}.`;
  announce(said);
}

function wordList(words, testid) {
  const ul = document.createElement("ul");
  ul.dataset.testid = testid;
  for (const word of words) {
    const li = document.createElement("li");
    li.textContent = word;
    ul.append(li);
  }
  return ul;
}

function openResetDialog() {
  hide("reset-error", "reset-result");
  $("reset-dialog").showModal();
  $("reset-cancel").focus(); // the safe choice first
}

async function confirmReset() {
  $("reset-dialog").close();
  await api("POST", "/api/reset");
  showResult("reset", "The list is empty. The robot starts watching again from today.");
  await refresh();
}

// -- the simulated home --------------------------------------------------------------------

async function nextVisit() {
  const answer = await api("POST", "/api/demo/next-visit");
  state.lastView = { day: answer.day, context: answer.context, labels: answer.labels };
  renderCameraCaption();
  const labels = (answer.labels || []).map(humanise);
  showResult("demo", `Day ${answer.day}: the robot looked in ${thePlace(answer.context)}` +
    (labels.length ? ` and saw ${joinWords(labels)}.` : " and saw nothing it knows."));
  refreshCamera();
  await refresh();
}

async function nextDay() {
  const answer = await api("POST", "/api/demo/next-day");
  const visits = (answer.visits || []).length;
  let text = visits
    ? `Day ${answer.day} is over, after ${plural(visits, "more visit", "more visits")}.`
    : `Day ${answer.day} is over.`;
  if (answer.report) {
    const buy = answer.report.missing || [];
    text += buy.length ? ` To buy: ${joinWords(buy.map(humanise))}.` : " Nothing to buy.";
  }
  showResult("demo", text);
  refreshCamera();
  await refresh();
}

// -- live updates --------------------------------------------------------------------------

/** Listen to /api/events; fall back to polling /api/status when the stream fails. */
function listen() {
  if (!("EventSource" in window)) {
    startPolling();
    return;
  }
  const source = new EventSource("/api/events");
  state.events = source;
  source.addEventListener("open", stopPolling);
  source.addEventListener("error", () => {
    // The browser retries by itself; poll meanwhile so the page stays current.
    startPolling();
  });
  source.addEventListener("view", (event) => {
    state.lastView = parseEvent(event) || state.lastView;
    renderCameraCaption();
    refreshCamera();
  });
  source.addEventListener("robot", (event) => {
    const robot = parseEvent(event);
    if (robot && state.lastView && robot.at && robot.at !== state.lastView.context) {
      state.lastView = null; // the picture is of where the robot is now
    }
    if (robot && state.status && state.status.robot) {
      Object.assign(state.status.robot, robot);
      renderRobot(state.status);
    }
    refreshCamera();
  });
  for (const name of ["report", "list", "status"]) {
    source.addEventListener(name, refresh);
  }
}

function parseEvent(event) {
  try {
    return JSON.parse(event.data);
  } catch (e) {
    return null;
  }
}

function startPolling() {
  if (state.pollTimer !== null) return;
  state.pollTimer = window.setInterval(pollStatus, POLL_MS);
}

function stopPolling() {
  if (state.pollTimer === null) return;
  window.clearInterval(state.pollTimer);
  state.pollTimer = null;
  refresh(); // catch up on what happened while the stream was down
}

/** One poll: refetch everything when the server's event count moved. */
async function pollStatus() {
  try {
    const status = await api("GET", "/api/status");
    $("connection-note").hidden = true;
    if (!state.status || status.events !== state.status.events) {
      await refresh();
      refreshCamera();
    }
  } catch (error) {
    showText("connection-note",
      "The page has lost touch with ctxmem serve. It keeps trying; check that it is running.");
  }
}

// -- wiring --------------------------------------------------------------------------------

function on(id, area, action) {
  const button = $(id);
  button.addEventListener("click", () => press(button, area, action));
}

function wire() {
  $("token-form").addEventListener("submit", onTokenSubmit);
  $("token-cancel").addEventListener("click", () => {
    closeTokenPanel();
    announce("No access code given. Buttons that need it will ask again.");
  });
  on("teach-button", "teach", teachFromCamera);
  on("upload-photo-button", "teach", teachFromPhoto);
  on("learn-button", "learn", learn);
  $("show-list-button").addEventListener("click", showList);
  on("user-list-submit", "user-list", compareUserList);
  $("reset-button").addEventListener("click", openResetDialog);
  on("reset-confirm", "reset", confirmReset);
  $("reset-cancel").addEventListener("click", () => {
    $("reset-dialog").close();
    announce("The list was kept.");
  });
  // A native <dialog> closes on Escape; bring the focus back to the button that opened it.
  $("reset-dialog").addEventListener("close", () => $("reset-button").focus());
  on("demo-next-visit", "demo", nextVisit);
  on("demo-next-day", "demo", nextDay);
  on("goto-button", "robot", goTo);
  on("drive-forward", "robot", () => nudge(NUDGE_LINEAR, 0, "forward"));
  on("drive-back", "robot", () => nudge(-NUDGE_LINEAR, 0, "back"));
  on("drive-left", "robot", () => nudge(0, NUDGE_ANGULAR, "left"));
  on("drive-right", "robot", () => nudge(0, -NUDGE_ANGULAR, "right"));
  // STOP never waits for another robot request to finish.
  $("stop-button").addEventListener("click", () => {
    stopRobot().catch((error) => showError("robot", error));
  });
  window.addEventListener("pagehide", stopOnLeave);
  showFileName("upload-photo", "No photo chosen.");
  showFileName("user-list-file", "No file chosen.", "Its list is used instead of the typed one.");
}

/** Say under a file input which file is chosen (`extra` is added when there is one). */
function showFileName(id, none, extra = "") {
  const input = $(id);
  const label = $(id + "-name");
  const update = () => {
    const file = input.files[0];
    label.textContent = file ? `Chosen: ${file.name}. ${extra}`.trim() : none;
  };
  input.addEventListener("change", update);
  // Emptied by the page after a successful upload.
  input.addEventListener("emptied", update);
  update();
}

function start() {
  readToken();
  wire();
  refresh().then(refreshCamera);
  window.setInterval(cameraTick, CAMERA_REFRESH_MS);
  listen();
}

document.addEventListener("DOMContentLoaded", start);
