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

import hmac
import json
import secrets
import time
from collections.abc import AsyncIterator, Iterable, Mapping
from io import BytesIO
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from ctxmem import __version__
from ctxmem._optional import require
from ctxmem._validation import must
from ctxmem.exceptions import (
    CtxmemError,
    EmptyMemoryError,
    MissingDependencyError,
    NotFittedError,
    RobotError,
    StoreError,
    UnknownContextError,
    UnknownLabelError,
    ValidationError,
)

if TYPE_CHECKING:
    from ctxmem.gui.backend import Backend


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
from pydantic import BaseModel, ConfigDict, Field  # noqa: E402
from starlette.concurrency import run_in_threadpool  # noqa: E402
from starlette.datastructures import UploadFile  # noqa: E402
from starlette.exceptions import HTTPException as StarletteHTTPException  # noqa: E402
from starlette.types import ASGIApp, Message, Receive, Scope, Send  # noqa: E402

__all__ = [
    "MAX_IMAGE_BYTES",
    "MAX_IMAGE_SIDE",
    "MAX_LIST_BYTES",
    "STATIC_DIR",
    "ApiError",
    "create_app",
]

#: The largest user's list read (a JSON or text body, or an uploaded file): 64 KiB.
MAX_LIST_BYTES = 64 * 1024
#: The largest photo read: 10 MiB.
MAX_IMAGE_BYTES = 10 * 1024 * 1024
#: The widest and tallest photo read, in pixels.
MAX_IMAGE_SIDE = 8000
#: The largest body of any other request.
MAX_OTHER_BYTES = 64 * 1024
#: What a multipart envelope may add to its file.
_MULTIPART_SLACK = 64 * 1024
#: The page's files.
STATIC_DIR = Path(__file__).parent / "static"
#: Seconds between two ``: ping`` comments of the event stream.
PING_SECONDS = 15.0

_MIN_TOKEN, _MAX_TOKEN = 8, 256
_TOKEN_CHARS = frozenset("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-._~")
_SECURITY_HEADERS = [
    (b"x-content-type-options", b"nosniff"),
    (b"referrer-policy", b"no-referrer"),  # the page's URL carries the access code
    (b"x-frame-options", b"DENY"),
    (b"content-security-policy", b"frame-ancestors 'none'"),
]


# -- errors --------------------------------------------------------------------------------
class ApiError(Exception):
    """An HTTP error with its JSON body ``{"error": code, "detail": detail}``.

    Parameters
    ----------
    status : int
    code : str
    detail : str
    headers : mapping, optional
    """

    def __init__(
        self, status: int, code: str, detail: str, headers: Mapping[str, str] | None = None
    ) -> None:
        super().__init__(detail)
        self.status, self.code, self.detail = status, code, detail
        self.headers = dict(headers or {})


_CODES = {
    400: "bad_request",
    401: "unauthorized",
    403: "forbidden",
    404: "not_found",
    405: "method_not_allowed",
    409: "conflict",
    413: "too_large",
    415: "unsupported_media_type",
    422: "invalid",
    503: "no_robot",
}


def _error(status: int, detail: str, headers: Mapping[str, str] | None = None) -> JSONResponse:
    return JSONResponse(
        {"error": _CODES.get(status, "error"), "detail": detail},
        status_code=status,
        headers=dict(headers or {}),
    )


def _status_of(e: CtxmemError) -> int:
    from ctxmem.gui.backend import BusyError

    if isinstance(e, (UnknownLabelError, UnknownContextError)):
        return 404
    if isinstance(e, ValidationError):
        return 422
    if isinstance(e, (NotFittedError, EmptyMemoryError, StoreError, BusyError)):
        return 409
    if isinstance(e, (RobotError, MissingDependencyError)):
        return 503
    return 422


# -- the models of the OpenAPI document ------------------------------------------------------
class ErrorBody(BaseModel):
    """Every error's body."""

    error: str = Field(description="A code: bad_request, unauthorized, not_found, ...")
    detail: str = Field(description="What went wrong, in words a user understands")


class ContextsModel(BaseModel):
    """The taught places."""

    patrolled: list[str]
    storage: list[str]
    views: dict[str, int] = Field(description="Views taught of each place")


class ListModel(BaseModel):
    """The grocery list of the latest report."""

    day: int | None
    to_buy: list[str]
    in_storage: list[str]


class RobotModel(BaseModel):
    """The robot, as the page shows it."""

    connected: bool
    can_move: bool = Field(description="Go to a place works")
    can_drive: bool = Field(description="Driving by hand (arrows, STOP) works")
    at: str | None
    busy: bool
    linear: float | None = None
    angular: float | None = None


class DemoModel(BaseModel):
    """Where the simulation stands (demo only)."""

    scenario: str
    seed: int
    week: int
    day: int = Field(description="The day of the week, 0 before the first")
    visits_today: int
    visits_per_day: int
    days_per_week: int
    user_list: list[str] = Field(description="The scenario's own user list, to try")


class AuthModel(BaseModel):
    """Which requests need the access code."""

    token_set: bool = Field(description="Every state-changing request needs the code")
    robot_needs_token: bool = True


class StatusModel(BaseModel):
    """``GET /api/status``."""

    model_config = ConfigDict(populate_by_name=True)

    mode: Literal["demo", "database"]
    database: str | None
    day: int | None = Field(description="Today's logical day")
    last_closed_day: int | None
    learned: bool
    contexts: ContextsModel
    items: list[str] = Field(description="Every item the household was taught")
    can_teach_photo: bool = Field(
        description="A place can be taught from an uploaded photo (there is a perceiver)"
    )
    list_: ListModel = Field(alias="list")
    robot: RobotModel
    demo: DemoModel | None
    auth: AuthModel
    events: int = Field(description="The number of the last event of /api/events")


class DetectionModel(BaseModel):
    """One detection."""

    label: str
    confidence: float
    box: list[float] | None


class TeachModel(BaseModel):
    """``POST /api/contexts/{name}/views``."""

    context: str
    views: int = Field(description="Views taught of this place in all")
    detections: list[DetectionModel]


class LearnModel(BaseModel):
    """``POST /api/learn``."""

    contexts: list[str]
    clusters: dict[str, int]
    items: list[str]


class ResetModel(BaseModel):
    """``POST /api/reset``."""

    reset: bool
    status: StatusModel


class UserListModel(BaseModel):
    """``POST /api/user-list``."""

    user_list: list[str] = Field(description="The list as compared (tidied, repeats once)")
    robot_adds: list[str] = Field(description="What the robot believes to buy that it lacks")
    unknown: list[str] = Field(description="Items the robot was never taught")


class UserListBody(BaseModel):
    """A user's list as JSON (a bare list of strings is read too)."""

    items: list[str]


class GotoBody(BaseModel):
    """Where to drive."""

    context: str


class DriveBody(BaseModel):
    """Speeds of manual driving."""

    linear: float = Field(ge=-1.0, le=1.0, description="m/s")
    angular: float = Field(ge=-2.0, le=2.0, description="rad/s")


class GotoModel(BaseModel):
    """``POST /api/robot/goto``."""

    arrived: bool
    at: str | None


class OkModel(BaseModel):
    """A command was taken."""

    ok: bool


class VisitModel(BaseModel):
    """One simulated patrol visit."""

    day: int
    context: str | None
    labels: list[str]
    week: int | None = None
    day_of_week: int | None = None
    visit: int | None = None
    closed: ListModel | None = None


class DayVisitModel(BaseModel):
    """One visit of a simulated day."""

    day: int
    context: str | None
    labels: list[str]


class DayModel(BaseModel):
    """The rest of a simulated day, and its end."""

    day: int | None
    week: int
    day_of_week: int
    visits: list[DayVisitModel]
    report: ListModel | None


def _errors(*statuses: int) -> dict[int | str, dict[str, Any]]:
    return {s: {"model": ErrorBody, "description": _CODES[s]} for s in statuses}


def _json_body(model: type[BaseModel], media: str = "application/json") -> dict[str, Any]:
    return {
        "requestBody": {
            "required": True,
            "content": {media: {"schema": model.model_json_schema()}},
        }
    }


# -- limits and headers ------------------------------------------------------------------------
class _TooLarge(Exception):
    pass


def _limit_of(path: str) -> int:
    if path.startswith("/api/contexts/"):
        return MAX_IMAGE_BYTES + _MULTIPART_SLACK
    if path == "/api/user-list":
        return MAX_LIST_BYTES + _MULTIPART_SLACK
    return MAX_OTHER_BYTES


def _too_large(limit: int) -> str:
    return f"The request is larger than this endpoint reads ({limit // 1024:,} KiB at most)."


def _host_name(host: bytes) -> str:
    """The name of a ``Host`` header, without its port (``[::1]:8765`` -> ``::1``)."""
    text = host.decode("latin-1").strip().lower()
    if text.startswith("["):
        return text[1:].partition("]")[0]
    return text.rpartition(":")[0] if text.count(":") == 1 else text


class _Guard:
    """Refuses a request for another host name (a web site that re-points its name to this
    computer), a body over its limit before reading it (by its length, else as it arrives),
    and adds the security headers to every response."""

    def __init__(self, app: ASGIApp, hosts: frozenset[str] | None = None) -> None:
        self.app = app
        self.hosts = hosts

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        limit = _limit_of(scope["path"])
        headers = dict(scope.get("headers") or [])
        started = False

        async def guarded_send(message: Message) -> None:
            nonlocal started
            if message["type"] == "http.response.start":
                started = True
                message = {**message, "headers": [*message.get("headers", []), *_SECURITY_HEADERS]}
            await send(message)

        if self.hosts is not None and _host_name(headers.get(b"host", b"")) not in self.hosts:
            await _error(403, "This server does not answer to that address.")(
                scope, receive, guarded_send
            )
            return
        length = headers.get(b"content-length")
        if length is not None:
            try:
                n = int(length)
            except ValueError:
                await _error(400, "The Content-Length header is not a number.")(
                    scope, receive, guarded_send
                )
                return
            if n > limit:
                await _error(413, _too_large(limit))(scope, receive, guarded_send)
                return
        received = 0

        async def limited_receive() -> Message:
            nonlocal received
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > limit:
                    raise _TooLarge
            return message

        try:
            await self.app(scope, limited_receive, guarded_send)
        except _TooLarge:
            if started:
                raise
            await _error(413, _too_large(limit))(scope, receive, guarded_send)


# -- reading bodies ----------------------------------------------------------------------------
def _media_type(request: Request) -> tuple[str, dict[str, str]]:
    raw = request.headers.get("content-type", "")
    kind, *params = raw.split(";")
    out = {}
    for p in params:
        k, _, v = p.partition("=")
        out[k.strip().lower()] = v.strip().strip('"').lower()
    return kind.strip().lower(), out


def _utf8(data: bytes, what: str) -> str:
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise ApiError(
            400,
            "bad_request",
            f"The {what} is not UTF-8 text (byte {e.start} cannot be read); save it as UTF-8 "
            "and send it again.",
        ) from None


def _parse_json(data: bytes) -> Any:
    try:
        return json.loads(_utf8(data, "JSON body"))
    except json.JSONDecodeError as e:
        raise ApiError(
            400,
            "bad_request",
            f"The body is not valid JSON: {e.msg} (line {e.lineno}, column {e.colno}).",
        ) from None


async def _form(request: Request, body: bytes, max_part: int) -> Any:
    """The multipart form of ``body`` (already read, so its size was checked)."""

    async def replay() -> Message:
        return {"type": "http.request", "body": body, "more_body": False}

    try:
        return await Request(request.scope, replay).form(
            max_files=1, max_fields=8, max_part_size=max_part
        )
    except StarletteHTTPException as e:  # the parser's own refusal of a malformed form
        raise ApiError(400, "bad_request", f"The form cannot be read: {e.detail}") from None


def _lines(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.strip()]


def _decode_image(data: bytes, content_type: str | None) -> np.ndarray[Any, np.dtype[np.uint8]]:
    """An uploaded photo as RGB ``uint8``, or :class:`ApiError` (400, 413 or 415)."""
    image_mod = require("PIL.Image", "gui")
    if content_type and content_type.split(";")[0].strip().lower() not in (
        "image/jpeg",
        "image/png",
        "application/octet-stream",
    ):
        raise ApiError(
            415,
            "unsupported_media_type",
            f"The photo must be a JPEG or PNG picture. Got a file of type {content_type!r}.",
        )
    if not data:
        raise ApiError(400, "bad_request", "The photo is empty.")
    if len(data) > MAX_IMAGE_BYTES:
        raise ApiError(
            413,
            "too_large",
            f"The photo must be at most {MAX_IMAGE_BYTES // 2**20} MiB. Got "
            f"{len(data) / 2**20:.1f} MiB.",
        )
    try:
        img = image_mod.open(BytesIO(data))
    except image_mod.DecompressionBombError:
        raise ApiError(
            413,
            "too_large",
            f"The photo must be at most {MAX_IMAGE_SIDE} × {MAX_IMAGE_SIDE} pixels. Got one "
            "far larger.",
        ) from None
    except Exception:
        raise ApiError(
            400,
            "bad_request",
            "The photo cannot be read: it is not a JPEG or PNG picture, or it is damaged.",
        ) from None
    with img:
        if img.format not in ("JPEG", "PNG"):
            raise ApiError(
                415,
                "unsupported_media_type",
                f"The photo must be a JPEG or PNG picture. Got a {img.format} picture.",
            )
        width, height = img.size
        if width > MAX_IMAGE_SIDE or height > MAX_IMAGE_SIDE or width < 1 or height < 1:
            raise ApiError(
                413,
                "too_large",
                f"The photo must be at most {MAX_IMAGE_SIDE} × "
                f"{MAX_IMAGE_SIDE} pixels. Got {width} × {height}.",
            )
        try:
            rgb = img.convert("RGB")
        except Exception:
            raise ApiError(
                400, "bad_request", "The photo cannot be read: the file is damaged or cut short."
            ) from None
    return np.asarray(rgb, dtype=np.uint8).copy()


def _checked_token(value: Any, name: str) -> str | None:
    if value is None:
        return None
    if (
        not isinstance(value, str)
        or not _MIN_TOKEN <= len(value) <= _MAX_TOKEN
        or not set(value) <= _TOKEN_CHARS
    ):
        raise ValidationError(
            must(
                name,
                "create_app",
                f"{_MIN_TOKEN} to {_MAX_TOKEN} letters, digits, '-', '.', '_' or '~'",
                "a code of another form" if isinstance(value, str) else value,
            )
        )
    return value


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
    from ctxmem.gui.backend import Backend, DemoBackend

    if not isinstance(backend, Backend):
        raise ValidationError(must("backend", "create_app", "a Backend", backend))
    user_token = _checked_token(token, "token")
    moving_token = _checked_token(robot_token, "robot_token")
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
    app.add_middleware(_Guard, hosts=allowed)

    # -- errors ------------------------------------------------------------------------
    @app.exception_handler(ApiError)
    async def _api_error(request: Request, e: ApiError) -> JSONResponse:
        return _error(e.status, e.detail, e.headers)

    @app.exception_handler(CtxmemError)
    async def _ctxmem_error(request: Request, e: CtxmemError) -> JSONResponse:
        return _error(_status_of(e), str(e))

    @app.exception_handler(StarletteHTTPException)
    async def _http_error(request: Request, e: StarletteHTTPException) -> JSONResponse:
        detail = {
            404: "There is nothing at this address.",
            405: f"This address does not take a {request.method} request.",
        }.get(e.status_code, str(e.detail))
        return _error(e.status_code, detail, e.headers)

    @app.exception_handler(RequestValidationError)
    async def _invalid(request: Request, e: RequestValidationError) -> JSONResponse:
        parts = []
        for err in e.errors():
            where = ".".join(str(x) for x in err.get("loc", ()) if x not in ("body", "path"))
            parts.append(f"{where}: {err.get('msg', 'invalid')}" if where else err.get("msg", ""))
        return _error(422, "; ".join(parts) or "The request is invalid.")

    # -- access --------------------------------------------------------------------------
    def _given(request: Request) -> str | None:
        scheme, _, value = request.headers.get("authorization", "").partition(" ")
        return value.strip() if scheme.lower() == "bearer" and value.strip() else None

    def _matches(given: str | None, expected: str) -> bool:
        return given is not None and hmac.compare_digest(given.encode(), expected.encode())

    def _same_site(request: Request) -> None:
        origin = request.headers.get("origin")
        if origin is None or origin == "null":
            if origin == "null":
                raise ApiError(403, "forbidden", "Requests from another web site are refused.")
            return
        host = request.headers.get("host", "")
        if origin.partition("://")[2].rstrip("/") != host:
            raise ApiError(403, "forbidden", "Requests from another web site are refused.")

    def _refuse(why: str) -> ApiError:
        return ApiError(
            401,
            "unauthorized",
            f"This needs the access code printed by ctxmem serve ({why}); send it as "
            "'Authorization: Bearer CODE'.",
            {"WWW-Authenticate": "Bearer"},
        )

    def _check(request: Request, expected: str | None) -> None:
        _same_site(request)
        if expected is None:
            return
        given = _given(request)
        if given is None:
            raise _refuse("none was given")
        if not _matches(given, expected):
            raise _refuse("the one given is wrong")

    async def user_access(request: Request) -> None:
        _check(request, user_token)

    async def robot_access(request: Request) -> None:
        _check(request, moving_token)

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
        responses=_errors(404),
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
        responses={200: {"content": {"image/jpeg": {}}}, **_errors(404)},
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
        ``report`` (day, to_buy, in_storage), ``list`` (the list changed), ``robot`` (at,
        busy) and ``status`` (anything else: fetch /api/status again); a ``: ping``
        comment every 15 s."""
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
    @app.post(
        "/api/contexts/{name}/views",
        summary="Teach one view of a place",
        response_model=TeachModel,
        dependencies=[Depends(user_access)],
        responses=_errors(400, 401, 403, 404, 409, 413, 415, 422, 503),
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
        kind, _ = _media_type(request)
        image = None
        if body:
            if kind == "multipart/form-data":
                form = await _form(request, body, MAX_LIST_BYTES)
                upload = form.get("image")
                if not isinstance(upload, UploadFile):
                    raise ApiError(
                        400, "bad_request", "The form must hold the photo in a field 'image'."
                    )
                data = await upload.read(MAX_IMAGE_BYTES + 1)
                image = _decode_image(data, upload.content_type)
            elif kind in ("image/jpeg", "image/png"):
                image = _decode_image(body, kind)
            else:
                raise ApiError(
                    415,
                    "unsupported_media_type",
                    "Send a photo as multipart/form-data (field 'image'), image/jpeg or "
                    f"image/png, or nothing to use the camera. Got {kind or 'no type'!r}.",
                )
        result: dict[str, Any] = await run_in_threadpool(backend.teach, name, image)
        return result

    @app.post(
        "/api/learn",
        summary="Learn the taught places",
        response_model=LearnModel,
        dependencies=[Depends(user_access)],
        responses=_errors(401, 403, 409),
    )
    def learn() -> dict[str, Any]:
        """Learn the places from their views (SUSTAIN); 409 when nothing was taught."""
        return backend.learn()

    @app.post(
        "/api/reset",
        summary="Reset after shopping",
        response_model=ResetModel,
        dependencies=[Depends(user_access)],
        responses=_errors(401, 403, 409),
    )
    def reset() -> dict[str, Any]:
        """Empty the list and the short-term memory (the list's history is kept)."""
        out = backend.reset()
        out["status"] = _status()
        return out

    @app.post(
        "/api/user-list",
        summary="Compare the user's own list with the robot's",
        response_model=UserListModel,
        dependencies=[Depends(user_access)],
        responses=_errors(400, 401, 403, 413, 415, 422),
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
        kind, params = _media_type(request)
        charset = params.get("charset", "utf-8")
        if kind == "application/json":
            if len(body) > MAX_LIST_BYTES:
                raise ApiError(413, "too_large", _too_large(MAX_LIST_BYTES))
            value = _parse_json(body)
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
                raise ApiError(413, "too_large", _too_large(MAX_LIST_BYTES))
            items = _lines(_utf8(body, "list"))
        elif kind == "multipart/form-data":
            form = await _form(request, body, MAX_LIST_BYTES)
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
                raise ApiError(413, "too_large", _too_large(MAX_LIST_BYTES))
            items = _lines(_utf8(data, "list file"))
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
        kind, _ = _media_type(request)
        if kind != "application/json":
            raise ApiError(
                415, "unsupported_media_type", f"Send application/json. Got {kind or 'no type'!r}."
            )
        value = _parse_json(await request.body())
        if not isinstance(value, dict):
            raise ApiError(422, "invalid", "The body must be a JSON object.")
        return value

    @app.post(
        "/api/robot/goto",
        summary="Drive to a place",
        response_model=GotoModel,
        dependencies=[Depends(robot_access)],
        responses=_errors(400, 401, 403, 409, 415, 422, 503),
        openapi_extra=_json_body(GotoBody),
    )
    async def goto(request: Request) -> dict[str, Any]:
        """Drive to ``{"context": name}`` through the robot's navigator; always needs the
        access code."""
        value = await _object(request)
        if set(value) != {"context"}:
            raise ApiError(422, "invalid", 'The body must be {"context": "kitchen"}.')
        result: dict[str, Any] = await run_in_threadpool(backend.goto, value["context"])
        return result

    @app.post(
        "/api/robot/drive",
        summary="Drive by hand",
        response_model=OkModel,
        dependencies=[Depends(robot_access)],
        responses=_errors(400, 401, 403, 415, 422, 503),
        openapi_extra=_json_body(DriveBody),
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

    @app.post(
        "/api/robot/stop",
        summary="Stop at once",
        response_model=OkModel,
        dependencies=[Depends(robot_access)],
        responses=_errors(401, 403, 503),
    )
    def stop() -> dict[str, Any]:
        """Stop the robot; always needs the access code."""
        return backend.stop()

    # -- the demo ------------------------------------------------------------------------------
    @app.post(
        "/api/demo/next-visit",
        summary="Demo: the simulated robot's next patrol visit",
        response_model=VisitModel,
        dependencies=[Depends(user_access)],
        responses=_errors(401, 403, 404),
    )
    def next_visit() -> dict[str, Any]:
        """One patrol visit; when the day's visits are done, the day is closed first
        (``closed``: its report) and the next day begins. 404 outside the demo."""
        return _demo_only().next_visit()

    @app.post(
        "/api/demo/next-day",
        summary="Demo: the rest of the day and its end",
        response_model=DayModel,
        dependencies=[Depends(user_access)],
        responses=_errors(401, 403, 404),
    )
    def next_day() -> dict[str, Any]:
        """The day's remaining visits and the end of the day (``report`` when the
        short-term memory was processed). 404 outside the demo."""
        return _demo_only().next_day()

    backend.start()
    return app
