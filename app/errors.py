"""The one error hierarchy. Domain errors carry no HTTP codes or exit codes;
the CLI (and later the API) maps them in one place."""

from __future__ import annotations


class StratoplanError(Exception):
    """Base class of every error a user's input can cause."""


class PlanError(StratoplanError):
    """A launch plan is invalid; ``field`` names the part at fault (dotted path)."""

    def __init__(self, field: str, message: str):
        self.field = field
        self.message = message
        super().__init__(f"{field}: {message}" if field else message)


def plan_error_from(exc, default_field: str = "plan", count_more: bool = False) -> PlanError:
    """The :class:`PlanError` of a pydantic ``ValidationError``: its first
    error's location names the field, its message loses pydantic's "Value
    error, " prefix; a model-level message ``"field: text"`` names its own
    field, any other gets ``default_field``."""
    errors = exc.errors()
    err = errors[0]
    msg = err["msg"].removeprefix("Value error, ")
    field = ".".join(str(p) for p in err["loc"])
    if not field:
        head, sep, rest = msg.partition(": ")
        field, msg = (head, rest) if sep and " " not in head else (default_field, msg)
    if count_more and len(errors) > 1:
        msg += f" (and {len(errors) - 1} more)"
    return PlanError(field, msg)


class ScenarioNotFound(StratoplanError):
    """Neither a bundled scenario nor a readable plan file."""
