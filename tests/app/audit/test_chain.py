"""The audit log's chain: every row links to the one before it, in id order, even when
transactions write rows at the same time; an edited or removed row breaks it there, and the
page and the CSV say so and filter."""

from __future__ import annotations

import csv
import io
import threading
from itertools import pairwise
from pathlib import Path

import pytest
from fastapi import FastAPI
from sqlalchemy import Engine, delete, select, update
from sqlalchemy.orm import Session

from app.audit.service import check_chain
from app.core.db import make_session_factory
from app.models import AuditEvent
from tests.fixtures.web import make_app, new_researcher, web_settings

pytestmark = pytest.mark.db


def write_rows(engine: Engine, actor: str, count: int) -> None:
    """``count`` rows, one transaction each."""
    sessions = make_session_factory(engine)
    for i in range(count):
        with sessions() as db, db.begin():
            db.add(AuditEvent(actor=actor, action="test", reason=f"{actor} {i}", detail={"i": i, "x": 0.1}))


def test_rows_written_together_by_several_transactions_form_one_chain(engine: Engine, db: Session) -> None:
    writers = [threading.Thread(target=write_rows, args=(engine, f"writer:{n}", 15)) for n in range(3)]
    for writer in writers:
        writer.start()
    for writer in writers:
        writer.join()
    with make_session_factory(engine)() as db, db.begin():
        db.add_all([AuditEvent(actor="batch", action="test", reason=str(i)) for i in range(3)])
    db.expire_all()
    found = check_chain(db)
    assert (found.chained, found.unchained, found.broken_at) == (48, 0, None)
    rows = db.scalars(select(AuditEvent).order_by(AuditEvent.id)).all()
    assert rows[0].prev_sha256 is None
    assert all(b.prev_sha256 == a.sha256 for a, b in pairwise(rows))


def test_an_edited_or_removed_row_breaks_the_chain_there(engine: Engine, db: Session) -> None:
    write_rows(engine, "researcher:1", 5)
    ids = db.scalars(select(AuditEvent.id).order_by(AuditEvent.id)).all()
    db.execute(update(AuditEvent).where(AuditEvent.id == ids[2]).values(reason="something else"))
    db.commit()
    assert check_chain(db).broken_at == ids[2]
    db.execute(update(AuditEvent).where(AuditEvent.id == ids[2]).values(reason="researcher:1 2"))
    db.commit()
    assert check_chain(db).broken_at is None
    db.execute(delete(AuditEvent).where(AuditEvent.id == ids[1]))
    db.commit()
    assert check_chain(db).broken_at == ids[2]


def test_rows_from_before_the_chain_are_counted_apart(engine: Engine, db: Session) -> None:
    write_rows(engine, "old", 2)
    db.execute(update(AuditEvent).values(prev_sha256=None, sha256=None))
    db.commit()
    write_rows(engine, "new", 2)
    found = check_chain(db)
    assert (found.chained, found.unchained, found.broken_at) == (2, 2, None)


@pytest.fixture
def app(engine: Engine, tmp_path: Path) -> FastAPI:
    return make_app(web_settings(str(tmp_path)), make_session_factory(engine))


def test_the_page_filters_says_whether_the_chain_holds_and_exports_csv(
    app: FastAPI, engine: Engine, db: Session
) -> None:
    write_rows(engine, "researcher:1", 3)
    write_rows(engine, "scheduler", 2)
    bot = new_researcher(app, db)
    page = bot.open("/researcher/audit?actor=scheduler")
    assert page.status_code == 200
    assert "The chain holds: 5 rows linked" in page.text
    assert page.text.count("<td>scheduler</td>") == 2 and "<td>researcher:1</td>" not in page.text
    download = bot.client.get("/researcher/audit.csv", params={"actor": "researcher:1"})
    rows = list(csv.DictReader(io.StringIO(download.text)))
    assert [row["reason"] for row in rows] == ["researcher:1 0", "researcher:1 1", "researcher:1 2"]
    assert all(len(row["sha256"]) == 64 for row in rows)
    first = db.scalars(select(AuditEvent.id).order_by(AuditEvent.id)).first()
    db.execute(update(AuditEvent).where(AuditEvent.id == first).values(actor="nobody"))
    db.commit()
    assert f"The chain breaks at row #{first}" in bot.open("/researcher/audit").text


def test_the_log_comes_in_pages_that_keep_their_filter(app: FastAPI, engine: Engine, db: Session) -> None:
    with make_session_factory(engine)() as writer, writer.begin():
        writer.add_all([AuditEvent(actor="scheduler", action="test", reason=str(i)) for i in range(201)])
        writer.add(AuditEvent(actor="other", action="test"))
    bot = new_researcher(app, db)
    first = bot.open("/researcher/audit?actor=scheduler")
    assert "Page 1 of 2" in first.text and first.text.count("<td>scheduler</td>") == 200
    assert 'href="?action=&amp;actor=scheduler&amp;study=&amp;page=2"' in first.text
    second = bot.open("/researcher/audit?action=&actor=scheduler&study=&page=2")
    assert second.text.count("<td>scheduler</td>") == 1 and "<td>other</td>" not in second.text
