"""The GUI API's OpenAPI models: each endpoint's response and request bodies.

The pydantic models document ``/openapi.json`` and shape each endpoint's answer
(``response_model``); :func:`error_responses` and :func:`json_body` add an
endpoint's error statuses and a JSON request body the endpoint reads itself.
pydantic comes with FastAPI, the ``gui`` extra's: without it, importing this
module raises :class:`~ctxmem.exceptions.MissingDependencyError`.
"""

from __future__ import annotations

from typing import Any, Literal

from ctxmem._optional import require
from ctxmem.gui.errors import ERROR_CODES

require("pydantic", "gui")

from pydantic import BaseModel, ConfigDict, Field  # noqa: E402  # after the install hint

__all__ = [
    "AuthModel",
    "ContextsModel",
    "DayModel",
    "DayVisitModel",
    "DemoModel",
    "DetectionModel",
    "DriveBody",
    "ErrorBody",
    "GotoBody",
    "GotoModel",
    "LearnModel",
    "ListModel",
    "OkModel",
    "ResetModel",
    "RobotModel",
    "StatusModel",
    "TeachModel",
    "UserListBody",
    "UserListModel",
    "VisitModel",
    "error_responses",
    "json_body",
]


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
    missing: list[str] = Field(description="To buy (the report's missing)")
    to_buy: list[str] = Field(description="The same as missing, its old name (goes in 0.3)")
    in_storage: list[str]
    unchecked: list[str] = Field(
        default_factory=list, description="Items not checked recently enough to say"
    )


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


class ViewsModel(BaseModel):
    """``GET /api/contexts/{name}``."""

    context: str
    views: list[list[str]] = Field(description="The items of each taught view, from view 0")


class ForgetModel(BaseModel):
    """``DELETE /api/contexts/{name}``."""

    forgotten: str
    contexts: list[str] = Field(description="The places taught now")


class RenameBody(BaseModel):
    """The place's new name."""

    to: str


class RenameModel(BaseModel):
    """``POST /api/contexts/{name}/rename``."""

    renamed: str
    to: str
    contexts: list[str]


class DropViewModel(BaseModel):
    """``DELETE /api/contexts/{name}/views/{index}``."""

    context: str
    dropped: int
    views: int = Field(description="Views of this place left (0: the place is forgotten)")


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


def error_responses(*statuses: int) -> dict[int | str, dict[str, Any]]:
    """An endpoint's ``responses``: the error body of each of ``statuses``."""
    return {s: {"model": ErrorBody, "description": ERROR_CODES[s]} for s in statuses}


def json_body(model: type[BaseModel], media: str = "application/json") -> dict[str, Any]:
    """An endpoint's ``openapi_extra``: a required body of ``model``'s schema."""
    return {
        "requestBody": {
            "required": True,
            "content": {media: {"schema": model.model_json_schema()}},
        }
    }
