"""What the GUI API lets in: the host, the size of a body, the origin and the access code.

:class:`Guard` (ASGI middleware) refuses a request addressed to another host name
and a body over its endpoint's limit before the app reads it, and adds the
security headers to every response. :func:`check_access` refuses a
state-changing request sent by another web site, or without the access code it
needs (compared in constant time); :func:`checked_token` checks a code's form.
FastAPI is the ``gui`` extra's: without it, importing this module raises
:class:`~ctxmem.exceptions.MissingDependencyError`.
"""

from __future__ import annotations

import hmac
from typing import Any

from ctxmem._optional import require
from ctxmem._validation import must
from ctxmem.exceptions import ValidationError
from ctxmem.gui.bodies import (
    MAX_IMAGE_BYTES,
    MAX_LIST_BYTES,
    MAX_OTHER_BYTES,
    MULTIPART_SLACK,
    too_large,
)
from ctxmem.gui.errors import ApiError, error_response

require("fastapi", "gui")

from fastapi import Request  # noqa: E402  # after the install hint
from starlette.types import ASGIApp, Message, Receive, Scope, Send  # noqa: E402

__all__ = ["SECURITY_HEADERS", "Guard", "check_access", "checked_token", "host_name", "limit_of"]

_MIN_TOKEN, _MAX_TOKEN = 8, 256
_TOKEN_CHARS = frozenset("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-._~")
#: The headers added to every response.
SECURITY_HEADERS = [
    (b"x-content-type-options", b"nosniff"),
    (b"referrer-policy", b"no-referrer"),  # the page's URL carries the access code
    (b"x-frame-options", b"DENY"),
    (b"content-security-policy", b"frame-ancestors 'none'"),
]


class _TooLarge(Exception):
    pass


def limit_of(path: str) -> int:
    """The most bytes the endpoint at ``path`` reads of a body."""
    if path.startswith("/api/contexts/"):
        return MAX_IMAGE_BYTES + MULTIPART_SLACK
    if path == "/api/user-list":
        return MAX_LIST_BYTES + MULTIPART_SLACK
    return MAX_OTHER_BYTES


def host_name(host: bytes) -> str:
    """The name of a ``Host`` header, without its port (``[::1]:8765`` -> ``::1``)."""
    text = host.decode("latin-1").strip().lower()
    if text.startswith("["):
        return text[1:].partition("]")[0]
    return text.rpartition(":")[0] if text.count(":") == 1 else text


class Guard:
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
        limit = limit_of(scope["path"])
        headers = dict(scope.get("headers") or [])
        started = False

        async def guarded_send(message: Message) -> None:
            nonlocal started
            if message["type"] == "http.response.start":
                started = True
                message = {**message, "headers": [*message.get("headers", []), *SECURITY_HEADERS]}
            await send(message)

        if self.hosts is not None and host_name(headers.get(b"host", b"")) not in self.hosts:
            await error_response(403, "This server does not answer to that address.")(
                scope, receive, guarded_send
            )
            return
        length = headers.get(b"content-length")
        if length is not None:
            try:
                n = int(length)
            except ValueError:
                await error_response(400, "The Content-Length header is not a number.")(
                    scope, receive, guarded_send
                )
                return
            if n > limit:
                await error_response(413, too_large(limit))(scope, receive, guarded_send)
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
            await error_response(413, too_large(limit))(scope, receive, guarded_send)


def checked_token(value: Any, name: str) -> str | None:
    """An access code given to ``create_app`` (``None`` for none), or :class:`ValidationError`."""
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


def check_access(request: Request, expected: str | None) -> None:
    """Refuse (:class:`ApiError`, 403 or 401) a request from another web site, or one
    without the access code ``expected`` (none needed when ``None``)."""
    _same_site(request)
    if expected is None:
        return
    given = _given(request)
    if given is None:
        raise _refuse("none was given")
    if not _matches(given, expected):
        raise _refuse("the one given is wrong")
