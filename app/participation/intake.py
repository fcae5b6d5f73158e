"""What a participant gives once, before the first session: their consent, their demographics and,
where the study lets them, their own order of conditions.

Apart from service.py because the flow's table calls these, and service.py moves
participants along that table.
"""

from __future__ import annotations

from collections.abc import Mapping

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.core.errors import FormErrors
from app.core.hashing import text_sha256
from app.models import AuditEvent, Consent, Demographics, Participant, SessionStatus, StudySession
from app.participation.schemas import parse_demographics
from app.studies.schemas import StudyFile


def give_consent(db: Session, participant: Participant, study: StudyFile, agreed: bool) -> None:
    """Store the consent record of the study's text version, or refuse without agreement."""
    if not agreed:
        raise FormErrors(
            {"agree": "To take part, tick the box to say you agree; otherwise you may close this page."}
        )
    if participant.consent is not None:
        return
    db.add(
        Consent(
            participant_id=participant.id,
            version=study.consent.version,
            text_sha256=text_sha256(study.consent.text),
        )
    )
    db.flush()


def save_demographics(
    db: Session, participant: Participant, study: StudyFile, form: Mapping[str, str]
) -> Demographics:
    """Validate and store the answers; each may be left blank (stored as NULL)."""
    answers, errors = parse_demographics(form, study.demographics)
    if errors:
        raise FormErrors(errors)
    if participant.demographics is not None:
        return participant.demographics
    row = Demographics(participant_id=participant.id, **answers)
    db.add(row)
    db.flush()
    return row


def choose_order(db: Session, participant: Participant, form: Mapping[str, str]) -> list[str]:
    """Plan the participant's sessions in the order they chose (``session_1``, ``session_2``, ...:
    each condition once); refused once a session has started."""
    conditions = participant.condition_order
    chosen = [form.get(f"session_{number}", "") for number in range(1, len(conditions) + 1)]
    errors = {
        f"session_{number}": f"{condition or 'nothing'} is not one of yours, or is chosen twice"
        for number, condition in enumerate(chosen, 1)
        if condition not in conditions or chosen.count(condition) > 1
    }
    if errors:
        raise FormErrors(errors)
    sessions = db.scalars(
        select(StudySession)
        .where(StudySession.participant_id == participant.id)
        .order_by(StudySession.number)
    ).all()
    if any(session.status not in (SessionStatus.WAITING, SessionStatus.OPEN) for session in sessions):
        raise FormErrors({"session_1": "A session has started: its order can no longer change."})
    if chosen != conditions:
        for session, condition in zip(sessions, chosen, strict=True):
            session.condition = condition
        db.add(
            AuditEvent(
                actor=f"participant:{participant.pseudonym}",
                action="choose_order",
                participant_id=participant.id,
                study_version_id=participant.study_version_id,
                detail={"before": list(conditions), "after": chosen},
            )
        )
        participant.condition_order = chosen
    db.flush()
    return chosen
