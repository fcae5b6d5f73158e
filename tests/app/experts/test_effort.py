"""Development time from a session's history: gaps to the next recorded moment count while
short, a researcher's pauses never count, and the time test runs took is shown apart."""

from __future__ import annotations

import itertools
from datetime import UTC, datetime, timedelta

import pytest
from hypothesis import given
from hypothesis import strategies as st
from sqlalchemy import select
from sqlalchemy.orm import Session

from app.editor.service import start_editing
from app.experts.service import IDLE_SECONDS, effort_of, length, merged, subtract
from app.models import AuditEvent, CodeSnapshot, PageEvent, Participant, StudySession
from app.sessions.service import change_session
from tests.fixtures.runs import make_run
from tests.fixtures.web import enrol_committed, load_bundled

intervals = st.lists(
    st.tuples(st.floats(0, 1000), st.floats(0, 200)).map(lambda pair: (pair[0], pair[0] + pair[1])),
    max_size=12,
)


def covered(spans: list[tuple[float, float]], point: float) -> bool:
    return any(start < point < end for start, end in spans)


@given(intervals)
def test_merged_intervals_are_sorted_disjoint_and_cover_the_same_points(
    spans: list[tuple[float, float]],
) -> None:
    union = merged(spans)
    assert all(a[1] < b[0] for a, b in itertools.pairwise(union))
    ends = {end for span in spans for end in span}
    for point in [0.5 + 17.3 * i for i in range(70)]:
        if point in ends:
            continue  # where two spans touch, the union covers the shared end; neither span does
        assert covered(union, point) == covered(spans, point)


@given(intervals, intervals)
def test_subtracting_keeps_exactly_the_points_outside_the_holes(
    spans: list[tuple[float, float]], holes: list[tuple[float, float]]
) -> None:
    rest = subtract(merged(spans), merged(holes))
    assert length(rest) <= length(merged(spans)) + 1e-9
    ends = {end for span in spans + holes for end in span}
    for point in [0.3 + 13.7 * i for i in range(90)]:
        if point in ends:
            continue  # an end belongs to neither side of an open interval
        assert covered(rest, point) == (covered(spans, point) and not covered(merged(holes), point))


def editing(db: Session) -> tuple[Participant, StudySession, datetime]:
    participant = enrol_committed(db, load_bundled(db, "demo"))[0].participant
    session = db.scalars(select(StudySession).where(StudySession.participant_id == participant.id)).first()
    assert session is not None
    start = datetime(2026, 12, 1, 9, 0, tzinfo=UTC)
    start_editing(session, start)
    db.add(PageEvent(participant_id=participant.id, session_id=session.id, page="editor", entered_at=start))
    db.commit()
    return participant, session, start


def save_at(db: Session, session: StudySession, at: datetime, seq: int) -> None:
    db.add(
        CodeSnapshot(
            session_id=session.id, seq=seq, reason="autosave", source="x", sha256="c" * 64, saved_at=at
        )
    )


@pytest.mark.db
def test_typing_counts_a_long_absence_does_not_and_runs_are_shown_apart(db: Session) -> None:
    _participant, session, start = editing(db)
    minute = timedelta(minutes=1)
    for seq, offset in enumerate([1, 2, 3, 4], start=1):  # four minutes of typing
        save_at(db, session, start + offset * minute, seq)
    # A run queued at minute 4 that took two minutes, then typing again at 6 and 7.
    db.add(
        make_run(
            session_id=session.id,
            status="succeeded",
            queued_at=start + 4 * minute,
            finished_at=start + 6 * minute,
        )
    )
    save_at(db, session, start + 6 * minute, 5)
    save_at(db, session, start + 7 * minute, 6)
    # Away for 30 minutes (longer than IDLE_SECONDS), then one more minute of typing.
    save_at(db, session, start + 37 * minute, 7)
    save_at(db, session, start + 38 * minute, 8)
    db.commit()
    effort = effort_of(db, session, now=start + 38 * minute)
    assert effort is not None
    assert IDLE_SECONDS < 30 * 60
    assert effort.waiting == pytest.approx(120)
    assert effort.active == pytest.approx((4 + 1 + 1) * 60), "minutes 0-4, 6-7 and 37-38"
    assert effort.span == pytest.approx(38 * 60) and effort.paused == 0


@pytest.mark.db
def test_a_researchers_pause_is_not_development_time(db: Session) -> None:
    participant, session, start = editing(db)
    minute = timedelta(minutes=1)
    for seq in range(1, 11):
        save_at(db, session, start + seq * minute, seq)
    db.commit()
    change_session(db, participant, session, "pause", "researcher:1", "fire alarm", now=start + 2 * minute)
    change_session(db, participant, session, "resume", "researcher:1", "back", now=start + 5 * minute)
    for row in db.scalars(select(AuditEvent)):
        row.at = start + (2 if row.action == "pause" else 5) * minute
    db.commit()
    effort = effort_of(db, session, now=start + 10 * minute)
    assert effort is not None
    assert effort.paused == pytest.approx(180)
    assert effort.active == pytest.approx(7 * 60)
    assert effort.span == pytest.approx(7 * 60)


@pytest.mark.db
def test_a_session_never_opened_has_no_development_time(db: Session) -> None:
    participant = enrol_committed(db, load_bundled(db, "demo"))[0].participant
    session = db.scalars(select(StudySession).where(StudySession.participant_id == participant.id)).first()
    assert session is not None and effort_of(db, session) is None
