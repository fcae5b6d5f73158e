"""What the editor page's script sends."""

from __future__ import annotations

from typing import Annotated

from pydantic import AfterValidator, BaseModel, ConfigDict, Field

from app.models.base import INT4_MAX


def storable_text(text: str) -> str:
    """Text the database can store: PostgreSQL refuses NUL, and no editor types one."""
    if "\x00" in text:
        raise ValueError("the code holds a NUL character, which cannot be stored")
    return text


Code = Annotated[str, AfterValidator(storable_text)]


class CodeIn(BaseModel):
    """The editor's content and its save sequence number."""

    model_config = ConfigDict(extra="forbid", strict=True)

    source: Code
    seq: int = Field(default=0, ge=0, le=INT4_MAX)


class SourceIn(BaseModel):
    """Code to check."""

    model_config = ConfigDict(extra="forbid", strict=True)

    source: Code
