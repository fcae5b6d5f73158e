"""What a participant gives once, before the first session: their consent and their demographics.

Apart from service.py because the flow's table calls these, and service.py moves
participants along that table.
"""

from __future__ import annotations

from collections.abc import Mapping

from sqlalchemy.orm import Session

from app.core.errors import FormErrors
from app.core.hashing import text_sha256
from app.models import Consent, Demographics, Participant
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
