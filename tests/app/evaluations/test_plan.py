"""What evaluating Experiment 2 makes, before any worker runs it: one baseline per group,
each participant's agents from their submissions, QRS built from a participant's QR and QS
(its origin recorded, its file a valid QRS), and the agents without a submission skipped."""

from __future__ import annotations

import pytest
from sqlalchemy import select
from sqlalchemy.orm import Session

from app.core.db import PROJECT_ROOT
from app.evaluations.service import evaluate_study, group_seed
from app.models import Evaluation, StudySession, Submission
from app.rl.hooks import check_source
from tests.fixtures.submissions import submit_sources
from tests.fixtures.web import enrol_committed, load_bundled

pytestmark = pytest.mark.db
REFERENCE = PROJECT_ROOT / "study_assets" / "reference" / "pursuit"
PURSUIT = {"QA": "qa_relative.py", "QR": "qr_toward_prey.py", "QS": "qs_symmetry.py"}


def test_experiment_2s_plan_shares_its_baseline_builds_qrs_and_skips_what_is_missing(db: Session) -> None:
    enrolled = [e.participant for e in enrol_committed(db, load_bundled(db, "exp2-pursuit"), 4)]
    expert, careless = [p for p in enrolled if p.group_key == "pursuit"]
    submit_sources(db, expert, {c: (REFERENCE / name).read_text() for c, name in PURSUIT.items()})
    submit_sources(db, careless, {"QR": "def shaping(state, action, next_state):\n    return -1.0\n"})
    launch = evaluate_study(db, "exp2-pursuit", "test", repetitions=1)
    db.commit()
    assert launch.created == 7, "each group's baseline, the expert's four, the careless one's QR"
    assert len([s for s in launch.skipped if " mario " in s]) == 2 * 4, "the Mario pair wrote nothing"
    assert [s for s in launch.skipped if " pursuit " in s] == [
        f"{careless.pseudonym} pursuit QA: no QA submission yet",
        f"{careless.pseudonym} pursuit QS: no QS submission yet",
        f"{careless.pseudonym} pursuit QRS: no QRS submission yet",
    ]
    everything = db.scalars(select(Evaluation).order_by(Evaluation.id)).all()
    assert [(e.agent, e.group_key) for e in everything if e.participant_id is None] == [
        ("Q", "pursuit"),
        ("Q", "mario"),
    ]
    evaluations = [e for e in everything if e.group_key == "pursuit"]
    assert [(e.agent, e.participant_id) for e in evaluations] == [
        ("Q", None),
        *[(agent, expert.id) for agent in ("QA", "QR", "QS", "QRS")],
        ("QR", careless.id),
    ]
    assert {e.seed for e in evaluations} == {group_seed("exp2-pursuit", "pursuit")}
    assert {e.procedure for e in evaluations} == {"evaluate"} and {e.repetitions for e in evaluations} == {1}
    assert all(e.request["options"] == {"study_timing": True} for e in evaluations)
    qrs = evaluations[4]
    qr, qs = (
        db.scalars(
            select(Submission)
            .join(StudySession, StudySession.id == Submission.session_id)
            .where(StudySession.participant_id == expert.id, StudySession.condition == condition)
        ).one()
        for condition in ("QR", "QS")
    )
    assert qrs.origin is not None and qrs.origin["built_from"] == {"QR": qr.id, "QS": qs.id}
    assert qrs.submission_id is None and qrs.source is not None
    check_source(qrs.source, "QRS", False)
    qa = evaluations[1]
    assert qa.submission_id is not None and qa.source == (REFERENCE / PURSUIT["QA"]).read_text()
