"""A replication on the real platform: bot participants walk Experiments 1 and 2 (Pursuit) over
HTTP, submit reference agents and deliberately weaker ones, and answer the TLX and Likert
questionnaires with a designed pattern; real workers evaluate the study; the results page then
shows the paper's orderings, its statistics equal published values, and the export rebuilds
its tables.

Experiment 1's TLX raw scores are Student's sleep data (R's ``sleep``), moved onto the TLX
scale by an affine map (hours x 10 / 6 * 5 from the smallest): the paired t, the F tests and
the rank tests are unchanged by it, so the page must print R's published numbers.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
from fastapi import FastAPI
from sqlalchemy import select

from app.analysis.service import GroupResults, results
from app.core.db import PROJECT_ROOT
from app.evaluations import service
from app.models import Evaluation, Run
from app.participation.service import Enrolment, enrol
from app.questionnaires.tlx import SCALE_KEYS
from app.studies.service import latest_version, load_study
from tests.fixtures.cluster import Cluster, cluster
from tests.fixtures.evaluated import engine_scores, evaluations_done
from tests.fixtures.notebook import assert_same_tables, run_notebook
from tests.fixtures.submissions import open_next_session
from tests.fixtures.web import Bot, make_app, new_researcher, web_settings

pytestmark = [pytest.mark.integration, pytest.mark.db, pytest.mark.sandbox]
ASSETS = PROJECT_ROOT / "study_assets"
REFERENCE = ASSETS / "reference"
FIXTURES = PROJECT_ROOT / "tests" / "app" / "analysis" / "fixtures"
SLEEP = json.loads((FIXTURES / "paired_r_examples.json").read_text())["sleep"]

SOCCER_QS = (REFERENCE / "soccer" / "qs_shift_mirror.py").read_text()
SOCCER_QA = (REFERENCE / "soccer" / "qa_distance.py").read_text()
# Weaker: shifts of one cell only, no mirror.
WEAK_SOCCER_QS = SOCCER_QS.replace("MAX_SHIFT = 2 ", "MAX_SHIFT = 1 ").replace(
    "    pairs.append((mirror(state), mirror_action(action), MIRROR_SIGMA))\n", ""
)
# One abstract state for everything: nothing can be learned.
FLAWED_QA = "def abstract(state):\n    return 0\n"

PURSUIT_QA = (REFERENCE / "pursuit" / "qa_relative.py").read_text()
PURSUIT_QR = (REFERENCE / "pursuit" / "qr_toward_prey.py").read_text()
PURSUIT_QS = (REFERENCE / "pursuit" / "qs_symmetry.py").read_text()
# Weaker shaping: half the reference's.
WEAK_QR = (
    "from app.rl.domains.pursuit import manhattan\n\n\n"
    "def shaping(state, action, next_state):\n"
    "    return 0.25 * (manhattan(state[2], state[3]) - manhattan(next_state[2], next_state[3]))\n"
)
# Weaker similarity: the left-right mirror only.
WEAK_QS = (
    "from app.rl.domains.pursuit import MIRROR_X_ACTION, mirror_x\n\n\n"
    "def similar(state, action):\n"
    "    return [(mirror_x(state), MIRROR_X_ACTION[action], 0.9)]\n"
)
PURSUIT_FLAWED_QA = "def abstract(state):\n    return 0\n"
# Paid for moving away from the prey.
FLAWED_QR = (
    "from app.rl.domains.pursuit import manhattan\n\n\n"
    "def shaping(state, action, next_state):\n"
    "    return 0.5 * (manhattan(next_state[2], next_state[3]) - manhattan(state[2], state[3]))\n"
)


@dataclass
class Plan:
    """What one bot participant does: the file of each condition, and its answers."""

    sources: dict[str, str]
    tlx: dict[str, dict[str, str]]
    likert: dict[str, dict[str, str]] = field(default_factory=dict)
    demographics: dict[str, str] = field(default_factory=dict)


def ratings_for(total: int) -> dict[str, str]:
    """Six ratings on the 5-point ticks summing to ``total`` (a multiple of 5): raw TLX = total / 6."""
    base, extra = divmod(total // 5, 6)
    return {f"tlx_{key}": str(5 * (base + (i < extra))) for i, key in enumerate(SCALE_KEYS)}


def sleep_raw(hours: float) -> int:
    """The six ratings' total for a sleep value: 5 points per 0.1 h above the smallest (-1.6 h)."""
    return 5 * round((hours + 1.6) * 10)


@pytest.fixture
def group(tmp_path: Path, database_url: str, monkeypatch: pytest.MonkeyPatch) -> Iterator[Cluster]:
    with cluster(tmp_path, database_url, None, monkeypatch) as running:
        running.start_worker(concurrency=2)
        yield running


def walk(app: FastAPI, group: Cluster, entry: Enrolment, plan: Plan) -> None:
    """The bot's whole study in its browser: intake, then each session's editor and questionnaires."""
    bot = Bot(app)
    bot.open(f"/join/{entry.token}")
    bot.submit("/s/consent", {"agree": "yes"})
    bot.submit("/s/demographics", plan.demographics)
    assert bot.path == "/s/tutorial", bot.path
    for number, condition in enumerate(entry.participant.condition_order, 1):
        if number > 1:
            open_next_session(group.sessions, entry.participant.id, number)
            bot.open("/s/")
        bot.submit("/s/tutorial")
        assert bot.editor_data()["session"]["condition"] == condition
        sent = bot.api("POST", "/api/editor/submit", {"source": plan.sources[condition], "seq": 1})
        assert sent.status_code == 200 and sent.json()["redirect"] == "/s/tlx", sent.text
        bot.open("/s/tlx")
        bot.submit("/s/tlx", plan.tlx[condition])
        assert bot.path == "/s/likert", bot.path
        bot.submit("/s/likert", plan.likert.get(condition, {}))
    assert bot.path in ("/s/debrief", "/s/done"), bot.path


def enrolled(group: Cluster, slug: str, count: int) -> list[Enrolment]:
    with group.sessions() as db, db.begin():
        version = latest_version(db, slug)
        assert version is not None
        entries = enrol(db, version, count)
        for entry in entries:
            entry.participant.condition_order  # noqa: B018 - loaded before the session closes
        return entries


def evaluated(group: Cluster, slug: str) -> list[service.Row]:
    """The study evaluated on the workers (one repetition each), every evaluation succeeded."""
    with group.sessions() as db, db.begin():
        service.evaluate_study(db, slug, "test", repetitions=1)
    rows = evaluations_done(group, slug, timeout=1500)
    for row in rows:
        assert row.evaluation.status == "succeeded", (
            row.pseudonym,
            row.evaluation.agent,
            row.evaluation.error_message,
        )
    return rows


def experiment_1_plans() -> list[Plan]:
    """Ten participants: QS mostly the reference, two weaker; QA half the reference, half flawed.
    TLX raw: the sleep data's group 1 in QA, group 2 in QS; Likert: QS clearer than QA."""
    plans = []
    for i, (qa_hours, qs_hours) in enumerate(zip(SLEEP["group1"], SLEEP["group2"], strict=True)):
        plans.append(
            Plan(
                sources={
                    "QA": SOCCER_QA if i % 2 else FLAWED_QA,
                    "QS": WEAK_SOCCER_QS if i < 2 else SOCCER_QS,
                },
                tlx={"QA": ratings_for(sleep_raw(qa_hours)), "QS": ratings_for(sleep_raw(qs_hours))},
                likert={
                    "QA": {"likert_clarity": str(3 + i % 3), "likert_complexity": "4"},
                    "QS": {"likert_clarity": str(6 + i % 3), "likert_complexity": "7"},
                },
                demographics={"age": str(22 + i), "gender": "female" if i % 3 else "male"},
            )
        )
    return plans


def rebuilt_from_export(researcher: Bot, slug: str, folder: Path) -> dict[str, Any]:
    """The study page's zip, read by the study-assets notebook: its tables by group."""
    export = researcher.open(f"/researcher/studies/{slug}/export.zip")
    assert export.status_code == 200 and export.headers["content-type"] == "application/zip"
    (folder / "notebook").mkdir()
    return run_notebook(export.content, folder / "notebook")


def group_of(slug: str, group: Cluster) -> GroupResults:
    with group.sessions() as db:
        return results(db, slug).groups[0]


def means(part: GroupResults, score: str) -> dict[str, float]:
    """Each condition's (and the baseline's) mean score."""
    found = {}
    for row in part.tables.rows:
        value = getattr(row, score).mean
        assert value is not None, row.condition
        found[row.condition] = value
    return found


def test_experiment_1_replicates_on_the_platform(group: Cluster, tmp_path: Path) -> None:
    with group.sessions() as db, db.begin():
        load_study(db, (ASSETS / "studies" / "exp1-soccer.toml").read_text())
    app = make_app(web_settings(str(tmp_path / "web")), group.sessions)
    plans = experiment_1_plans()
    for entry, plan in zip(enrolled(group, "exp1-soccer", len(plans)), plans, strict=True):
        walk(app, group, entry, plan)
    evaluated(group, "exp1-soccer")
    part = group_of("exp1-soccer", group)

    # The paper's ordering in Soccer (higher is better): QS ahead of Q ahead of QA.
    for score in ("average", "asymptotic"):
        found = means(part, score)
        assert found["QS"] > found["Q"] > found["QA"], (score, found)
    rows = {row.condition: row for row in part.tables.rows}
    assert rows["QS"].beneficial.count > rows["QA"].beneficial.count
    (qs_qa,) = [h for h in part.tables.head_to_head if (h.better, h.worse) == ("QS", "QA")]
    assert qs_qa.training.n == 10

    # TLX raw is the sleep data: the page prints R's numbers.
    raw = next(m for m in part.tlx if m.key == "raw")
    one_way, repeated, ranks = raw.tests
    assert repeated.result is not None and repeated.result.n == 10
    assert repeated.result.statistic == pytest.approx(float(SLEEP["t"]) ** 2, abs=5e-3)
    assert repeated.result.p == pytest.approx(float(SLEEP["p_t"]), abs=5e-7)
    (paired,) = repeated.pairwise
    assert abs(paired.statistic) == pytest.approx(abs(float(SLEEP["t"])), abs=5e-5)
    # Two groups: the one-way F is the square of the two-sample t (-1.8608 in R's ?t.test).
    assert one_way.result is not None and one_way.result.statistic == pytest.approx(1.8608**2, abs=1e-3)
    (wilcoxon,) = ranks.pairwise
    assert wilcoxon.p == pytest.approx(float(SLEEP["wilcoxon"]["p"]), abs=5e-7)
    clarity = next(m for m in part.likert if m.key == "clarity")
    assert {d.condition: d.mean for d in clarity.described} == pytest.approx({"QA": 3.9, "QS": 6.9})
    complexity = next(m for m in part.likert if m.key == "complexity")
    assert complexity.reverse_keyed
    assert {d.condition: d.mean for d in complexity.described} == {"QA": 7.0, "QS": 4.0}, "11 - answer"

    # The page shows it, and the export rebuilds it outside the platform.
    with group.sessions() as db:
        researcher = new_researcher(app, db)
    page = researcher.open("/researcher/studies/exp1-soccer/results")
    assert page.status_code == 200 and "10 participants in the analyses" in page.text
    rebuilt = rebuilt_from_export(researcher, "exp1-soccer", tmp_path)["soccer"]
    assert_same_tables(rebuilt, part)
    assert rebuilt["tlx"]["one_way"]["F"] == pytest.approx(one_way.result.statistic)


# Experiment 2's TLX raw scores per condition and participant: QS the most demanding, as the
# paper found in Pursuit. By hand: means 45, 40 and 75 around 53.33, SSB = 2150, SSW = 150,
# so the one-way F(2, 6) = (2150 / 2) / (150 / 6) = 43.
PURSUIT_TLX = {"QA": [40, 45, 50], "QR": [35, 40, 45], "QS": [70, 75, 80]}


def experiment_2_plans() -> list[Plan]:
    """An expert with the reference agents; one with a flawed QA and a weaker QR; one with a
    weaker QS."""
    sources = [
        {"QA": PURSUIT_QA, "QR": PURSUIT_QR, "QS": PURSUIT_QS},
        {"QA": PURSUIT_FLAWED_QA, "QR": WEAK_QR, "QS": PURSUIT_QS},
        {"QA": PURSUIT_QA, "QR": PURSUIT_QR, "QS": WEAK_QS},
    ]
    return [
        Plan(
            sources=mine,
            tlx={c: ratings_for(6 * raws[i]) for c, raws in PURSUIT_TLX.items()},
            likert={c: {"likert_appropriate": "8" if c == "QR" else "5"} for c in mine},
        )
        for i, mine in enumerate(sources)
    ]


def quick_experiment_2() -> str:
    """Experiment 2 as bundled, its Pursuit group only, evaluated on its participant test (a
    repetition of the full procedure takes half a minute to a minute per agent)."""
    text = (ASSETS / "studies" / "exp2-pursuit.toml").read_text()
    quick = text.replace('evaluation = "evaluate"', 'evaluation = "test"')
    mario = re.search(r'\[\[groups\]\]\nkey = "mario".*?(?=\n\[)', quick, re.S)
    assert mario is not None and quick != text
    return quick.replace(mario.group(0), "")


def test_experiment_2_replicates_on_the_platform(group: Cluster, tmp_path: Path) -> None:
    with group.sessions() as db, db.begin():
        load_study(db, quick_experiment_2())
    app = make_app(web_settings(str(tmp_path / "web")), group.sessions)
    plans = experiment_2_plans()
    entries = enrolled(group, "exp2-pursuit", len(plans))
    for entry, plan in zip(entries, plans, strict=True):
        walk(app, group, entry, plan)
    rows = evaluated(group, "exp2-pursuit")
    assert len(rows) == 1 + 4 * len(plans), "one baseline, then QA, QR, QS and QRS of each"

    expert, flawed_qa, _ = (entry.participant for entry in entries)
    verdicts = {(row.pseudonym, row.evaluation.agent): row.verdict for row in rows}
    assert verdicts[(expert.pseudonym, "QR")] == "beneficial"
    assert verdicts[(flawed_qa.pseudonym, "QA")] == "flawed"
    with group.sessions() as db:
        qrs = db.scalars(
            select(Evaluation).where(Evaluation.agent == "QRS", Evaluation.participant_id == expert.id)
        ).one()
        assert qrs.origin is not None and set(qrs.origin["built_from"]) == {"QR", "QS"}
        assert "def shaping" in (qrs.source or "") and "def similar" in (qrs.source or "")
        baseline = db.scalars(select(Evaluation).where(Evaluation.participant_id.is_(None))).one()
        # The worker's scores are the engine's for the same file and seed (its replay for QRS).
        for evaluation in (baseline, qrs):
            (run,) = db.scalars(select(Run).where(Run.evaluation_id == evaluation.id)).all()
            assert (run.average, run.asymptotic) == engine_scores(run), evaluation.agent
            assert (run.result or {}).get("scored_by", {}).get("replay") is (True if run.source else None)

    part = group_of("exp2-pursuit", group)
    assert part.lower_is_better
    # The paper's ordering in Pursuit (fewer steps are better): QR and QRS ahead of QS.
    for score in ("average", "asymptotic"):
        found = means(part, score)
        assert max(found["QR"], found["QRS"]) < found["QS"], (score, found)
    rows_by = {row.condition: row for row in part.tables.rows}
    assert rows_by["QR"].beneficial.count == 3 and rows_by["QA"].beneficial.count < 3
    assert part.tables.both_parts is not None and part.tables.both_parts[0].n == 3
    assert set(part.tables.qrs_gain) == {"QR", "QS"}

    raw = next(m for m in part.tlx if m.key == "raw")
    one_way = raw.tests[0]
    assert one_way.result is not None and one_way.result.statistic == pytest.approx(43.0)
    assert one_way.result.df == (2, 6)
    significant = {(p.a, p.b) for p in one_way.pairwise if p.p_adjusted < 0.05}
    assert {frozenset(pair) for pair in significant} == {frozenset({"QS", "QA"}), frozenset({"QS", "QR"})}
    appropriate = next(m for m in part.likert if m.key == "appropriate")
    assert {d.condition: d.mean for d in appropriate.described} == {"QA": 5.0, "QS": 5.0, "QR": 8.0}

    with group.sessions() as db:
        researcher = new_researcher(app, db)
    rebuilt = rebuilt_from_export(researcher, "exp2-pursuit", tmp_path)["pursuit"]
    assert_same_tables(rebuilt, part)
    assert rebuilt["tlx"]["one_way"]["F"] == pytest.approx(43.0)
