"""How the GUI API reads a request's body: its limits, its media type, text, JSON, forms, photos.

The limits (:data:`MAX_LIST_BYTES`, :data:`MAX_IMAGE_BYTES`, :data:`MAX_IMAGE_SIDE`,
:data:`MAX_OTHER_BYTES`) are what each endpoint reads at most; the readers turn
a body into what the backend takes, or raise :class:`~ctxmem.gui.errors.ApiError`
(400 a malformed body, 413 one too large, 415 one of a type not read). A photo is
decoded with Pillow, imported when the first one arrives. FastAPI is the ``gui``
extra's: without it, importing this module raises
:class:`~ctxmem.exceptions.MissingDependencyError`.
"""

from __future__ import annotations

import json
from io import BytesIO
from typing import Any

import numpy as np

from ctxmem._optional import require
from ctxmem.gui.errors import ApiError

require("fastapi", "gui")

from fastapi import Request  # noqa: E402  # after the install hint
from starlette.exceptions import HTTPException as StarletteHTTPException  # noqa: E402
from starlette.types import Message  # noqa: E402

__all__ = [
    "MAX_IMAGE_BYTES",
    "MAX_IMAGE_SIDE",
    "MAX_LIST_BYTES",
    "MAX_OTHER_BYTES",
    "MULTIPART_SLACK",
    "decode_image",
    "media_type",
    "nonblank_lines",
    "parse_json",
    "read_form",
    "too_large",
    "utf8_text",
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
MULTIPART_SLACK = 64 * 1024


def too_large(limit: int) -> str:
    """The message of a body over ``limit`` bytes."""
    return f"The request is larger than this endpoint reads ({limit // 1024:,} KiB at most)."


def media_type(request: Request) -> tuple[str, dict[str, str]]:
    """The request's ``Content-Type``: its type and its parameters, in lower case."""
    raw = request.headers.get("content-type", "")
    kind, *params = raw.split(";")
    out = {}
    for p in params:
        k, _, v = p.partition("=")
        out[k.strip().lower()] = v.strip().strip('"').lower()
    return kind.strip().lower(), out


def utf8_text(data: bytes, what: str) -> str:
    """``data`` as UTF-8 text (a byte-order mark dropped), or :class:`ApiError` (400)."""
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise ApiError(
            400,
            "bad_request",
            f"The {what} is not UTF-8 text (byte {e.start} cannot be read); save it as UTF-8 "
            "and send it again.",
        ) from None


def parse_json(data: bytes) -> Any:
    """The JSON value of a UTF-8 body, or :class:`ApiError` (400)."""
    try:
        return json.loads(utf8_text(data, "JSON body"))
    except json.JSONDecodeError as e:
        raise ApiError(
            400,
            "bad_request",
            f"The body is not valid JSON: {e.msg} (line {e.lineno}, column {e.colno}).",
        ) from None


async def read_form(request: Request, body: bytes, max_part: int) -> Any:
    """The multipart form of ``body`` (already read, so its size was checked)."""

    async def replay() -> Message:
        return {"type": "http.request", "body": body, "more_body": False}

    try:
        return await Request(request.scope, replay).form(
            max_files=1, max_fields=8, max_part_size=max_part
        )
    except StarletteHTTPException as e:  # the parser's own refusal of a malformed form
        raise ApiError(400, "bad_request", f"The form cannot be read: {e.detail}") from None


def nonblank_lines(text: str) -> list[str]:
    """The lines of ``text`` that are not blank."""
    return [line for line in text.splitlines() if line.strip()]


def decode_image(data: bytes, content_type: str | None) -> np.ndarray[Any, np.dtype[np.uint8]]:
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
