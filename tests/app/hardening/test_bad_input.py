"""No input gives a 500: each bad one is answered with a 4xx and a plain message, and nothing of it
is stored. The named cases first, then property-based fuzzing of every form and JSON endpoint."""

from __future__ import annotations

import json
from typing import Any
from urllib.parse import quote

import pytest
from fastapi import FastAPI
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from sqlalchemy import delete, func, select, update
from sqlalchemy.orm import Session

from app.models import Base, Demographics, Page, Participant, Run, RunStatus, StudySession, Submission
from tests.app.hardening.conftest import MakeApp, in_editor, with_worker
from tests.fixtures.web import Bot, enrol_committed, load_bundled

pytestmark = pytest.mark.db
FUZZ = settings(
    max_examples=25,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
GENEROUS = {"SAVES_PER_MINUTE": "100000", "RUNS_PER_MINUTE": "100000", "CHECKS_PER_MINUTE": "100000"}


def row_counts(db: Session) -> dict[str, int]:
    """How many rows each table holds."""
    db.expire_all()
    return {
        table.name: db.scalar(select(func.count()).select_from(table)) or 0
        for table in Base.metadata.sorted_tables
    }


def demographics_bot(app: FastAPI, db: Session) -> Bot:
    """A participant on the demographics page."""
    enrolled = enrol_committed(db, load_bundled(db, "demo"))[0]
    bot = Bot(app)
    bot.open(f"/join/{enrolled.token}")
    bot.submit("/s/consent", {"agree": "yes"})
    assert bot.path == "/s/demographics"
    return bot


@pytest.fixture
def generous(make: MakeApp) -> FastAPI:
    """The app with rate limits no fuzzing reaches."""
    return make(**GENEROUS)


def test_a_nul_byte_in_a_form_field_is_refused_and_nothing_is_stored(app: FastAPI, db: Session) -> None:
    bot = demographics_bot(app, db)
    refused = bot.submit("/s/demographics", {"major": "Physics\x00", "age": "30"})
    assert refused.status_code == 400 and "NUL" in refused.text
    assert db.scalar(select(func.count(Demographics.id))) == 0


@pytest.mark.parametrize("age", ["²", "٣٠", "9" * 5000])
def test_an_age_in_anything_but_ascii_digits_is_a_form_error(app: FastAPI, db: Session, age: str) -> None:
    bot = demographics_bot(app, db)
    page = bot.submit("/s/demographics", {"age": age})
    assert page.status_code == 400 and "whole years" in page.text
    assert db.scalar(select(func.count(Demographics.id))) == 0


def test_code_with_a_nul_byte_is_refused_with_a_message(app: FastAPI, db: Session) -> None:
    bot, _ = in_editor(app, db)
    before = row_counts(db)
    for path in ("/api/editor/save", "/api/editor/run", "/api/editor/submit"):
        answer = bot.api("POST", path, {"source": "x = 1\x00\n", "seq": 1})
        assert answer.status_code == 422 and "NUL" in answer.json()["detail"], path
    answer = bot.api("POST", "/api/editor/check", {"source": "x = 1\x00\n"})
    assert answer.status_code == 422
    assert row_counts(db) == before


@pytest.mark.parametrize("seq", [2**31, 2**63, 2**64 + 1, 10**400, True, "7"])
def test_a_sequence_number_outside_32_bits_or_not_an_integer_is_refused(
    app: FastAPI, db: Session, seq: Any
) -> None:
    bot, _ = in_editor(app, db)
    before = row_counts(db)
    body = (
        json.dumps({"source": "x = 1\n", "seq": seq})
        if seq != 10**400
        else '{"source": "x", "seq": 1' + "0" * 400 + "}"
    )
    answer = bot.client.post(
        "/api/editor/save",
        content=body,
        headers={"X-CSRF-Token": bot.csrf, "Content-Type": "application/json"},
    )
    assert answer.status_code == 422 and isinstance(answer.json()["detail"], str)
    assert row_counts(db) == before


def test_deeply_nested_json_is_refused_with_a_message(app: FastAPI, db: Session) -> None:
    bot, _ = in_editor(app, db)
    nested = "[" * 50_000 + "]" * 50_000  # within the body cap, past the parser's recursion
    answer = bot.client.post(
        "/api/editor/save",
        content=nested,
        headers={"X-CSRF-Token": bot.csrf, "Content-Type": "application/json"},
    )
    assert answer.status_code == 422 and "does not understand" in answer.json()["detail"]


@pytest.mark.parametrize("run_id", [str(2**64), str(2**31), "0", "-1", "1e3", "١"])
def test_a_run_id_past_32_bits_or_not_a_number_is_a_422(app: FastAPI, db: Session, run_id: str) -> None:
    bot, _ = in_editor(app, db)
    for method, path in (("POST", "cancel"), ("GET", "replay"), ("GET", "events")):
        answer = bot.api(method, f"/api/runs/{quote(run_id)}/{path}")
        assert answer.status_code == 422, (run_id, path)
        assert isinstance(answer.json()["detail"], str)


def finished_run(db: Session, session_id: int) -> int:
    """A succeeded test run of the session, with no points."""
    run = Run(
        kind="test",
        status=RunStatus.SUCCEEDED.value,
        session_id=session_id,
        domain="soccer-v1",
        condition="Q",
        procedure="test",
        seed=1,
        request={},
        engine_version="test",
        limits={},
    )
    db.add(run)
    db.commit()
    return run.id


@pytest.mark.parametrize("last_id", ["9" * 40, "9" * 19])
def test_a_last_event_id_that_is_not_a_plain_number_restarts_the_stream(
    app: FastAPI, db: Session, last_id: str
) -> None:
    bot, session = in_editor(app, db)
    run_id = finished_run(db, session.id)
    answer = bot.client.get(
        f"/api/runs/{run_id}/events", headers={"Last-Event-ID": last_id.encode("latin-1")}
    )
    assert answer.status_code == 200 and "event: end" in answer.text


# Fuzzing: every form and JSON endpoint, on whichever database the suite runs.

nasty_text = st.one_of(
    st.text(max_size=30),
    st.text(alphabet=st.sampled_from("0123456789²١٣\x00 -.e"), max_size=12),
    st.sampled_from(["\x00", "yes", "30", "10" * 40, "K7MQ-2XPA", "QA", "other", "50", "5", "mental"]),
)
form_fields = st.dictionaries(
    st.one_of(
        st.sampled_from(
            ["csrf_token", "agree", "age", "gender", "degree", "major", "rl_experience", "comment", "code"]
            + [f"tlx_{s}" for s in ("mental", "physical", "temporal", "performance", "effort", "frustration")]
            + [f"pair_{n}" for n in range(15)]
            + [f"likert_{n}" for n in range(1, 5)]
            + ["username", "password"]
        ),
        st.text(max_size=10),
    ),
    nasty_text,
    max_size=8,
)
json_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(min_value=-(2**70), max_value=2**70)
    | st.floats(allow_nan=False)
    | nasty_text,
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=4),
    max_leaves=12,
)
editor_bodies = st.one_of(
    st.fixed_dictionaries({"source": nasty_text, "seq": st.integers(min_value=-(2**70), max_value=2**70)}),
    st.dictionaries(st.sampled_from(["source", "seq", "extra"]), json_values, max_size=3),
    json_values,
)


def stores_nothing_when_refused(db: Session, before: dict[str, int], status: int) -> None:
    """A 4xx answer left every table as it was (page visits apart, which the GET that showed it made)."""
    assert status < 500
    if 400 <= status < 500:
        after = row_counts(db)
        assert {k: v for k, v in after.items() if k != "page_events"} == {
            k: v for k, v in before.items() if k != "page_events"
        }


FORM_PAGES = [Page.CONSENT, Page.DEMOGRAPHICS, Page.TUTORIAL, Page.TLX, Page.LIKERT, Page.DEBRIEF]


@pytest.mark.parametrize("page", FORM_PAGES)
def test_fuzzed_forms_of_every_participant_page_never_give_a_5xx(
    generous: FastAPI, db: Session, page: Page
) -> None:
    enrolled = enrol_committed(db, load_bundled(db, "demo"))[0]
    bot = Bot(generous)
    bot.open(f"/join/{enrolled.token}")

    @FUZZ
    @given(fields=form_fields, with_csrf=st.booleans())
    def post(fields: dict[str, str], with_csrf: bool) -> None:
        db.execute(
            update(Participant).where(Participant.id == enrolled.participant.id).values(page=page.value)
        )
        db.commit()
        before = row_counts(db)
        form = ({"csrf_token": bot.csrf} if with_csrf else {}) | fields
        answer = bot.client.post(f"/s/{page.value}", data=form)
        stores_nothing_when_refused(db, before, answer.status_code)

    post()


def test_fuzzed_sign_in_forms_never_give_a_5xx(generous: FastAPI, db: Session) -> None:
    bot = Bot(generous)
    bot.open("/join")

    @FUZZ
    @given(
        path=st.sampled_from(["/join", "/researcher/login", "/signout", "/researcher/logout"]),
        fields=form_fields,
    )
    def post(path: str, fields: dict[str, str]) -> None:
        before = row_counts(db)
        answer = bot.client.post(path, data={"csrf_token": bot.csrf} | fields)
        stores_nothing_when_refused(db, before, answer.status_code)

    post()


@pytest.mark.parametrize(
    "path", ["/api/editor/save", "/api/editor/check", "/api/editor/run", "/api/editor/submit"]
)
def test_fuzzed_json_bodies_of_every_editor_call_never_give_a_5xx(
    generous: FastAPI, db: Session, path: str
) -> None:
    with_worker(db)
    bot, session = in_editor(generous, db)

    @FUZZ
    @given(body=editor_bodies, raw=st.one_of(st.none(), st.binary(max_size=64)))
    def post(body: Any, raw: bytes | None) -> None:
        # A submit that went through ends the session: open it again for the next example.
        db.execute(delete(Submission).where(Submission.session_id == session.id))
        db.execute(update(StudySession).where(StudySession.id == session.id).values(status="editing"))
        db.execute(update(Participant).where(Participant.id == session.participant_id).values(page="editor"))
        db.commit()
        content = raw if raw is not None else json.dumps(body).encode()
        before = row_counts(db)
        answer = bot.client.post(
            path, content=content, headers={"X-CSRF-Token": bot.csrf, "Content-Type": "application/json"}
        )
        stores_nothing_when_refused(db, before, answer.status_code)

    post()


def test_fuzzed_run_ids_and_event_ids_never_give_a_5xx(generous: FastAPI, db: Session) -> None:
    bot, session = in_editor(generous, db)
    run_id = finished_run(db, session.id)

    @FUZZ
    @given(
        segment=st.one_of(
            st.integers(min_value=-(2**70), max_value=2**70).map(str),
            st.just(str(run_id)),
            st.text(min_size=1, max_size=12),
        ),
        action=st.sampled_from([("POST", "cancel"), ("GET", "replay"), ("GET", "events")]),
        last_id=st.one_of(st.none(), st.text(max_size=25)),
    )
    def call(segment: str, action: tuple[str, str], last_id: str | None) -> None:
        headers = {"X-CSRF-Token": bot.csrf}
        if last_id is not None:
            headers["Last-Event-ID"] = last_id.encode("utf-8", "replace")  # type: ignore[assignment]
        answer = bot.client.request(
            action[0], f"/api/runs/{quote(segment, safe='')}/{action[1]}", headers=headers
        )
        assert answer.status_code < 500

    call()
