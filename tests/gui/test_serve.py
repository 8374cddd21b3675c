"""The GUI on a real server: the event stream, many requests at once, ``ctxmem serve`` itself."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any
from urllib.parse import parse_qs, urlparse

import pytest
from tests.gui._support import (
    NEEDS_GUI,
    ROBOT_CODE,
    history,
    live_server,
    perceive,
    picture,
    read_events,
    taught_database,
)

pytest.importorskip("fastapi", reason=NEEDS_GUI)
pytest.importorskip("uvicorn", reason=NEEDS_GUI)

import httpx

from ctxmem.cli import main
from ctxmem.encoding import Detection as D
from ctxmem.gui.app import create_app
from ctxmem.gui.backend import DatabaseBackend, DemoBackend
from ctxmem.runtime import GroceryReminder

ROOT = Path(__file__).resolve().parents[2]


def _listen(url: str, until: str) -> tuple[threading.Thread, list[Any]]:
    found: list[Any] = []
    started = threading.Event()
    thread = threading.Thread(target=read_events, args=(url, until, started, found), daemon=True)
    thread.start()
    assert started.wait(20), "the event stream did not open"
    return thread, found


def test_the_stream_delivers_a_view_after_a_demo_visit() -> None:
    backend = DemoBackend()
    app = create_app(backend, robot_token=ROBOT_CODE)
    try:
        with live_server(app) as url:
            thread, found = _listen(f"{url}/api/events", "view")
            visit = httpx.post(f"{url}/api/demo/next-visit").json()
            thread.join(20)
            assert (
                "view",
                {"day": 1, "context": visit["context"], "labels": visit["labels"]},
            ) in found
            with httpx.stream("GET", f"{url}/api/events", timeout=20) as r:
                assert r.headers["content-type"].startswith("text/event-stream")
                assert next(r.iter_lines()) == "retry: 2000"
    finally:
        backend.close()


def test_the_stream_delivers_what_another_process_observes(tmp_path: Path) -> None:
    db = taught_database(tmp_path / "home.db")
    backend = DatabaseBackend(db, poll_interval=0.1)
    app = create_app(backend)
    try:
        with live_server(app) as url:
            thread, found = _listen(f"{url}/api/events", "view")
            with GroceryReminder.open(db) as patrol:  # what ctxmem run does beside the GUI
                patrol.observe([D("milk"), D("apple")], "kitchen", day=1)
            thread.join(20)
            assert ("view", {"day": 1, "context": "kitchen", "labels": ["apple", "milk"]}) in found
            status = httpx.get(f"{url}/api/status").json()
            assert status["day"] == 1
    finally:
        backend.close()


def test_many_requests_at_once_never_corrupt_the_database(tmp_path: Path) -> None:
    db = taught_database(tmp_path / "home.db")
    backend = DatabaseBackend(db, perceiver=perceive, poll_interval=0.05)
    app = create_app(backend)
    photo = picture()
    before = history(db)
    try:
        with live_server(app) as url, httpx.Client(base_url=url, timeout=60) as client:

            def send(i: int) -> int:
                if i % 3 == 0:
                    files = {"image": ("p.png", photo, "image/png")}
                    return client.post(f"/api/contexts/place{i % 2}/views", files=files).status_code
                if i % 3 == 1:
                    return client.post("/api/user-list", json=[f"item {i}", "milk"]).status_code
                content = f"bread\nitem {i}\n"
                headers = {"content-type": "text/plain"}
                return client.post("/api/user-list", content=content, headers=headers).status_code

            with ThreadPoolExecutor(max_workers=16) as pool:
                codes = list(pool.map(send, range(60)))
            assert codes == [200] * 60
            status = client.get("/api/status").json()
            assert (
                status["contexts"]["views"]["place0"] + status["contexts"]["views"]["place1"] == 20
            )
    finally:
        backend.close()
    after = history(db)
    assert after[: len(before)] == before
    new = after[len(before) :]
    assert [seq for seq, _, _ in after] == list(range(1, len(after) + 1))
    assert sorted(kind for _, kind, _ in new) == ["teach"] * 20 + ["user_list"] * 40
    lists = sorted(tuple(p["user_list"]) for _, kind, p in new if kind == "user_list")
    expected = sorted(
        (f"item {i}", "milk") if i % 3 == 1 else ("bread", f"item {i}") for i in range(60) if i % 3
    )
    assert lists == expected
    assert main(["check", "--db", str(db)]) == 0


# -- ctxmem serve -----------------------------------------------------------------------------
def _env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "CTXMEM_TOKEN"}
    env["PYTHONPATH"] = str(ROOT / "src") + os.pathsep + env.get("PYTHONPATH", "")
    env.update(extra)
    return env


@pytest.fixture
def serve(tmp_path: Path) -> Iterator[Any]:
    """Start ``ctxmem serve ARGS`` on a free port; yields (process, url)."""
    started: list[subprocess.Popen[str]] = []

    def start(*args: str, env: dict[str, str] | None = None) -> tuple[subprocess.Popen[str], str]:
        proc = subprocess.Popen(
            [sys.executable, "-m", "ctxmem", "serve", "--port", "0", "--no-browser", *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=_env() if env is None else env,
            cwd=tmp_path,
        )
        started.append(proc)
        assert proc.stdout is not None
        line = proc.stdout.readline()
        assert line.startswith("ctxmem serve: http://127.0.0.1:"), line + proc.stderr.read()
        return proc, line.split(": ", 1)[1].strip()

    yield start
    for proc in started:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)


def _stop(proc: subprocess.Popen[str], sig: int = signal.SIGTERM) -> tuple[int, str, str]:
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=30)
    return proc.returncode, out, err


def test_serve_prints_the_address_with_its_code_and_stops_cleanly(serve: Any) -> None:
    proc, url = serve("--demo")
    parts = urlparse(url)
    code = parse_qs(parts.query)["token"][0]
    base = f"{parts.scheme}://{parts.netloc}"
    assert len(code) >= 24
    assert httpx.get(f"{base}/api/status", timeout=30).json()["mode"] == "demo"
    assert httpx.post(f"{base}/api/robot/stop", timeout=30).status_code == 401
    ok = httpx.post(
        f"{base}/api/robot/stop", headers={"Authorization": f"Bearer {code}"}, timeout=30
    )
    assert ok.status_code == 200
    httpx.get(f"{base}/?token={code}", timeout=30)  # the page's address, as a browser opens it
    rc, out, err = _stop(proc)
    assert rc == 0, err
    assert code not in out and code not in err  # the first line, read above, is the only one


def test_serve_stops_on_ctrl_c_with_an_event_stream_open(serve: Any) -> None:
    proc, url = serve("--demo")
    base = url.split("/?")[0]
    thread, _ = _listen(f"{base}/api/events", "never")
    rc, _, err = _stop(proc, signal.SIGINT)
    thread.join(10)
    assert rc == 0, err
    assert not thread.is_alive()  # the stream ended with the server


def test_serve_on_a_database_with_the_users_code(serve: Any, tmp_path: Path) -> None:
    db = taught_database(tmp_path / "home.db")
    proc, url = serve("--db", str(db), env=_env(CTXMEM_TOKEN="my-own-code"))
    assert url.endswith("/?token=my-own-code")
    base = url.split("/?")[0]
    assert httpx.post(f"{base}/api/learn", timeout=30).status_code == 401
    auth = {"Authorization": "Bearer my-own-code"}
    assert httpx.post(f"{base}/api/learn", headers=auth, timeout=30).status_code == 200
    status = httpx.get(f"{base}/api/status", timeout=30).json()
    assert status["database"] == str(db) and status["auth"]["token_set"] is True
    rc, out, err = _stop(proc)
    assert rc == 0, err
    assert "my-own-code" not in out + err
    assert history(db)[-1][1] == "learn"


def test_serve_refuses_another_address_without_a_code(tmp_path: Path) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "ctxmem", "serve", "--demo", "--host", "0.0.0.0", "--no-browser"],
        capture_output=True,
        text=True,
        env=_env(),
        cwd=tmp_path,
        timeout=60,
    )
    assert proc.returncode == 2
    assert proc.stdout == ""
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and "access code" in lines[0] and "Nothing was started" in lines[0]


def test_a_port_in_use_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from ctxmem.cli.gui import _bind

    taken = _bind("127.0.0.1", 0)
    try:
        port = str(taken.getsockname()[1])
        assert main(["serve", "--demo", "--port", port, "--no-browser"]) == 1
    finally:
        taken.close()
    out, err = capsys.readouterr()
    assert out == "" and len(err.splitlines()) == 1 and f"port {port}" in err


def test_loopback_addresses() -> None:
    from ctxmem.cli.gui import is_loopback

    assert all(map(is_loopback, ["127.0.0.1", "127.1.2.3", "::1", "[::1]", "localhost"]))
    assert not any(map(is_loopback, ["0.0.0.0", "192.168.1.5", "::", "example.org"]))


def test_serve_connects_the_robot_it_is_given(tmp_path: Path) -> None:
    from tests.robot import fake_robot

    from ctxmem.cli import build_parser
    from ctxmem.cli.gui import _backend

    fake_robot.reset()
    db = taught_database(tmp_path / "home.db")
    poses = tmp_path / "poses.json"
    poses.write_text(
        '{"kitchen": {"x": 1, "y": 0, "yaw": 0}, "office": {"x": 2, "y": 1, "yaw": 0}}',
        encoding="utf-8",
    )
    args = build_parser().parse_args(
        [
            "serve",
            "--db",
            str(db),
            "--robot",
            "tests.robot.fake_robot:factory",
            "--poses",
            str(poses),
            "--perceiver",
            "tests.robot.fake_robot:perceive",
        ]
    )
    backend = _backend(args)
    try:
        assert backend.robot_state()["can_move"] is True
        assert backend.goto("kitchen") == {"arrived": True, "at": "kitchen"}
        taught = backend.teach("kitchen")
        assert sorted(d["label"] for d in taught["detections"]) == ["apple", "cereal", "milk"]
    finally:
        backend.close()
    assert fake_robot.WORLD["connections"] == [
        (
            ["kitchen", "office"],
            {
                "master": None,
                "node_name": "ctxmem",
                "camera_topic": "/head_camera/rgb/image_raw",
                "action": "move_base",
                "cmd_vel": "/cmd_vel",
                "timeout": 120.0,
            },
        )
    ]


def test_serve_without_a_robot_has_none(tmp_path: Path) -> None:
    from ctxmem.cli import build_parser
    from ctxmem.cli.gui import _backend

    args = build_parser().parse_args(["serve", "--db", str(tmp_path / "new.db")])
    backend = _backend(args)
    try:
        assert backend.robot_state()["connected"] is False and backend.perceiver is None
    finally:
        backend.close()
    assert (tmp_path / "new.db").is_file()  # created, as ctxmem teach creates one


def test_the_gui_modules_load_no_web_framework_until_served() -> None:
    code = (
        "import sys, ctxmem.gui, ctxmem.gui.backend, ctxmem.gui.render, ctxmem.cli.gui\n"
        "from ctxmem.cli import build_parser; build_parser()\n"
        "heavy = [m for m in ('fastapi', 'uvicorn', 'PIL', 'starlette') if m in sys.modules]\n"
        "assert not heavy, heavy\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, env=_env(), timeout=60)


def test_serve_without_the_gui_extra_says_what_to_install(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setitem(sys.modules, "uvicorn", None)  # as if it were not installed
    assert main(["serve", "--demo", "--no-browser"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and len(err.splitlines()) == 1
    assert "pip install 'ctxmem[gui]'" in err


def test_the_gui_extra_installs_what_its_guide_imports() -> None:
    import tomllib

    root = Path(__file__).parents[2]
    project = tomllib.loads((root / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    gui = project["optional-dependencies"]["gui"]
    names = {re.split(r"[\[<>=!~; ]", requirement, maxsplit=1)[0].lower() for requirement in gui}
    guide = (root / "docs" / "gui.md").read_text(encoding="utf-8")
    # the guide drives the app through FastAPI's TestClient, which needs httpx
    assert "from fastapi.testclient import TestClient" in guide
    assert {"fastapi", "httpx"} <= names, names


def test_a_quiet_stream_pings(monkeypatch: pytest.MonkeyPatch) -> None:
    import ctxmem.gui.app as gui_app

    monkeypatch.setattr(gui_app, "PING_SECONDS", 0.5)
    backend = DemoBackend()
    app = create_app(backend)
    try:
        with live_server(app) as url, httpx.stream("GET", f"{url}/api/events", timeout=20) as r:
            lines = r.iter_lines()
            assert next(lines) == "retry: 2000"
            assert ": ping" in (next(lines) for _ in range(10))
    finally:
        backend.close()
