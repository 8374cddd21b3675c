"""The REST API through FastAPI's TestClient: every endpoint, every refusal, nothing changed."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from tests.gui._support import (
    NEEDS_GUI,
    ROBOT_CODE,
    USER_CODE,
    history,
    perceive,
    picture,
    taught_database,
)

pytest.importorskip("fastapi", reason=NEEDS_GUI)
pytest.importorskip("PIL", reason=NEEDS_GUI)

from fastapi.testclient import TestClient

from ctxmem.gui.app import MAX_IMAGE_BYTES, MAX_LIST_BYTES, create_app
from ctxmem.gui.backend import Backend, DatabaseBackend, DemoBackend
from ctxmem.runtime import status_document

ROBOT = {"Authorization": f"Bearer {ROBOT_CODE}"}
USER = {"Authorization": f"Bearer {USER_CODE}"}


def _served(backend: Backend, **codes: str) -> Iterator[TestClient]:
    """A client of the app on ``backend``, which is closed after the test."""
    try:
        yield TestClient(create_app(backend, **codes))
    finally:
        backend.close()


@pytest.fixture
def demo() -> Iterator[TestClient]:
    yield from _served(DemoBackend(seed=0), robot_token=ROBOT_CODE)


@pytest.fixture
def db(tmp_path: Path) -> Path:
    return taught_database(tmp_path / "home.db")


@pytest.fixture
def client(db: Path) -> Iterator[TestClient]:
    """A database, no robot, a perceiver for photos, no user code."""
    yield from _served(DatabaseBackend(db, perceiver=perceive), robot_token=ROBOT_CODE)


@pytest.fixture
def guarded(db: Path) -> Iterator[TestClient]:
    """A database with the user's access code set."""
    yield from _served(DatabaseBackend(db, perceiver=perceive), token=USER_CODE)


def _error(response: Any, status: int, code: str) -> str:
    assert response.status_code == status, response.text
    body = response.json()
    assert set(body) == {"error", "detail"} and body["error"] == code, body
    assert body["detail"].strip()
    return str(body["detail"])


def _refused_changing_nothing(
    client: TestClient, db: Path, path: str, send: dict[str, Any], status: int, code: str
) -> str:
    """POST ``send`` to ``path``: refused with ``status`` and ``code``, ``db`` unchanged; the
    detail."""
    before = history(db)
    detail = _error(client.post(path, **send), status, code)
    assert history(db) == before
    return detail


# -- reading ---------------------------------------------------------------------------------
def test_status_of_the_demo(demo: TestClient) -> None:
    doc = demo.get("/api/status").json()
    assert doc["mode"] == "demo" and doc["database"] is None
    assert doc["learned"] is True
    assert doc["contexts"]["patrolled"] == ["home_office", "kitchen", "dining_area"]
    assert doc["contexts"]["views"] == {"home_office": 5, "kitchen": 5, "dining_area": 5}
    assert doc["list"] == {
        "day": None,
        "missing": [],
        "to_buy": [],
        "in_storage": [],
        "unchecked": [],
    }
    assert doc["robot"]["connected"] and doc["robot"]["can_move"]
    assert doc["demo"]["week"] == 1 and doc["demo"]["day"] == 0
    assert doc["auth"] == {"token_set": False, "robot_needs_token": True}
    assert "milk" in doc["items"]
    assert doc["can_teach_photo"] is False  # the simulated home has no perception for photos


def test_status_of_a_database(client: TestClient, db: Path) -> None:
    doc = client.get("/api/status").json()
    assert doc["mode"] == "database" and doc["database"] == str(db)
    assert doc["contexts"]["views"] == {"kitchen": 3, "office": 3}
    assert doc["robot"] == {
        "connected": False,
        "can_move": False,
        "can_drive": False,
        "at": None,
        "busy": False,
        "linear": None,
        "angular": None,
    }
    assert doc["demo"] is None and doc["day"] is None
    assert doc["can_teach_photo"] is True


def test_a_demo_day_gives_a_report_and_the_report_endpoint_explains_it(demo: TestClient) -> None:
    first = demo.post("/api/demo/next-day").json()
    assert first["day"] == 1 and len(first["visits"]) == 3 and first["report"] is None
    second = demo.post("/api/demo/next-day").json()
    assert second["report"] is not None and second["report"]["day"] == 2
    report = demo.get("/api/report").json()
    assert report["format"] == "ctxmem.status/1"
    assert report["missing"] == second["report"]["missing"]
    for item in report["items"]:
        assert 0.0 <= item["probability"] <= 1.0  # the demo's probabilistic reasoner
        assert "expected_in" in item and "last_seen" in item
    status = demo.get("/api/status").json()
    assert status["list"]["missing"] == second["report"]["missing"]
    assert status["day"] == 2 and status["last_closed_day"] == 2


def test_the_report_is_the_status_document(client: TestClient, db: Path) -> None:
    from ctxmem.runtime import GroceryReminder

    with GroceryReminder.open(db, read_only=True) as r:
        expected = status_document(r)
    assert client.get("/api/report").json() == json.loads(json.dumps(expected))


def test_next_visit_closes_a_full_day_and_begins_the_next(demo: TestClient) -> None:
    visits = [demo.post("/api/demo/next-visit").json() for _ in range(4)]
    assert [v["day_of_week"] for v in visits] == [1, 1, 1, 2]
    assert [v["visit"] for v in visits] == [1, 2, 3, 1]
    assert visits[3]["closed"] is None  # day 1 has no report (two-day memory)
    assert all(v["context"] in ("home_office", "kitchen", "dining_area") for v in visits)


def test_an_items_timeline(demo: TestClient) -> None:
    demo.post("/api/demo/next-day")
    doc = demo.get("/api/items/MILK").json()
    assert doc["format"] == "ctxmem.history/1" and doc["item"] == "milk"
    assert doc["events"] and all(e["kind"] in ("observe", "end_day") for e in doc["events"])
    assert all(e["payload"]["context"] == "kitchen" for e in doc["events"] if "saw_item" in e)


def test_an_unknown_item_is_404(demo: TestClient) -> None:
    assert "bread" in _error(demo.get("/api/items/bread"), 404, "not_found")


def test_the_camera_picture(demo: TestClient, client: TestClient) -> None:
    r = demo.get("/api/camera.jpg")
    assert r.status_code == 200 and r.headers["content-type"] == "image/jpeg"
    assert r.headers["cache-control"] == "no-store" and r.content[:2] == b"\xff\xd8"
    _error(client.get("/api/camera.jpg"), 404, "not_found")  # no robot, no photo yet


def test_unknown_paths_and_methods_are_json(demo: TestClient) -> None:
    _error(demo.get("/api/nothing"), 404, "not_found")
    _error(demo.get("/static/no-such-file.css"), 404, "not_found")
    _error(demo.get("/api/learn"), 405, "method_not_allowed")


def test_every_response_carries_the_security_headers(demo: TestClient) -> None:
    for r in (demo.get("/api/status"), demo.get("/api/nothing")):
        assert r.headers["x-content-type-options"] == "nosniff"
        assert r.headers["referrer-policy"] == "no-referrer"


def test_the_page_is_served_from_its_folder(tmp_path: Path) -> None:
    (tmp_path / "index.html").write_text("<!doctype html><title>t</title>", encoding="utf-8")
    (tmp_path / "app.css").write_text("body{}", encoding="utf-8")
    backend = DemoBackend()
    try:
        c = TestClient(create_app(backend, static_dir=tmp_path))
        assert c.get("/").text.startswith("<!doctype html>")
        assert c.get("/static/app.css").text == "body{}"
        empty = TestClient(create_app(backend, static_dir=tmp_path / "none"))
        _error(empty.get("/"), 404, "not_found")
    finally:
        backend.close()


def test_the_openapi_document_lists_every_endpoint(demo: TestClient) -> None:
    doc = demo.get("/openapi.json").json()
    expected = {
        ("/api/status", "get"),
        ("/api/report", "get"),
        ("/api/items/{name}", "get"),
        ("/api/contexts/{name}/views", "post"),
        ("/api/contexts/{name}", "get"),
        ("/api/contexts/{name}", "delete"),
        ("/api/contexts/{name}/rename", "post"),
        ("/api/contexts/{name}/views/{index}", "delete"),
        ("/api/learn", "post"),
        ("/api/reset", "post"),
        ("/api/user-list", "post"),
        ("/api/camera.jpg", "get"),
        ("/api/events", "get"),
        ("/api/robot/goto", "post"),
        ("/api/robot/drive", "post"),
        ("/api/robot/stop", "post"),
        ("/api/demo/next-visit", "post"),
        ("/api/demo/next-day", "post"),
    }
    listed = {(path, m) for path, ops in doc["paths"].items() for m in ops}
    assert listed == expected
    for path, method in expected:
        op = doc["paths"][path][method]
        assert op.get("summary") and "200" in op["responses"], (path, method)
    for path in ("/api/user-list", "/api/robot/goto", "/api/contexts/{name}/views"):
        assert doc["paths"][path]["post"]["requestBody"]["content"]


# -- teaching --------------------------------------------------------------------------------
def test_teaching_in_the_demo_takes_the_simulated_view(demo: TestClient) -> None:
    r = demo.post("/api/contexts/kitchen/views").json()
    assert r["context"] == "kitchen" and r["views"] == 6
    assert all(set(d) == {"label", "confidence", "box"} for d in r["detections"])
    assert demo.get("/api/status").json()["robot"]["at"] == "kitchen"


def test_teaching_an_unknown_place_of_the_demo_is_404(demo: TestClient) -> None:
    before = demo.get("/api/status").json()["contexts"]
    _error(demo.post("/api/contexts/attic/views"), 404, "not_found")
    assert demo.get("/api/status").json()["contexts"] == before


def test_a_photo_without_perception_is_refused(demo: TestClient) -> None:
    files = {"image": ("p.png", picture(), "image/png")}
    detail = _error(demo.post("/api/contexts/kitchen/views", files=files), 422, "invalid")
    assert "--perceiver" in detail


def test_teaching_from_a_photo(client: TestClient, db: Path) -> None:
    files = {"image": ("p.png", picture(), "image/png")}
    r = client.post("/api/contexts/pantry/views", files=files)
    assert r.status_code == 200, r.text
    assert r.json() == {
        "context": "pantry",
        "views": 1,
        "detections": [{"label": "milk", "confidence": 0.9, "box": [2.0, 2.0, 20.0, 20.0]}],
    }
    assert history(db)[-1][1:] == (
        "teach",
        {
            "context": "pantry",
            "detections": [{"label": "milk", "confidence": 0.9, "box": [2.0, 2.0, 20.0, 20.0]}],
        },
    )
    assert client.get("/api/camera.jpg").status_code == 200  # the photo, with its box
    raw = client.post(
        "/api/contexts/pantry/views",
        content=picture(fmt="JPEG"),
        headers={"content-type": "image/jpeg"},
    )
    assert raw.status_code == 200 and raw.json()["views"] == 2


def _bomb() -> bytes:
    """A PNG that says it is 100000 × 100000 pixels (a decompression bomb)."""
    import struct
    import zlib

    def chunk(kind: bytes, data: bytes) -> bytes:
        crc = zlib.crc32(kind + data) & 0xFFFFFFFF
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", crc)

    head = struct.pack(">IIBBBBB", 100_000, 100_000, 8, 2, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", head)
        + chunk(b"IDAT", zlib.compress(b"\x00" * 10))
        + chunk(b"IEND", b"")
    )


# a refusal's status and error code
BAD_REQUEST = (400, "bad_request")
TOO_LARGE = (413, "too_large")
UNSUPPORTED = (415, "unsupported_media_type")
INVALID = (422, "invalid")


def _file(field: str, name: str, data: bytes, kind: str) -> dict[str, Any]:
    """Request arguments: a form whose ``field`` is an uploaded file."""
    return {"files": {field: (name, data, kind)}}


def _typed(content: Any, kind: str) -> dict[str, Any]:
    """Request arguments: a body of content type ``kind``."""
    return {"content": content, "headers": {"content-type": kind}}


def _png(data: bytes) -> dict[str, Any]:
    return _file("image", "p.png", data, "image/png")


def _bad_photo_cases() -> list[tuple[str, dict[str, Any], int, str]]:
    return [
        ("a bomb", _png(_bomb()), *TOO_LARGE),
        ("not a picture", _png(b"not a picture"), *BAD_REQUEST),
        ("cut short", _png(picture()[:60]), *BAD_REQUEST),
        ("empty", _png(b""), *BAD_REQUEST),
        ("no image field", _file("photo", "p.png", picture(), "image/png"), *BAD_REQUEST),
        (
            "a GIF",
            _file("image", "p.gif", picture(fmt="GIF"), "application/octet-stream"),
            *UNSUPPORTED,
        ),
        ("a text part", _file("image", "p.txt", b"hello", "text/plain"), *UNSUPPORTED),
        ("a text body", _typed(b"hello", "text/plain"), *UNSUPPORTED),
        ("too wide", _png(picture(8001, 1)), *TOO_LARGE),
        ("over 10 MiB", _png(b"\x89PNG" + b"0" * MAX_IMAGE_BYTES), *TOO_LARGE),
    ]


@pytest.mark.parametrize(
    ("case", "request_args", "status", "code"),
    _bad_photo_cases(),
    ids=[c[0] for c in _bad_photo_cases()],
)
def test_a_bad_photo_is_refused_and_changes_nothing(
    client: TestClient, db: Path, case: str, request_args: dict[str, Any], status: int, code: str
) -> None:
    _refused_changing_nothing(client, db, "/api/contexts/pantry/views", request_args, status, code)


def test_teaching_from_the_camera_without_a_robot_is_503(client: TestClient, db: Path) -> None:
    detail = _refused_changing_nothing(
        client, db, "/api/contexts/kitchen/views", {}, 503, "no_robot"
    )
    assert "upload a photo" in detail


def test_a_blank_place_name_is_422(client: TestClient) -> None:
    _error(client.post("/api/contexts/%20/views"), 422, "invalid")


def test_learning_with_nothing_taught_is_409(tmp_path: Path) -> None:
    from ctxmem.runtime import GroceryReminder

    GroceryReminder.open(tmp_path / "empty.db").close()
    backend = DatabaseBackend(tmp_path / "empty.db")
    try:
        c = TestClient(create_app(backend))
        before = history(tmp_path / "empty.db")
        _error(c.post("/api/learn"), 409, "conflict")
        assert history(tmp_path / "empty.db") == before
        status = c.get("/api/status").json()
        assert status["learned"] is False and status["contexts"]["patrolled"] == []
    finally:
        backend.close()


def test_learning(client: TestClient, db: Path) -> None:
    r = client.post("/api/learn").json()
    assert r["contexts"] == ["kitchen", "office"]
    assert set(r["clusters"]) == {"kitchen", "office"} and all(
        n >= 1 for n in r["clusters"].values()
    )
    assert r["items"] == ["milk", "apple", "book"]
    assert history(db)[-1][1] == "learn"


def test_reset(demo: TestClient) -> None:
    demo.post("/api/demo/next-day")
    demo.post("/api/demo/next-day")
    assert demo.get("/api/status").json()["list"]["missing"]
    r = demo.post("/api/reset").json()
    assert r["reset"] is True and r["status"]["list"] == {
        "day": None,
        "missing": [],
        "to_buy": [],
        "in_storage": [],
        "unchecked": [],
    }


# -- the user's list -------------------------------------------------------------------------
def _with_a_list(demo: TestClient) -> list[str]:
    demo.post("/api/demo/next-day")
    to_buy: list[str] = demo.post("/api/demo/next-day").json()["report"]["missing"]
    assert to_buy
    return to_buy


@pytest.mark.parametrize(
    "send",
    [
        {"json": {"items": ["Bread", "  bread ", "", "chocolate"]}},
        {"json": ["Bread", "  bread ", "", "chocolate"]},
        {"content": "Bread\n  bread \n\nchocolate\n", "headers": {"content-type": "text/plain"}},
        {"files": {"file": ("list.txt", b"Bread\r\n  bread \r\n\r\nchocolate", "text/plain")}},
    ],
    ids=["json-object", "json-list", "text", "file"],
)
def test_the_users_list_in_every_form(demo: TestClient, send: dict[str, Any]) -> None:
    to_buy = _with_a_list(demo)
    r = demo.post("/api/user-list", **send)
    assert r.status_code == 200, r.text
    assert r.json() == {
        "user_list": ["Bread", "chocolate"],
        "robot_adds": to_buy,
        "unknown": ["Bread", "chocolate"],
    }


def test_the_users_list_is_recorded_and_crosses_off_what_it_holds(
    client: TestClient, db: Path
) -> None:
    r = client.post("/api/user-list", json=["milk", "tea"]).json()
    assert r == {"user_list": ["milk", "tea"], "robot_adds": [], "unknown": ["tea"]}
    assert history(db)[-1][1:] == ("user_list", {"user_list": ["milk", "tea"], "result": []})


def _bad_list_cases() -> list[tuple[str, dict[str, Any], int, str]]:
    big = "milk\n" * (MAX_LIST_BYTES // 5 + 1)
    return [
        ("malformed json", _typed(b'{"items": [', "application/json"), *BAD_REQUEST),
        ("json not utf-8", _typed(b'["\xff"]', "application/json"), *BAD_REQUEST),
        ("json of numbers", {"json": {"items": [1, 2]}}, *INVALID),
        ("json of another shape", {"json": {"list": ["milk"]}}, *INVALID),
        ("a json string", {"json": "milk"}, *INVALID),
        ("text not utf-8", _typed(b"caf\xe9\n", "text/plain"), *BAD_REQUEST),
        ("text in latin-1", _typed(b"milk", "text/plain; charset=latin-1"), *UNSUPPORTED),
        ("file not utf-8", _file("file", "l.txt", b"caf\xe9", "text/plain"), *BAD_REQUEST),
        ("file of a picture", _file("file", "l.png", picture(), "image/png"), *UNSUPPORTED),
        ("no file field", _file("list", "l.txt", b"milk", "text/plain"), *BAD_REQUEST),
        ("xml", _typed(b"<list/>", "application/xml"), *UNSUPPORTED),
        ("no type", {"content": b"milk"}, *UNSUPPORTED),
        ("text over 64 KiB", _typed(big, "text/plain"), *TOO_LARGE),
        ("json over 64 KiB", {"json": big.split()}, *TOO_LARGE),
        ("file over 64 KiB", _file("file", "l.txt", big.encode(), "text/plain"), *TOO_LARGE),
        (
            "streamed over the limit",
            _typed(iter([b"milk\n" * 20_000] * 3), "text/plain"),
            *TOO_LARGE,
        ),
        ("a name too long", {"json": ["x" * 201]}, *INVALID),
    ]


@pytest.mark.parametrize(
    ("case", "send", "status", "code"), _bad_list_cases(), ids=[c[0] for c in _bad_list_cases()]
)
def test_a_bad_list_is_refused_and_changes_nothing(
    client: TestClient, db: Path, case: str, send: dict[str, Any], status: int, code: str
) -> None:
    _refused_changing_nothing(client, db, "/api/user-list", send, status, code)


# -- the robot -------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("path", "body"),
    [
        ("/api/robot/goto", {"context": "kitchen"}),
        ("/api/robot/drive", {"linear": 0.2, "angular": 0.0}),
        ("/api/robot/stop", None),
    ],
)
def test_moving_the_robot_always_needs_the_code(
    demo: TestClient, client: TestClient, path: str, body: Any
) -> None:
    for c in (demo, client):  # in the demo, and on a database without a robot
        before = c.get("/api/status").json()["robot"]
        r = c.post(path, json=body)
        _error(r, 401, "unauthorized")
        assert r.headers["www-authenticate"] == "Bearer"
        wrong = c.post(path, json=body, headers={"Authorization": "Bearer not-the-code"})
        assert "wrong" in _error(wrong, 401, "unauthorized")
        _error(
            c.post(path, json=body, headers={"Authorization": ROBOT_CODE}), 401, "unauthorized"
        )  # not a Bearer header
        assert c.get("/api/status").json()["robot"] == before
    assert demo.post(path, json=body, headers=ROBOT).status_code == 200
    _error(client.post(path, json=body, headers=ROBOT), 503, "no_robot")


def test_the_demos_robot_moves_and_drives(demo: TestClient) -> None:
    assert demo.post("/api/robot/goto", json={"context": "home_office"}, headers=ROBOT).json() == {
        "arrived": True,
        "at": "home_office",
    }
    assert demo.post(
        "/api/robot/drive", json={"linear": 0.5, "angular": -1.0}, headers=ROBOT
    ).json() == {"ok": True}
    robot = demo.get("/api/status").json()["robot"]
    assert robot["busy"] is True and robot["linear"] == 0.5 and robot["angular"] == -1.0
    demo.post("/api/robot/stop", headers=ROBOT)
    assert demo.get("/api/status").json()["robot"]["busy"] is False


@pytest.mark.parametrize(
    ("path", "send", "status"),
    [
        ("/api/robot/goto", {"json": {"context": "attic"}}, 422),
        ("/api/robot/goto", {"json": {"place": "kitchen"}}, 422),
        ("/api/robot/goto", {"json": ["kitchen"]}, 422),
        ("/api/robot/goto", _typed(b"{", "application/json"), 400),
        ("/api/robot/goto", _typed(b"kitchen", "text/plain"), 415),
        ("/api/robot/drive", {"json": {"linear": 1.5, "angular": 0.0}}, 422),
        ("/api/robot/drive", {"json": {"linear": 0.0, "angular": -2.5}}, 422),
        ("/api/robot/drive", {"json": {"linear": "fast", "angular": 0.0}}, 422),
        ("/api/robot/drive", _typed(b'{"linear": NaN, "angular": 0}', "application/json"), 422),
        ("/api/robot/drive", {"json": {"linear": 0.1}}, 422),
    ],
)
def test_bad_robot_commands_are_refused(
    demo: TestClient, path: str, send: dict[str, Any], status: int
) -> None:
    before = demo.get("/api/status").json()["robot"]
    headers = {**ROBOT, **send.pop("headers", {})}
    r = demo.post(path, headers=headers, **send)
    assert r.status_code == status, r.text
    assert demo.get("/api/status").json()["robot"] == before


# -- the user's access code ------------------------------------------------------------------
_CHANGES: list[tuple[str, dict[str, Any]]] = [
    ("/api/contexts/kitchen/views", _png(picture())),
    ("/api/learn", {}),
    ("/api/reset", {}),
    ("/api/user-list", {"json": ["milk"]}),
]


@pytest.mark.parametrize(("path", "send"), _CHANGES, ids=[p for p, _ in _CHANGES])
def test_with_a_user_code_every_change_needs_it(
    guarded: TestClient, db: Path, path: str, send: dict[str, Any]
) -> None:
    before = history(db)
    _error(guarded.post(path, **send), 401, "unauthorized")
    _error(
        guarded.post(path, headers={"Authorization": "Bearer wrong-code"}, **send),
        401,
        "unauthorized",
    )
    assert history(db) == before
    assert guarded.post(path, headers=USER, **send).status_code == 200
    assert len(history(db)) == len(before) + 1


def test_with_a_user_code_reading_needs_none_and_the_robot_takes_it(guarded: TestClient) -> None:
    assert guarded.get("/api/status").json()["auth"] == {
        "token_set": True,
        "robot_needs_token": True,
    }
    assert guarded.get("/api/report").status_code == 200
    _error(guarded.post("/api/robot/stop", headers=USER), 503, "no_robot")  # past the check


def test_the_demos_controls_need_the_user_code_when_set() -> None:
    backend = DemoBackend()
    try:
        c = TestClient(create_app(backend, token=USER_CODE))
        _error(c.post("/api/demo/next-visit"), 401, "unauthorized")
        _error(c.post("/api/demo/next-day"), 401, "unauthorized")
        assert c.get("/api/status").json()["demo"]["visits_today"] == 0
        assert c.post("/api/demo/next-visit", headers=USER).status_code == 200
        assert c.post("/api/robot/stop", headers=USER).status_code == 200
    finally:
        backend.close()


def test_the_demo_controls_are_404_on_a_database(client: TestClient) -> None:
    _error(client.post("/api/demo/next-visit"), 404, "not_found")
    _error(client.post("/api/demo/next-day"), 404, "not_found")


def test_a_change_sent_by_another_web_site_is_refused(client: TestClient, db: Path) -> None:
    before = history(db)
    evil = {"Origin": "http://evil.example", "content-type": "text/plain"}
    _error(client.post("/api/user-list", content="milk", headers=evil), 403, "forbidden")
    _error(client.post("/api/reset", headers={"Origin": "null"}), 403, "forbidden")
    assert history(db) == before
    same = {"Origin": "http://testserver", "content-type": "text/plain"}
    assert client.post("/api/user-list", content="milk", headers=same).status_code == 200


@pytest.mark.parametrize("bad", ["short", "has space!", "é" * 10, "x" * 257])
def test_a_malformed_code_is_refused_at_creation(bad: str) -> None:
    from ctxmem.exceptions import ValidationError

    backend = DemoBackend()
    try:
        with pytest.raises(ValidationError, match="'token'"):
            create_app(backend, token=bad)
        with pytest.raises(ValidationError, match="'robot_token'"):
            create_app(backend, robot_token=bad)
    finally:
        backend.close()


def test_without_codes_the_robot_gets_a_random_one() -> None:
    backend = DemoBackend()
    try:
        a, b = create_app(backend), create_app(backend)
        assert a.state.robot_token != b.state.robot_token and len(a.state.robot_token) >= 24
        c = TestClient(a)
        _error(c.post("/api/robot/stop"), 401, "unauthorized")
        ok = c.post("/api/robot/stop", headers={"Authorization": f"Bearer {a.state.robot_token}"})
        assert ok.status_code == 200
    finally:
        backend.close()


def test_requests_for_another_host_name_are_refused() -> None:
    backend = DemoBackend()
    try:
        c = TestClient(
            create_app(backend, hosts=["127.0.0.1", "localhost", "::1"]),
            base_url="http://127.0.0.1:8765",
        )
        assert c.get("/api/status").status_code == 200
        assert c.get("/api/status", headers={"Host": "localhost:8765"}).status_code == 200
        assert c.get("/api/status", headers={"Host": "[::1]:8765"}).status_code == 200
        rebound = {"Host": "evil.example:8765", "Origin": "http://evil.example:8765"}
        _error(c.get("/api/status", headers=rebound), 403, "forbidden")
        _error(c.post("/api/demo/next-visit", headers=rebound), 403, "forbidden")
        assert c.get("/api/status").json()["demo"]["visits_today"] == 0
    finally:
        backend.close()


def test_any_list_is_answered_or_refused_cleanly(tmp_path: Path) -> None:
    """Whatever bytes or JSON arrive, the answer is a list or a 4xx, and a refusal
    records nothing."""
    from hypothesis import given, settings
    from hypothesis import strategies as st

    db = taught_database(tmp_path / "home.db")
    backend = DatabaseBackend(db)
    c = TestClient(create_app(backend))
    json_values = st.recursive(
        st.none() | st.booleans() | st.integers() | st.text(max_size=20),
        lambda inner: (
            st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=3)
        ),
        max_leaves=8,
    )

    @settings(max_examples=40, deadline=None)
    @given(
        body=st.binary(max_size=200) | json_values.map(lambda v: json.dumps(v).encode()),
        kind=st.sampled_from(["text/plain", "application/json", "text/plain; charset=utf-8"]),
    )
    def check(body: bytes, kind: str) -> None:
        before = len(history(db))
        r = c.post("/api/user-list", content=body, headers={"content-type": kind})
        assert r.status_code in (200, 400, 415, 422), r.text
        if r.status_code == 200:
            doc = r.json()
            assert len(history(db)) == before + 1
            keys = [" ".join(x.casefold().split()) for x in doc["user_list"]]
            assert len(keys) == len(set(keys)) and all(x.strip() for x in doc["user_list"])
            assert set(doc["unknown"]) <= set(doc["user_list"])
        else:
            assert set(r.json()) == {"error", "detail"}
            assert len(history(db)) == before

    try:
        check()
    finally:
        backend.close()
