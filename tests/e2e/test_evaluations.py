"""A study's final evaluation on real workers: bot participants of Experiment 1 submit the
reference agents (and one flawed agent each); evaluating the study scores every agent exactly
as the engine does for the same file and seed (the worker's trusted replay of the run's
record), shares one baseline per group, gives the right verdicts, and adds nothing when run
again. Experiment 2 (QRS built from QR and QS) is evaluated in test_replication.py."""

from __future__ import annotations

import json
import re
from collections.abc import Iterator
from pathlib import Path

import pytest
from click.testing import CliRunner
from sqlalchemy import select
from sqlalchemy.orm import Session

from app.cli import main
from app.core.db import PROJECT_ROOT
from app.evaluations import service
from app.models import Participant, Run, RunBatch
from app.participation.service import enrol
from app.studies.service import load_study
from tests.fixtures.cluster import Cluster, cluster
from tests.fixtures.evaluated import engine_scores, evaluations_done
from tests.fixtures.submissions import submit_sources

pytestmark = [pytest.mark.integration, pytest.mark.db, pytest.mark.sandbox]
REFERENCE = PROJECT_ROOT / "study_assets" / "reference"
STUDIES = PROJECT_ROOT / "study_assets" / "studies"
SOCCER = {"QA": "soccer/qa_distance.py", "QS": "soccer/qs_shift_mirror.py"}
# One abstract state for everything: nothing can be learned.
FLAWED_QA = "def abstract(state):\n    return 0\n"


@pytest.fixture
def group(tmp_path: Path, database_url: str, monkeypatch: pytest.MonkeyPatch) -> Iterator[Cluster]:
    with cluster(tmp_path, database_url, None, monkeypatch) as running:
        running.start_worker(concurrency=2)
        yield running


def enrolled(db: Session, slug: str, count: int) -> list[Participant]:
    from app.studies.service import latest_version

    version = latest_version(db, slug)
    assert version is not None
    return [entry.participant for entry in enrol(db, version, count)]


def test_a_study_is_evaluated_on_the_workers_with_a_shared_baseline_and_verdicts(group: Cluster) -> None:
    with group.sessions() as db, db.begin():
        load_study(db, (STUDIES / "exp1-soccer.toml").read_text())
        good, bad = enrolled(db, "exp1-soccer", 2)
        submit_sources(db, good, {c: (REFERENCE / p).read_text() for c, p in SOCCER.items()})
        submit_sources(db, bad, {"QA": FLAWED_QA, "QS": (REFERENCE / SOCCER["QS"]).read_text()})
    with group.sessions() as db, db.begin():
        first = service.evaluate_study(db, "exp1-soccer", "test", repetitions=2)
    assert first.created == 5, "Q once for the group, then each agent"
    soccer = evaluations_done(group, "exp1-soccer")

    with group.sessions() as db:
        for row in soccer:
            assert row.evaluation.status == "succeeded", (row.evaluation.agent, row.evaluation.error_message)
            runs = db.scalars(select(Run).where(Run.evaluation_id == row.evaluation.id)).all()
            assert len(runs) == 2
            for run in runs:
                assert (run.average, run.asymptotic) == engine_scores(run), (
                    row.pseudonym,
                    row.evaluation.agent,
                )
                # A participant's agent is scored by the worker's replay, never by the child.
                replayed = (run.result or {}).get("scored_by", {}).get("replay")
                assert replayed is (True if run.source else None), (row.evaluation.agent, run.result)
                # Its points were written once, with its ending: the stored curve's.
                points = db.scalars(
                    select(RunBatch.score).where(RunBatch.run_id == run.id).order_by(RunBatch.index)
                ).all()
                assert list(points) == (run.result or {})["curves"][0]
        (baseline,) = [row for row in soccer if row.evaluation.participant_id is None]
        for row in soccer:
            if row.evaluation.participant_id is not None:
                assert row.baseline is not None and row.baseline.id == baseline.evaluation.id
                assert row.evaluation.seed == row.baseline.seed, "common random numbers"

    verdicts = {(row.pseudonym, row.evaluation.agent): row.verdict for row in soccer}
    assert verdicts[(good.pseudonym, "QS")] == "beneficial"
    assert verdicts[(bad.pseudonym, "QA")] == "flawed"

    with group.sessions() as db, db.begin():
        again = service.evaluate_study(db, "exp1-soccer", "test", repetitions=2)
    assert (again.created, again.resumed, again.kept) == (0, 0, 5), "nothing is missing"


def test_the_command_evaluates_waits_and_writes_one_record_per_agent(group: Cluster, tmp_path: Path) -> None:
    with group.sessions() as db, db.begin():
        load_study(db, (STUDIES / "exp1-soccer.toml").read_text())
        (participant,) = enrolled(db, "exp1-soccer", 1)
        submit_sources(db, participant, {"QA": FLAWED_QA, "QS": (REFERENCE / SOCCER["QS"]).read_text()})
    report = tmp_path / "report.json"
    answer = CliRunner().invoke(
        main, ["evaluate", "exp1-soccer", "--repetitions", "1", "--wait", "--json", str(report)]
    )
    assert answer.exit_code == 0, answer.output
    records = json.loads(report.read_text())
    assert sorted(record["condition"] for record in records) == ["QA", "QS"]
    for record in records:
        assert record["participant"] == participant.pseudonym and record["status"] == "succeeded"
        assert record["baseline"]["evaluation_id"] and record["verdict"] in ("beneficial", "flawed")
        assert record["average_stderr"] == 0.0 and "within one standard error" in record["rule"]
    assert {r["condition"]: r["verdict"] for r in records}["QA"] == "flawed"


MARIO = {"QA": "mario/qa_near_only.py", "QR": "mario/qr_rightward.py", "QS": "mario/qs_run_and_fire.py"}


def mario_experiment_2() -> str:
    """Experiment 2's Mario group alone, evaluated on its participant test (7,500 games)."""
    text = (
        (STUDIES / "exp2-pursuit.toml").read_text().replace('evaluation = "evaluate"', 'evaluation = "test"')
    )
    pursuit = re.search(r'\[\[groups\]\]\nkey = "pursuit".*?(?=\n\[)', text, re.S)
    assert pursuit is not None
    return text.replace(pursuit.group(0), "")


def test_a_mario_participants_agents_are_scored_by_the_workers_replay(group: Cluster) -> None:
    # Mario's functions are recorded by state (its cache is keyed by rows): the trusted
    # replay answers from that record, and its scores are the engine's for the file.
    with group.sessions() as db, db.begin():
        load_study(db, mario_experiment_2())
        (player,) = enrolled(db, "exp2-pursuit", 1)
        submit_sources(db, player, {c: (REFERENCE / p).read_text() for c, p in MARIO.items()})
        launch = service.evaluate_study(db, "exp2-pursuit", "test", repetitions=1)
    assert launch.created == 5, "Q, QA, QR, QS and the QRS built from QR and QS"
    rows = evaluations_done(group, "exp2-pursuit")
    with group.sessions() as db:
        for row in rows:
            assert row.evaluation.status == "succeeded", (row.evaluation.agent, row.evaluation.error_message)
            (run,) = db.scalars(select(Run).where(Run.evaluation_id == row.evaluation.id)).all()
            assert (run.average, run.asymptotic) == engine_scores(run), row.evaluation.agent
            replayed = (run.result or {}).get("scored_by", {}).get("replay")
            assert replayed is (True if run.source else None), (row.evaluation.agent, run.result)
    verdicts = {row.evaluation.agent: row.verdict for row in rows if row.evaluation.participant_id}
    assert verdicts["QR"] == "beneficial", verdicts
