"""The GUI API's errors: :class:`ApiError`, each status's code, and the JSON body of each.

Every error of the API is JSON, ``{"error": CODE, "detail": MESSAGE}``
(:func:`error_response`); :data:`ERROR_CODES` names each status's code, and
:func:`status_of` gives the status of a :class:`~ctxmem.exceptions.CtxmemError`
(the table in :mod:`ctxmem.gui.app`). FastAPI is the ``gui`` extra's: without it,
importing this module raises :class:`~ctxmem.exceptions.MissingDependencyError`.
"""

from __future__ import annotations

from collections.abc import Mapping

from ctxmem._optional import require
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
from ctxmem.gui.backend import BusyError, FixedPlacesError

require("fastapi", "gui")

from fastapi.responses import JSONResponse  # noqa: E402  # after the install hint

__all__ = ["ERROR_CODES", "ApiError", "error_response", "status_of"]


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


#: The code of each status, in an error's body.
ERROR_CODES = {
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


def error_response(
    status: int, detail: str, headers: Mapping[str, str] | None = None
) -> JSONResponse:
    """The JSON response of an error: ``{"error": CODE, "detail": detail}``."""
    return JSONResponse(
        {"error": ERROR_CODES.get(status, "error"), "detail": detail},
        status_code=status,
        headers=dict(headers or {}),
    )


def status_of(e: CtxmemError) -> int:
    """The HTTP status of a ctxmem error raised while answering a request."""
    if isinstance(e, (UnknownLabelError, UnknownContextError)):
        return 404
    if isinstance(e, ValidationError):
        return 422
    if isinstance(e, (NotFittedError, EmptyMemoryError, StoreError, BusyError, FixedPlacesError)):
        return 409
    if isinstance(e, (RobotError, MissingDependencyError)):
        return 503
    return 422
