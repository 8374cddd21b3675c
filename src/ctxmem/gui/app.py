"""The GUI's REST API and page: a FastAPI app around a :class:`~ctxmem.gui.backend.Backend`.

:func:`create_app` serves the page (``gui/static/``) at ``/`` and ``/static/...``, the
API under ``/api`` and its OpenAPI document at ``/openapi.json``. Every error is
JSON, ``{"error": CODE, "detail": MESSAGE}``, with its status:

======  ==========================  =================================================
status  code                        when
======  ==========================  =================================================
400     ``bad_request``             a malformed body or upload (JSON, text, image)
401     ``unauthorized``            the access code is missing or wrong
403     ``forbidden``               a state-changing request sent by another web site
404     ``not_found``               an unknown item, place or path
409     ``conflict``                not learned yet, nothing taught, the robot is busy
413     ``too_large``               a body over its limit (a list 64 KiB, an image 10 MiB)
415     ``unsupported_media_type``  a body of a type the endpoint does not read
422     ``invalid``                 a well-formed request whose value is refused
503     ``no_robot``                the endpoint needs a robot or camera there is not
======  ==========================  =================================================

The robot-moving endpoints always need the access code (``Authorization: Bearer
CODE``); every other state-changing endpoint needs it when the user set one. Codes
are compared in constant time. A refused request changes nothing.
"""

from __future__ import annotations

import json
import secrets
import time
from collections.abc import AsyncIterator, Awaitable, Callable, Iterable
from pathlib import Path
from typing import Any

from ctxmem import __version__
from ctxmem._optional import require
from ctxmem._validation import must
from ctxmem.exceptions import CtxmemError, ValidationError
from ctxmem.gui.backend import Backend, DemoBackend


def _require_extra() -> None:
    """Import the ``gui`` extra's packages, or :class:`MissingDependencyError`."""
    require("fastapi", "gui")
    try:  # python-multipart's module; before 0.0.13 it was called multipart
        import python_multipart  # noqa: F401
    except ImportError:
        require("multipart", "gui")
    require("PIL.Image", "gui")


_require_extra()

from fastapi import Depends, FastAPI, Request  # noqa: E402  # after the install hint
from fastapi.exceptions import RequestValidationError  # noqa: E402
from fastapi.responses import FileResponse, JSONResponse, Response, StreamingResponse  # noqa: E402
from fastapi.staticfiles import StaticFiles  # noqa: E402
from fastapi.types import DecoratedCallable  # noqa: E402
from pydantic import BaseModel  # noqa: E402
from starlette.concurrency import run_in_threadpool  # noqa: E402
from starlette.datastructures import UploadFile  # noqa: E402
from starlette.exceptions import HTTPException as StarletteHTTPException  # noqa: E402

from ctxmem.gui.bodies import (  # noqa: E402
    MAX_IMAGE_BYTES,
    MAX_IMAGE_SIDE,
    MAX_LIST_BYTES,
    MAX_OTHER_BYTES,
    decode_image,
    media_type,
    nonblank_lines,
    parse_json,
    read_form,
    too_large,
    utf8_text,
)
from ctxmem.gui.errors import ApiError, error_response, status_of  # noqa: E402
from ctxmem.gui.guard import Guard, check_access, checked_token  # noqa: E402
from ctxmem.gui.schemas import (  # noqa: E402
    DayModel,
    DriveBody,
    DropViewModel,
    ForgetModel,
    GotoBody,
    GotoModel,
    LearnModel,
    OkModel,
    RenameBody,
    RenameModel,
    ResetModel,
    StatusModel,
    TeachModel,
    UserListBody,
    UserListModel,
    ViewsModel,
    VisitModel,
    error_responses,
    json_body,
)

__all__ = [
    "MAX_IMAGE_BYTES",
    "MAX_IMAGE_SIDE",
    "MAX_LIST_BYTES",
    "MAX_OTHER_BYTES",
    "STATIC_DIR",
    "ApiError",
    "create_app",
]

#: The page's files.
STATIC_DIR = Path(__file__).parent / "static"
#: Seconds between two ``: ping`` comments of the event stream.
PING_SECONDS = 15.0


# -- the app -------------------------------------------------------------------------------------
def create_app(
    backend: Backend,
    *,
    token: str | None = None,
    robot_token: str | None = None,
    static_dir: str | Path | None = None,
    hosts: Iterable[str] | None = None,
) -> FastAPI:
    """The GUI's web app on ``backend`` (see the module's notes for its errors).

    Parameters
    ----------
    backend : Backend
        What the API does; its poller is started here. The caller closes it.
    token : str, optional
        The user's access code: when set, every state-changing request needs it.
    robot_token : str, optional
        The code the robot-moving endpoints need (always): ``token`` when that is
        set, else this, else a new random one (``app.state.robot_token``).
    static_dir : str or Path, optional
        The page's folder (default: the package's ``gui/static``).
    hosts : iterable of str, optional
        The host names requests may be addressed to (``Host`` header, without the
        port): others are refused (403), so a web site whose name is re-pointed to
        this computer cannot use the API. Default: any (``ctxmem serve`` on
        127.0.0.1 gives ``localhost``, ``127.0.0.1`` and ``::1``).

    Returns
    -------
    fastapi.FastAPI

    Raises
    ------
    ValidationError
        A code is not 8 to 256 URL-safe characters, or ``backend`` is not a Backend.

    Examples
    --------
    >>> from fastapi.testclient import TestClient
    >>> from ctxmem.gui.backend import DemoBackend
    >>> backend = DemoBackend()
    >>> client = TestClient(create_app(backend, robot_token="example-code"))
    >>> client.get("/api/status").json()["mode"]
    'demo'
    >>> client.post("/api/robot/stop").status_code
    401
    >>> backend.close()
    """
    if not isinstance(backend, Backend):
        raise ValidationError(must("backend", "create_app", "a Backend", backend))
    user_token = checked_token(token, "token")
    moving_token = checked_token(robot_token, "robot_token")
    if user_token is not None:
        moving_token = user_token
    elif moving_token is None:
        moving_token = secrets.token_urlsafe(24)
    static = STATIC_DIR if static_dir is None else Path(static_dir)

    app = FastAPI(
        title="ctxmem",
        version=__version__,
        summary="The grocery reminder's GUI: the camera view, the list and why, teaching, "
        "the robot.",
        docs_url=None,  # the interactive pages load scripts from a CDN; the page works offline
        redoc_url=None,
        openapi_url="/openapi.json",
    )
    app.state.backend = backend
    app.state.robot_token = moving_token
    allowed = None if hosts is None else frozenset(h.strip("[]").lower() for h in hosts)
    app.add_middleware(Guard, hosts=allowed)

    # -- errors ------------------------------------------------------------------------
    @app.exception_handler(ApiError)
    async def _api_error(request: Request, e: ApiError) -> JSONResponse:
        return error_response(e.status, e.detail, e.headers)

    @app.exception_handler(CtxmemError)
    async def _ctxmem_error(request: Request, e: CtxmemError) -> JSONResponse:
        return error_response(status_of(e), str(e))

    @app.exception_handler(StarletteHTTPException)
    async def _http_error(request: Request, e: StarletteHTTPException) -> JSONResponse:
        detail = {
            404: "There is nothing at this address.",
            405: f"This address does not take a {request.method} request.",
        }.get(e.status_code, str(e.detail))
        return error_response(e.status_code, detail, e.headers)

    @app.exception_handler(RequestValidationError)
    async def _invalid(request: Request, e: RequestValidationError) -> JSONResponse:
        parts = []
        for err in e.errors():
            where = ".".join(str(x) for x in err.get("loc", ()) if x not in ("body", "path"))
            parts.append(f"{where}: {err.get('msg', 'invalid')}" if where else err.get("msg", ""))
        return error_response(422, "; ".join(parts) or "The request is invalid.")

    # -- access --------------------------------------------------------------------------
    async def user_access(request: Request) -> None:
        check_access(request, user_token)

    async def robot_access(request: Request) -> None:
        check_access(request, moving_token)

    def post(
        path: str,
        summary: str,
        model: type[BaseModel],
        access: Callable[[Request], Awaitable[None]],
        statuses: tuple[int, ...],
        *,
        method: str = "post",
        **extra: Any,
    ) -> Callable[[DecoratedCallable], DecoratedCallable]:
        """A state-changing endpoint (``POST``, or ``method``): answers ``model``, needs
        ``access``, refuses with the errors of ``statuses``."""
        return getattr(app, method)(  # type: ignore[no-any-return]
            path,
            summary=summary,
            response_model=model,
            dependencies=[Depends(access)],
            responses=error_responses(*statuses),
            **extra,
        )

    def delete(
        path: str, summary: str, model: type[BaseModel], statuses: tuple[int, ...]
    ) -> Callable[[DecoratedCallable], DecoratedCallable]:
        """A state-changing ``DELETE``, with the user's access code."""
        return post(path, summary, model, user_access, statuses, method="delete")

    def demo(
        path: str, summary: str, model: type[BaseModel]
    ) -> Callable[[DecoratedCallable], DecoratedCallable]:
        """An endpoint of the demo only (404 outside it)."""
        return post(path, summary, model, user_access, (401, 403, 404))

    def _demo_only() -> DemoBackend:
        if not isinstance(backend, DemoBackend):
            raise ApiError(404, "not_found", "This is only in the demo ('ctxmem serve --demo').")
        return backend

    def _status() -> dict[str, Any]:
        doc = backend.status()
        doc["auth"] = {"token_set": user_token is not None, "robot_needs_token": True}
        return doc

    # -- the page --------------------------------------------------------------------------
    @app.get("/", include_in_schema=False)
    async def index() -> Response:
        page = static / "index.html"
        if not page.is_file():
            raise ApiError(404, "not_found", "The page is not installed (gui/static/index.html).")
        return FileResponse(page, headers={"Cache-Control": "no-store"})

    app.mount("/static", StaticFiles(directory=static, check_dir=False), name="static")

    # -- reading ----------------------------------------------------------------------------
    @app.get(
        "/api/status",
        summary="Places, learned or not, today's day, the list, the robot",
        response_model=StatusModel,
    )
    def status() -> dict[str, Any]:
        """What the page shows: the places, whether they are learned, today's logical
        day, the list, the robot and, in the demo, where the simulation stands."""
        return _status()

    @app.get(
        "/api/report",
        summary="The latest report, each item with why",
        response_model=dict[str, Any],
    )
    def report() -> dict[str, Any]:
        """The ``ctxmem status --json`` document (format ``ctxmem.status/1``): each item
        with its probability (where the reasoner gives one), strength, last seen (day,
        place), where it is expected, a spare in storage, and the explanation."""
        return backend.report()

    @app.get(
        "/api/items/{name}",
        summary="One item's timeline",
        response_model=dict[str, Any],
        responses=error_responses(404),
    )
    def item(name: str) -> dict[str, Any]:
        """The ``ctxmem history --item NAME --json`` document: each patrol view that saw
        the item or should have (of places where it is expected), and the reports naming
        it."""
        return backend.item(name)

    @app.get(
        "/api/camera.jpg",
        summary="The latest camera picture with the detections drawn",
        response_class=Response,
        responses={200: {"content": {"image/jpeg": {}}}, **error_responses(404)},
    )
    def camera() -> Response:
        """The latest frame (in the demo, the picture of the simulated view) with a box
        for each detection; 404 before the first."""
        data = backend.camera_jpeg()
        if data is None:
            raise ApiError(404, "not_found", "There is no camera picture yet.")
        return Response(data, media_type="image/jpeg", headers={"Cache-Control": "no-store"})

    @app.get(
        "/api/events",
        summary="Server-sent events: views, reports, the list, the robot",
        response_class=StreamingResponse,
        responses={200: {"content": {"text/event-stream": {}}}},
    )
    async def events(request: Request) -> StreamingResponse:
        """A ``text/event-stream``: ``view`` (a new patrol view: day, context, labels),
        ``report`` (day, missing, in_storage, unchecked), ``list`` (the list changed),
        ``robot`` (at, busy) and ``status`` (anything else: fetch /api/status again); a
        ``: ping`` comment every 15 s."""
        sub = backend.events.subscribe()

        async def stream() -> AsyncIterator[str]:
            try:
                yield f"retry: 2000\n: ctxmem {backend.events.seq}\n\n"
                last = time.monotonic()
                while True:
                    event = await run_in_threadpool(sub.get, 1.0)
                    if event is None:
                        if sub.closed:
                            return
                        if time.monotonic() - last >= PING_SECONDS:
                            last = time.monotonic()
                            yield ": ping\n\n"
                        continue
                    if sub.overflowed:
                        sub.overflowed = False
                        yield 'event: status\ndata: {"kind": "missed"}\n\n'
                    data = json.dumps(event.data, ensure_ascii=False)
                    yield f"id: {event.seq}\nevent: {event.name}\ndata: {data}\n\n"
            finally:
                sub.close()

        return StreamingResponse(
            stream(),
            media_type="text/event-stream",
            headers={"Cache-Control": "no-store", "X-Accel-Buffering": "no"},
        )

    # -- teaching and the list ------------------------------------------------------------
    @post(
        "/api/contexts/{name}/views",
        "Teach one view of a place",
        TeachModel,
        user_access,
        (400, 401, 403, 404, 409, 413, 415, 422, 503),
        openapi_extra={
            "requestBody": {
                "required": False,
                "content": {
                    "multipart/form-data": {
                        "schema": {
                            "type": "object",
                            "properties": {"image": {"type": "string", "format": "binary"}},
                            "required": ["image"],
                        }
                    },
                    "image/jpeg": {"schema": {"type": "string", "format": "binary"}},
                    "image/png": {"schema": {"type": "string", "format": "binary"}},
                },
            }
        },
    )
    async def teach(name: str, request: Request) -> dict[str, Any]:
        """With no body, from the current camera frame through perception (in the demo,
        the simulated view: the robot goes there first); with a photo (multipart field
        ``image``, or a JPEG or PNG body, at most 10 MiB and 8000 × 8000 pixels),
        through perception."""
        body = await request.body()
        kind, _ = media_type(request)
        image = None
        if body:
            if kind == "multipart/form-data":
                form = await read_form(request, body, MAX_LIST_BYTES)
                upload = form.get("image")
                if not isinstance(upload, UploadFile):
                    raise ApiError(
                        400, "bad_request", "The form must hold the photo in a field 'image'."
                    )
                data = await upload.read(MAX_IMAGE_BYTES + 1)
                image = decode_image(data, upload.content_type)
            elif kind in ("image/jpeg", "image/png"):
                image = decode_image(body, kind)
            else:
                raise ApiError(
                    415,
                    "unsupported_media_type",
                    "Send a photo as multipart/form-data (field 'image'), image/jpeg or "
                    f"image/png, or nothing to use the camera. Got {kind or 'no type'!r}.",
                )
        result: dict[str, Any] = await run_in_threadpool(backend.teach, name, image)
        return result

    @app.get(
        "/api/contexts/{name}",
        summary="A taught place's views",
        response_model=ViewsModel,
        responses=error_responses(404, 422),
    )
    def views(name: str) -> dict[str, Any]:
        """The items of each taught view of the place, numbered from 0 as
        ``DELETE /api/contexts/{name}/views/{index}`` takes them."""
        return backend.views(name)

    @delete("/api/contexts/{name}", "Forget a place", ForgetModel, (401, 403, 404, 409, 422))
    def forget(name: str) -> dict[str, Any]:
        """Forget a taught place: its views and its patrol views not yet reported; a
        learned memory learns again at once, keeping what it believes of every item
        still taught. Recorded: a reopened database has forgotten it too. 409 for the
        last patrolled place of a learned memory, and in the demo."""
        return backend.forget_context(name)

    @post(
        "/api/contexts/{name}/rename",
        "Rename a place",
        RenameModel,
        user_access,
        (400, 401, 403, 404, 409, 415, 422),
        openapi_extra=json_body(RenameBody),
    )
    async def rename(name: str, request: Request) -> dict[str, Any]:
        """Rename a taught place to ``{"to": "new name"}``, keeping its views, patrol
        views and beliefs; 422 when another place has that name. Recorded."""
        value = await _object(request)
        if set(value) != {"to"}:
            raise ApiError(422, "invalid", 'The body must be {"to": "pantry"}.')
        result: dict[str, Any] = await run_in_threadpool(backend.rename_context, name, value["to"])
        return result

    @delete(
        "/api/contexts/{name}/views/{index}",
        "Drop one taught view",
        DropViewModel,
        (401, 403, 404, 409, 422),
    )
    def drop_view(name: str, index: int) -> dict[str, Any]:
        """Drop view ``index`` (from 0, as ``GET /api/contexts/{name}`` lists them) of a
        taught place; its last view takes the place with it. Recorded."""
        return backend.drop_view(name, index)

    @post("/api/learn", "Learn the taught places", LearnModel, user_access, (401, 403, 409))
    def learn() -> dict[str, Any]:
        """Learn the places from their views (SUSTAIN); 409 when nothing was taught."""
        return backend.learn()

    @post("/api/reset", "Reset after shopping", ResetModel, user_access, (401, 403, 409))
    def reset() -> dict[str, Any]:
        """Empty the list and the short-term memory (the list's history is kept)."""
        out = backend.reset()
        out["status"] = _status()
        return out

    @post(
        "/api/user-list",
        "Compare the user's own list with the robot's",
        UserListModel,
        user_access,
        (400, 401, 403, 413, 415, 422),
        openapi_extra={
            "requestBody": {
                "required": True,
                "content": {
                    "application/json": {"schema": UserListBody.model_json_schema()},
                    "text/plain": {"schema": {"type": "string"}},
                    "multipart/form-data": {
                        "schema": {
                            "type": "object",
                            "properties": {"file": {"type": "string", "format": "binary"}},
                            "required": ["file"],
                        }
                    },
                },
            }
        },
    )
    async def user_list(request: Request) -> dict[str, Any]:
        """The list as JSON (``{"items": [...]}`` or a list of strings), as text (one
        item a line) or as an uploaded text file (field ``file``), at most 64 KiB of
        UTF-8. Returns what the robot would add and the items it does not know; the
        list is recorded."""
        body = await request.body()
        kind, params = media_type(request)
        charset = params.get("charset", "utf-8")
        if kind == "application/json":
            if len(body) > MAX_LIST_BYTES:
                raise ApiError(413, "too_large", too_large(MAX_LIST_BYTES))
            value = parse_json(body)
            items = value.get("items") if isinstance(value, dict) else value
            if not isinstance(items, list) or (isinstance(value, dict) and set(value) != {"items"}):
                raise ApiError(
                    422,
                    "invalid",
                    'The list must be {"items": ["milk", ...]} or ["milk", ...].',
                )
        elif kind == "text/plain":
            if charset not in ("utf-8", "utf8", "us-ascii"):
                raise ApiError(
                    415, "unsupported_media_type", f"The list must be UTF-8 text. Got {charset!r}."
                )
            if len(body) > MAX_LIST_BYTES:
                raise ApiError(413, "too_large", too_large(MAX_LIST_BYTES))
            items = nonblank_lines(utf8_text(body, "list"))
        elif kind == "multipart/form-data":
            form = await read_form(request, body, MAX_LIST_BYTES)
            upload = form.get("file")
            if not isinstance(upload, UploadFile):
                raise ApiError(400, "bad_request", "The form must hold the list in a field 'file'.")
            part = (upload.content_type or "text/plain").split(";")[0].strip().lower()
            if not (part.startswith("text/") or part == "application/octet-stream"):
                raise ApiError(
                    415,
                    "unsupported_media_type",
                    f"The list must be a text file, one item a line. Got a file of type {part!r}.",
                )
            data = await upload.read(MAX_LIST_BYTES + 1)
            if len(data) > MAX_LIST_BYTES:
                raise ApiError(413, "too_large", too_large(MAX_LIST_BYTES))
            items = nonblank_lines(utf8_text(data, "list file"))
        else:
            raise ApiError(
                415,
                "unsupported_media_type",
                "Send the list as application/json, text/plain or multipart/form-data "
                f"(field 'file'). Got {kind or 'no type'!r}.",
            )
        result: dict[str, Any] = await run_in_threadpool(backend.user_list, items)
        return result

    # -- the robot ----------------------------------------------------------------------------
    async def _object(request: Request) -> dict[str, Any]:
        kind, _ = media_type(request)
        if kind != "application/json":
            raise ApiError(
                415, "unsupported_media_type", f"Send application/json. Got {kind or 'no type'!r}."
            )
        value = parse_json(await request.body())
        if not isinstance(value, dict):
            raise ApiError(422, "invalid", "The body must be a JSON object.")
        return value

    @post(
        "/api/robot/goto",
        "Drive to a place",
        GotoModel,
        robot_access,
        (400, 401, 403, 409, 415, 422, 503),
        openapi_extra=json_body(GotoBody),
    )
    async def goto(request: Request) -> dict[str, Any]:
        """Drive to ``{"context": name}`` through the robot's navigator; always needs the
        access code."""
        value = await _object(request)
        if set(value) != {"context"}:
            raise ApiError(422, "invalid", 'The body must be {"context": "kitchen"}.')
        result: dict[str, Any] = await run_in_threadpool(backend.goto, value["context"])
        return result

    @post(
        "/api/robot/drive",
        "Drive by hand",
        OkModel,
        robot_access,
        (400, 401, 403, 415, 422, 503),
        openapi_extra=json_body(DriveBody),
    )
    async def drive(request: Request) -> dict[str, Any]:
        """Drive at ``{"linear": m/s, "angular": rad/s}`` (at most 1 m/s and 2 rad/s)
        until the next command; always needs the access code."""
        value = await _object(request)
        if set(value) != {"linear", "angular"}:
            raise ApiError(422, "invalid", 'The body must be {"linear": 0.2, "angular": 0.0}.')
        result: dict[str, Any] = await run_in_threadpool(
            backend.drive, value["linear"], value["angular"]
        )
        return result

    @post("/api/robot/stop", "Stop at once", OkModel, robot_access, (401, 403, 503))
    def stop() -> dict[str, Any]:
        """Stop the robot; always needs the access code."""
        return backend.stop()

    # -- the demo ------------------------------------------------------------------------------
    @demo("/api/demo/next-visit", "Demo: the simulated robot's next patrol visit", VisitModel)
    def next_visit() -> dict[str, Any]:
        """One patrol visit; when the day's visits are done, the day is closed first
        (``closed``: its report) and the next day begins. 404 outside the demo."""
        return _demo_only().next_visit()

    @demo("/api/demo/next-day", "Demo: the rest of the day and its end", DayModel)
    def next_day() -> dict[str, Any]:
        """The day's remaining visits and the end of the day (``report`` when the
        short-term memory was processed). 404 outside the demo."""
        return _demo_only().next_day()

    backend.start()
    return app
