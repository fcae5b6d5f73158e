"""The results page on a study whose evaluations and answers are written by the test: the
tables count the designed agents, reverse-keyed answers are reversed, excluded participants are
left out, the figure's data downloads, and assistants are refused."""

from __future__ import annotations

import csv
import io
import zipfile
from pathlib import Path

import pytest
from fastapi import FastAPI
from sqlalchemy import Engine
from sqlalchemy.orm import Session

from app.analysis.service import results
from app.core.db import make_session_factory
from app.models import Participant, Role
from tests.fixtures.notebook import assert_same_tables, run_notebook
from tests.fixtures.results import BASELINE, GAMES, designed_study
from tests.fixtures.web import make_app, new_researcher, web_settings

pytestmark = pytest.mark.db


@pytest.fixture
def study(db: Session) -> list[Participant]:
    return designed_study(db)


def test_the_tables_count_the_designed_agents(db: Session, study: list[Participant]) -> None:
    found = results(db, "exp2-pursuit")
    assert (found.included, found.left_out) == (7, 1), "the Mario group's four count, unsubmitted"
    part = found.groups[0]
    assert part.lower_is_better and part.tables.conditions == ["QA", "QR", "QS", "QRS"]
    rows = {row.condition: row for row in part.tables.rows}
    assert rows["QA"].average.mean == pytest.approx((150 + 120 + 600) / 3)
    assert (rows["QA"].better_training.count, rows["QA"].better_training.n) == (1, 3)
    assert rows["QS"].better_training.count == 3 and rows["QS"].better_asymptotic.count == 2
    assert rows["Q"].average.mean == 140.0
    # Best during training: p0's QRS (38), p1's QR (40), p2's QRS (35).
    assert (rows["QRS"].best_training.count, rows["QR"].best_training.count) == (2, 1)
    both = part.tables.both_parts
    assert both is not None and both[0].count == 2
    correlation = {(c.a, c.b): c for c in part.tables.correlations}
    assert correlation["QR", "QRS"].n == 3 and correlation["QR", "QRS"].r is not None
    assert [curve.name for curve in part.curves] == ["QA", "QR", "QS", "QRS", "Q"]
    assert part.curves[-1].mean == BASELINE[2] and part.curves[0].games == GAMES


def test_questionnaires_are_tested_and_reverse_keys_reversed(db: Session, study: list[Participant]) -> None:
    part = results(db, "exp2-pursuit").groups[0]
    raw = next(m for m in part.tlx if m.key == "raw")
    means = {d.condition: (d.mean, d.n) for d in raw.described}
    assert means == {"QA": (45.0, 3), "QR": (40.0, 3), "QS": (75.0, 3)}
    anova = next(t for t in raw.tests if t.test == "one-way ANOVA")
    assert anova.result is not None and anova.result.n == 9 and anova.result.df == (2, 6)
    # By hand: group means 45, 40, 75 around 53.33; SSB = 3 * (69.44 + 177.78 + 469.44) = 2150,
    # SSW = 6 * 25 = 150; F = (2150 / 2) / (150 / 6) = 43.
    assert anova.result.statistic == pytest.approx(43.0)
    complexity = next(m for m in part.likert if m.key == "complexity")
    assert complexity.reverse_keyed and {d.mean for d in complexity.described} == {8.0}
    physical = next(m for m in part.tlx if m.key == "physical")
    assert all(t.result is None and t.problem for t in physical.tests), "nothing answered: a reason"


def test_the_page_shows_the_tables_and_the_figure_data_downloads(
    engine: Engine, tmp_path: Path, db: Session, study: list[Participant]
) -> None:
    app: FastAPI = make_app(web_settings(str(tmp_path)), make_session_factory(engine))
    bot = new_researcher(app, db)
    page = bot.open("/researcher/studies/exp2-pursuit/results")
    assert page.status_code == 200
    assert 'id="summary-pursuit"' in page.text and "7 participants in the analyses; 1 left out" in page.text
    assert "QRS better than both its QR and its QS" in page.text
    data = bot.open("/researcher/studies/exp2-pursuit/results/pursuit/curves.csv")
    assert data.status_code == 200 and data.headers["content-type"].startswith("text/csv")
    lines = data.text.strip().splitlines()
    assert lines[0] == "curve,point,games,mean,stderr,n" and len(lines) == 1 + 5 * 3
    assert bot.open("/researcher/studies/exp2-pursuit/results/nope/curves.csv").status_code == 404
    assert bot.open("/researcher/studies/nope/results").status_code == 404
    assistant = new_researcher(app, db, Role.ASSISTANT)
    assert assistant.open("/researcher/studies/exp2-pursuit/results").status_code == 403


def test_the_notebook_rebuilds_the_tables_from_the_export(
    engine: Engine, tmp_path: Path, db: Session, study: list[Participant]
) -> None:
    app: FastAPI = make_app(web_settings(str(tmp_path)), make_session_factory(engine))
    export = new_researcher(app, db).open("/researcher/studies/exp2-pursuit/export.zip")
    assert export.status_code == 200
    rebuilt = run_notebook(export.content, tmp_path)
    part = results(db, "exp2-pursuit").groups[0]
    assert_same_tables(rebuilt["pursuit"], part)
    raw = next(m for m in part.tlx if m.key == "raw")
    one_way = raw.tests[0].result
    assert one_way is not None
    assert one_way.statistic == pytest.approx(43.0)
    assert rebuilt["pursuit"]["tlx"]["one_way"]["F"] == pytest.approx(one_way.statistic)
    assert (tmp_path / "out" / "curves-pursuit.html").is_file()


def test_the_export_carries_the_pages_numbers(
    engine: Engine, tmp_path: Path, db: Session, study: list[Participant]
) -> None:
    app: FastAPI = make_app(web_settings(str(tmp_path)), make_session_factory(engine))
    export = new_researcher(app, db).open("/researcher/studies/exp2-pursuit/export.zip")
    with zipfile.ZipFile(io.BytesIO(export.content)) as archive:
        agents = list(csv.DictReader(io.StringIO(archive.read("results/agents.csv").decode())))
        tests = list(csv.DictReader(io.StringIO(archive.read("results/tests.csv").decode())))
        curves = list(csv.DictReader(io.StringIO(archive.read("results/curves.csv").decode())))
    part, mario = results(db, "exp2-pursuit").groups
    expected = [("pursuit", row.condition) for row in part.tables.rows]
    expected += [("mario", row.condition) for row in mario.tables.rows]
    assert [(a["group"], a["condition"]) for a in agents] == expected
    assert all(a["agents"] == "0" for a in agents if a["group"] == "mario" and a["condition"] != "Q")
    for exported, row in zip(agents, part.tables.rows, strict=False):
        assert float(exported["average"]) == pytest.approx(row.average.mean)
        assert int(exported["beneficial"]) == row.beneficial.count
        assert int(exported["best_training"]) == row.best_training.count
    (raw_anova,) = [
        t for t in tests if t["group"] == "pursuit" and t["measure"] == "raw" and t["test"] == "one-way ANOVA"
    ]
    assert float(raw_anova["statistic"]) == pytest.approx(43.0) and float(raw_anova["df1"]) == 2
    nobody = [t for t in tests if t["measure"] == "physical"]
    assert nobody and all(t["problem"] and not t["statistic"] for t in nobody)
    assert len([c for c in curves if c["group"] == "pursuit"]) == 5 * len(GAMES)
