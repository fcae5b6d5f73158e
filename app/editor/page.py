"""The editor page of the participant's flow: the timed editor and what its script starts from.

The page's script then talks to the editor's API (router.py) and to the runs' (app/runs).
"""

from __future__ import annotations

from typing import Any

from fastapi.responses import Response
from sqlalchemy.orm import Session

from app.core.db import utcnow
from app.core.timestamps import iso_utc
from app.editor import service
from app.models import StudySession
from app.participation.pages import Errors, Form, PageContext
from app.rl.domains.registry import get_domain
from app.studies.schemas import Group, StudyFile

URLS = {
    "save": "/api/editor/save",
    "check": "/api/editor/check",
    "run": "/api/editor/run",
    "submit": "/api/editor/submit",
    "state": "/api/editor/state",
    "events": "/api/runs/{id}/events",
    "cancel": "/api/runs/{id}/cancel",
    "replay": "/api/runs/{id}/replay",
}


def show_editor(context: PageContext, form: Form | None, errors: Errors) -> Response:
    """The timed editor; its clock starts on the first visit."""
    service.start_editing(context.session)
    data = editor_data(
        context.db, context.session, context.study, context.group, context.settings.code_max_bytes
    )
    return context.render("editor/editor.html", {"editor": data})


def editor_data(
    db: Session, session: StudySession, study: StudyFile, group: Group, max_code_bytes: int
) -> dict[str, Any]:
    """Everything the editor page's script starts from (see the editor's API)."""
    domain = get_domain(session.domain)
    runs = service.session_runs(db, session.id)
    finished = [service.run_summary(db, run) for run in runs if run.status not in service.ACTIVE]
    return {
        "session": {
            "id": session.id,
            "number": session.number,
            "of": study.session_count(),
            "domain": domain.id,
            "domain_title": domain.name.title(),
            "condition": session.condition,
            "condition_title": service.CONDITION_TITLES[session.condition],
        },
        "source": service.current_source(db, session, group),
        "seq": session.last_seq,
        "deadline": iso_utc(session.deadline_at),
        "server_now": iso_utc(utcnow()),
        "paused": session.paused_at is not None,
        "lower_is_better": domain.lower_is_better,
        "score_label": domain.score_name,
        "baseline": service.baseline_curve(domain.id, study.procedures.test, group.options),
        "runs": finished,
        "active_run": service.active_run_id(db, session.id),
        "max_code_bytes": max_code_bytes,
        "urls": URLS,
    }
