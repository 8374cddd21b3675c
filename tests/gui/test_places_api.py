"""The taught places through the REST API: one name each, no empty view, forget, rename,
drop a view; each change recorded, each refusal changing nothing."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from tests.gui._support import NEEDS_GUI, USER_CODE, history, picture, taught_database

from ctxmem.encoding import Detection as D
from ctxmem.robot import Frame

pytest.importorskip("fastapi", reason=NEEDS_GUI)
pytest.importorskip("PIL", reason=NEEDS_GUI)

from fastapi.testclient import TestClient

from ctxmem.gui.app import create_app
from ctxmem.gui.backend import DatabaseBackend, DemoBackend

USER = {"Authorization": f"Bearer {USER_CODE}"}
PHOTO = {"image": ("p.png", picture(), "image/png")}


def sees_nothing(frame: Frame) -> list[D]:
    """A perceiver that finds no object in any picture."""
    return []


def sees_milk(frame: Frame) -> list[D]:
    return [D("milk", 0.9)]


@pytest.fixture
def db(tmp_path: Path) -> Path:
    return taught_database(tmp_path / "home.db")


def served(db: Path, perceiver: Any = sees_milk) -> Iterator[TestClient]:
    backend = DatabaseBackend(db, perceiver=perceiver)
    try:
        yield TestClient(create_app(backend, token=USER_CODE), headers=USER)
    finally:
        backend.close()


@pytest.fixture
def client(db: Path) -> Iterator[TestClient]:
    yield from served(db)


def refused(client: TestClient, db: Path, method: str, path: str, status: int, **kw: Any) -> str:
    before = history(db)
    r = client.request(method, path, **kw)
    assert r.status_code == status, r.text
    assert history(db) == before
    return str(r.json()["detail"])


def test_a_photo_with_no_object_is_refused_and_says_why(db: Path) -> None:
    for client in served(db, sees_nothing):
        detail = refused(client, db, "POST", "/api/contexts/hall/views", 422, files=PHOTO)
        assert "No object was found in the picture of 'hall'" in detail, detail


def test_a_place_is_taught_under_its_known_name(client: TestClient, db: Path) -> None:
    r = client.post("/api/contexts/KITCHEN /views", files=PHOTO)
    assert r.status_code == 200, r.text
    assert r.json()["context"] == "kitchen" and r.json()["views"] == 4
    detail = refused(client, db, "POST", "/api/contexts/kitchn/views", 422, files=PHOTO)
    assert "did you mean 'kitchen'" in detail


def test_listing_forgetting_renaming_and_dropping_a_view(client: TestClient, db: Path) -> None:
    views = client.get("/api/contexts/Kitchen")
    assert views.status_code == 200
    assert views.json() == {"context": "kitchen", "views": [["milk", "apple"]] * 3}
    r = client.delete("/api/contexts/kitchen/views/0")
    assert r.status_code == 200 and r.json() == {"context": "kitchen", "dropped": 0, "views": 2}
    r = client.post("/api/contexts/office/rename", json={"to": "Study"})
    assert r.status_code == 200, r.text
    assert r.json() == {"renamed": "office", "to": "Study", "contexts": ["kitchen", "Study"]}
    assert client.post("/api/contexts/pantry/views", files=PHOTO).status_code == 200
    r = client.delete("/api/contexts/pantry")
    assert r.status_code == 200 and r.json() == {
        "forgotten": "pantry",
        "contexts": ["kitchen", "Study"],
    }
    kinds = [kind for _, kind, _ in history(db)]
    assert kinds[-4:] == ["drop_view", "rename_context", "teach", "forget_context"]


def test_refusals_change_nothing(client: TestClient, db: Path) -> None:
    assert "did you mean 'office'" in refused(client, db, "DELETE", "/api/contexts/offce", 404)
    refused(client, db, "DELETE", "/api/contexts/kitchen/views/3", 422)
    refused(client, db, "DELETE", "/api/contexts/kitchen/views/-1", 422)
    refused(client, db, "POST", "/api/contexts/kitchen/rename", 422, json={"to": "office"})
    refused(client, db, "POST", "/api/contexts/kitchen/rename", 422, json={"new": "x"})
    refused(client, db, "POST", "/api/contexts/kitchen/rename", 422, json={"to": "  "})
    client.delete("/api/contexts/office")
    detail = refused(client, db, "DELETE", "/api/contexts/kitchen", 409)
    assert "no patrolled place would be left" in detail


def test_changing_places_needs_the_access_code(db: Path) -> None:
    for client in served(db):
        client.headers.pop("Authorization")
        refused(client, db, "DELETE", "/api/contexts/office", 401)
        refused(client, db, "POST", "/api/contexts/office/rename", 401, json={"to": "study"})
        refused(client, db, "DELETE", "/api/contexts/office/views/0", 401)


def test_the_demo_keeps_its_simulated_places() -> None:
    backend = DemoBackend(seed=0)
    try:
        client = TestClient(create_app(backend))
        r = client.delete("/api/contexts/kitchen")
        assert r.status_code == 409 and "simulated home" in r.json()["detail"]
        assert client.get("/api/contexts/kitchen").json()["context"] == "kitchen"
    finally:
        backend.close()
