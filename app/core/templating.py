"""Jinja2 templates, with what every page needs (the CSRF token, messages) filled in."""

from __future__ import annotations

from typing import Any

from fastapi import Request
from fastapi.responses import HTMLResponse
from fastapi.templating import Jinja2Templates

from app.core.db import PROJECT_ROOT
from app.core.security import csrf_token

TEMPLATES_DIR = PROJECT_ROOT / "templates"
templates = Jinja2Templates(directory=str(TEMPLATES_DIR))


def render(
    request: Request, name: str, context: dict[str, Any] | None = None, status_code: int = 200
) -> HTMLResponse:
    """The template ``name`` as a page."""
    full = {"csrf_token": csrf_token(request), "messages": [], **(context or {})}
    return templates.TemplateResponse(request, name, full, status_code=status_code)
