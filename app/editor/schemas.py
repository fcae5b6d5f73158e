"""What the editor page's script sends."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class CodeIn(BaseModel):
    """The editor's content and its save sequence number."""

    model_config = ConfigDict(extra="forbid")

    source: str
    seq: int = Field(default=0, ge=0)


class SourceIn(BaseModel):
    """Code to check."""

    model_config = ConfigDict(extra="forbid")

    source: str
