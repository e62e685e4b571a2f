"""The base of the request models: unknown fields, NaN/inf and control
characters in text are errors at the edge."""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Any, Self

from pydantic import BaseModel, ConfigDict, Tag, model_validator

#: Characters below U+0020 and DEL, except tab and line breaks, which text may hold.
CONTROL_CHARACTERS = re.compile(r"[\x00-\x08\x0b\x0c\x0e-\x1f\x7f]")


def control_character(text: str) -> str | None:
    """The first control character of ``text`` (tab and line breaks allowed), or None."""
    m = CONTROL_CHARACTERS.search(text)
    return m.group() if m else None


#: The tags of the tagged unions whose branches the client never names
#: (pydantic puts the branch's tag in an error's location): see :func:`branch`.
HIDDEN_TAGS: set[str] = set()


def branch(name: str) -> Tag:
    """A tagged union's tag that an error's location leaves out, so a
    request's error names the field as the client spells it
    (``sounding.id``, not ``sounding.by_id.id``). Name it so no field is
    called the same (``sounding:by_id``)."""
    HIDDEN_TAGS.add(name)
    return Tag(name)


def client_error(err: Mapping[str, Any]) -> dict[str, Any]:
    """One of pydantic's errors as the client reads it: its ``loc`` without
    the hidden union tags (:func:`branch`); a model's error about one of its
    fields (``"name: text"``, as :class:`Strict` raises) located at that
    field; its ``msg`` without pydantic's "Value error, " prefix."""
    loc = tuple(part for part in err["loc"] if part not in HIDDEN_TAGS)
    msg = str(err["msg"]).removeprefix("Value error, ")
    if err.get("type") == "value_error" and isinstance(err.get("input"), dict):
        head, sep, rest = msg.partition(": ")
        if sep and head in err["input"]:
            loc, msg = (*loc, head), rest
    return {**err, "loc": loc, "msg": msg}


class Strict(BaseModel):
    """Extra fields, non-finite numbers and control characters (NUL included:
    PostgreSQL's JSON refuses it) are validation errors."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    @model_validator(mode="after")
    def _printable(self) -> Self:
        # Once per model rather than per field: plan validation is on the submit path.
        for name, v in self.__dict__.items():
            for item in v if isinstance(v, list) else (v,):
                if isinstance(item, str) and (m := CONTROL_CHARACTERS.search(item)) is not None:
                    raise ValueError(f"{name}: control character U+{ord(m.group()):04X} in text")
        return self
