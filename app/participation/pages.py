"""What the participant's pages show and what submitting them does: the handlers the flow's table names.

A show handler renders the page (with the form's answers and errors after a refused
submit); a submit handler checks and stores the form, raising FormErrors to show it again.
Neither moves the participant: the flow does that once a submit handler has passed.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from fastapi import Request
from fastapi.responses import Response
from markdown_it import MarkdownIt
from sqlalchemy.orm import Session

from app.core.config import Settings
from app.core.templating import render
from app.core.timestamps import iso_utc
from app.editor import service as editor
from app.models import PageEvent, Participant, StudySession
from app.participation import intake
from app.participation.schemas import CHOICES
from app.questionnaires import service as questionnaires
from app.rl.domains.registry import get_domain
from app.studies.schemas import Group, StudyFile, tutorial_text
from app.tutorials.pictures import tutorial_pictures

markdown = MarkdownIt("commonmark", {"html": False})
Form = Mapping[str, str]
Errors = dict[str, str]


@dataclass(frozen=True)
class PageContext:
    """What a page's handlers need: the request, the database, the participant, their study and session."""

    request: Request
    db: Session
    participant: Participant
    study: StudyFile
    group: Group
    session: StudySession
    """The participant's current session (the one they wait for on the wait page)."""
    visit: PageEvent | None
    """This visit of the page, still open (None for a form posted without one)."""

    @property
    def settings(self) -> Settings:
        """The app's settings."""
        settings: Settings = self.request.app.state.settings
        return settings

    def render(self, name: str, extra: dict[str, Any], status_code: int = 200) -> Response:
        """A participant page with the study's and session's basics filled in."""
        base = {
            "study_title": self.study.title,
            "participant_signed_in": True,
            "participant_code": self.request.session.get("code"),  # known when signed in here
            "pseudonym": self.participant.pseudonym,
            "page": self.participant.page,
            "session_number": self.participant.session_number,
            "session_count": self.study.session_count(),
        }
        return render(self.request, name, {**base, **extra}, status_code)


Show = Callable[[PageContext, Form | None, Errors], Response]
Submit = Callable[[PageContext, Form], None]


def show_consent(context: PageContext, form: Form | None, errors: Errors) -> Response:
    """The consent text and the agreement box."""
    return context.render(
        "participation/consent.html",
        {
            "consent_html": markdown.render(context.study.consent.text),
            "consent_version": context.study.consent.version,
            "errors": errors,
        },
        400 if errors else 200,
    )


def submit_consent(context: PageContext, form: Form) -> None:
    """Record the agreement."""
    intake.give_consent(context.db, context.participant, context.study, form.get("agree") == "yes")


def show_demographics(context: PageContext, form: Form | None, errors: Errors) -> Response:
    """The demographic questions, with answers kept after an error."""
    return context.render(
        "participation/demographics.html",
        {"asked": context.study.demographics, "choices": CHOICES, "form": form or {}, "errors": errors},
        400 if errors else 200,
    )


def submit_demographics(context: PageContext, form: Form) -> None:
    """Store the answers."""
    intake.save_demographics(context.db, context.participant, context.study, form)


def show_order(context: PageContext, form: Form | None, errors: Errors) -> Response:
    """The conditions to put in an order, one per session, starting from the balanced one assigned."""
    current = context.participant.condition_order
    chosen = form or {f"session_{number}": condition for number, condition in enumerate(current, 1)}
    conditions = [(condition, editor.CONDITION_TITLES[condition]) for condition in sorted(current)]
    return context.render(
        "participation/order.html",
        {"conditions": conditions, "chosen": chosen, "errors": errors},
        400 if errors else 200,
    )


def submit_order(context: PageContext, form: Form) -> None:
    """Plan the sessions in the participant's order."""
    intake.choose_order(context.db, context.participant, form)


def show_tutorial(context: PageContext, form: Form | None, errors: Errors) -> Response:
    """The domain and condition's tutorial, with pictures the platform draws."""
    session = context.session
    domain = get_domain(session.domain)
    return context.render(
        "participation/tutorial.html",
        {
            "tutorial_html": markdown.render(
                tutorial_text(session.domain, session.condition, context.group.tile_coding)
            ),
            "pictures": tutorial_pictures(session.domain),
            "domain_title": domain.name.title(),
            "condition": session.condition,
            "condition_title": editor.CONDITION_TITLES[session.condition],
            "time_limit_minutes": minutes(session.time_limit_seconds),
        },
    )


def minutes(seconds: int | None) -> int | None:
    """A time limit in whole minutes (None: no limit)."""
    return None if seconds is None else seconds // 60


def submit_tutorial(context: PageContext, form: Form) -> None:
    """Start the session's clock."""
    editor.start_editing(context.session)


def show_tlx(context: PageContext, form: Form | None, errors: Errors) -> Response:
    """NASA-TLX for the session just submitted."""
    data = questionnaires.tlx_context(context.session.id, context.study.tlx.weights, form, errors)
    return context.render("questionnaires/tlx.html", data, 400 if errors else 200)


def submit_tlx(context: PageContext, form: Form) -> None:
    """Store the TLX answers, with when the page was opened."""
    started = context.visit.entered_at if context.visit else None
    questionnaires.save_tlx(context.db, context.session.id, form, context.study.tlx.weights, started)


def show_likert(context: PageContext, form: Form | None, errors: Errors) -> Response:
    """The study's Likert items."""
    data = questionnaires.likert_context(context.study.likert.items, form, errors)
    return context.render("questionnaires/likert.html", data, 400 if errors else 200)


def submit_likert(context: PageContext, form: Form) -> None:
    """Store the Likert answers."""
    questionnaires.save_likert(
        context.db, context.session.id, context.study.likert.items, context.study.likert.version, form
    )


def show_wait(context: PageContext, form: Form | None, errors: Errors) -> Response:
    """When the next session opens."""
    session = context.session
    return context.render(
        "participation/wait.html",
        {"opens_at": iso_utc(session.opens_at), "next_number": session.number, "first": session.number == 1},
    )


def show_debrief(context: PageContext, form: Form | None, errors: Errors) -> Response:
    """The study's debriefing text, after the last session."""
    text = context.study.debrief.text if context.study.debrief else ""
    return context.render("participation/debrief.html", {"debrief_html": markdown.render(text)})


def submit_debrief(context: PageContext, form: Form) -> None:
    """Nothing to store: the participant has read it."""


def show_done(context: PageContext, form: Form | None, errors: Errors) -> Response:
    """The end of the study."""
    return context.render("participation/done.html", {})


def show_withdrawn(context: PageContext, form: Form | None, errors: Errors) -> Response:
    """A withdrawn participant's page."""
    return context.render("participation/withdrawn.html", {})
