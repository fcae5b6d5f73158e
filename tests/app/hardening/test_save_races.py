"""Which code is current is decided by one conditional statement: no race keeps older code."""

from __future__ import annotations

import pytest
from fastapi import FastAPI
from sqlalchemy import Engine, func, select
from sqlalchemy.orm import Session

from app.core.config import Settings
from app.core.db import make_session_factory
from app.core.errors import Conflict
from app.core.hashing import text_sha256
from app.editor import service
from app.models import CodeSnapshot, Participant, Run, SnapshotReason, StudySession, StudyVersion, Submission
from app.participation.service import submit_session
from app.studies.service import study_of
from tests.app.hardening.conftest import in_editor, with_worker

pytestmark = pytest.mark.db
SETTINGS = Settings.model_validate({})


def current_code(db: Session, session_id: int) -> str | None:
    """The session's current code as the editor would show it."""
    db.expire_all()
    snapshot = service.last_snapshot(db, session_id)
    return snapshot.source if snapshot else None


def stored_seq(db: Session, session_id: int) -> int:
    """sessions.last_seq as stored."""
    db.expire_all()
    return db.get_one(StudySession, session_id).last_seq


def test_two_autosaves_read_together_keep_the_newer_code_and_never_move_the_seq_back(
    app: FastAPI, engine: Engine, db: Session
) -> None:
    _, session = in_editor(app, db)
    sessions = make_session_factory(engine)
    with sessions() as first, sessions() as second:
        # Both requests read the session before either writes: the check-then-write race.
        newer, older = first.get_one(StudySession, session.id), second.get_one(StudySession, session.id)
        assert (newer.last_seq, older.last_seq) == (0, 0)
        kept = service.save_code(first, newer, "# seq 6\n", 6, SnapshotReason.AUTOSAVE, SETTINGS)
        first.commit()
        late = service.save_code(second, older, "# seq 5\n", 5, SnapshotReason.AUTOSAVE, SETTINGS)
        second.commit()
    assert kept.kept and not late.kept
    assert stored_seq(db, session.id) == 6
    assert current_code(db, session.id) == "# seq 6\n"


def test_a_second_tabs_save_at_the_same_seq_is_answered_as_not_kept_with_the_current_code(
    app: FastAPI, db: Session
) -> None:
    bot, session = in_editor(app, db)
    first = bot.api("POST", "/api/editor/save", {"source": "# tab one\n", "seq": 6}).json()
    second = bot.api("POST", "/api/editor/save", {"source": "# tab two\n", "seq": 6}).json()
    assert first["kept"] is True and first["sha256"] == text_sha256("# tab one\n")
    assert second["kept"] is False, "the page must not show 'Saved'"
    assert second["seq"] == 6 and second["sha256"] == text_sha256("# tab one\n")
    assert current_code(db, session.id) == "# tab one\n"


def test_a_run_from_a_stale_tab_is_refused_and_keeps_the_newer_code(app: FastAPI, db: Session) -> None:
    with_worker(db)
    bot, session = in_editor(app, db)
    source = bot.editor_data()["source"]
    assert bot.api("POST", "/api/editor/save", {"source": source + "# newer\n", "seq": 10}).status_code == 200
    stale = bot.api("POST", "/api/editor/run", {"source": source, "seq": 3})
    assert stale.status_code == 409 and "newer code" in stale.json()["detail"]
    assert current_code(db, session.id) == source + "# newer\n"
    assert db.scalar(select(func.count(Run.id))) == 0
    fresh = bot.api("POST", "/api/editor/run", {"source": source + "# newer\n", "seq": 10}).json()
    assert isinstance(fresh["run_id"], int), "a run at the page's last saved seq goes ahead"


def test_a_submit_from_a_stale_tab_submits_the_newest_code(app: FastAPI, db: Session) -> None:
    bot, session = in_editor(app, db)
    bot.api("POST", "/api/editor/save", {"source": "# newest\n", "seq": 10})
    assert bot.api("POST", "/api/editor/submit", {"source": "# stale\n", "seq": 4}).status_code == 200
    submission = db.scalar(select(Submission).where(Submission.session_id == session.id))
    assert submission is not None and submission.source == "# newest\n"
    assert "# stale\n" not in db.scalars(select(CodeSnapshot.source)).all()


def test_a_losing_submit_stores_no_snapshot_after_the_submission(
    app: FastAPI, engine: Engine, db: Session
) -> None:
    _, session = in_editor(app, db)
    sessions = make_session_factory(engine)
    with sessions() as winner_db, sessions() as loser_db:
        winner, loser = (
            winner_db.get_one(StudySession, session.id),
            loser_db.get_one(StudySession, session.id),
        )
        service.save_code(winner_db, winner, "# winner\n", 1, SnapshotReason.SUBMIT, SETTINGS)
        participant = winner_db.get_one(Participant, winner.participant_id)
        study = study_of(winner_db.get_one(StudyVersion, participant.study_version_id))
        assert submit_session(winner_db, participant, study, winner, automatic=False)
        winner_db.commit()
        with pytest.raises(Conflict):
            service.save_code(loser_db, loser, "# loser\n", 2, SnapshotReason.SUBMIT, SETTINGS)
        loser_db.commit()
    submission = db.scalar(select(Submission).where(Submission.session_id == session.id))
    assert submission is not None and submission.source == "# winner\n"
    assert db.scalars(select(CodeSnapshot.source).where(CodeSnapshot.session_id == session.id)).all() == [
        "# winner\n"
    ], "nothing lands after the submission"
