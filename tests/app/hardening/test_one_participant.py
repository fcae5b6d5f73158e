"""One participant's load cannot slow anyone else: no pool exhaustion, bounded requests and streams."""

from __future__ import annotations

import asyncio
from collections import Counter
from typing import Any

import httpx
import pytest
from fastapi import FastAPI
from sqlalchemy.orm import Session

from app.core.db import make_engine, make_session_factory
from app.main import sweep_deadlines
from app.rl.limits import limits_for
from app.rl.runs import RunRequest
from app.runs.service import create_test_run
from tests.app.hardening.conftest import MakeApp, in_editor, served
from tests.fixtures.web import Bot

pytestmark = pytest.mark.db
BURST = 60
TIMEOUT = httpx.Timeout(25.0)
"""Longer than any honest answer here, shorter than the pool's 30 s timeout that used to end a stall."""


def cookies(bot: Bot) -> dict[str, str]:
    """The bot's signed session cookie, for another client."""
    value = bot.client.cookies.get("sasslab")
    assert value
    return {"sasslab": value}


async def burst(base: str, bot: Bot, count: int, path: str = "/api/editor/state") -> Counter[int]:
    """``count`` parallel GETs with one participant's cookie; their status codes."""
    async with httpx.AsyncClient(base_url=base, cookies=cookies(bot), timeout=TIMEOUT) as client:
        answers = await asyncio.gather(*(client.get(path) for _ in range(count)), return_exceptions=True)
    return Counter(a.status_code if isinstance(a, httpx.Response) else 0 for a in answers)


def test_sixty_parallel_requests_of_one_participant_neither_exhaust_the_pool_nor_stall_other_pages(
    make: MakeApp, migrated_url: str, db: Session
) -> None:
    engine = make_engine(migrated_url)  # the default pool: 5 connections and 10 more at most
    try:
        app = make(make_session_factory(engine), REQUESTS_IN_FLIGHT="1000")
        bot, _ = in_editor(app, db)

        async def scenario(base: str) -> tuple[Counter[int], int, list[int]]:
            loop = asyncio.get_running_loop()
            load = asyncio.create_task(burst(base, bot, BURST))
            await asyncio.sleep(0.05)
            async with httpx.AsyncClient(base_url=base, timeout=TIMEOUT) as other:
                join_page = (await other.get("/join")).status_code
            swept = await loop.run_in_executor(None, sweep_deadlines, app.state.sessions)
            return await load, join_page, swept

        with served(app) as base:
            statuses, join_page, swept = asyncio.run(scenario(base))
    finally:
        engine.dispose()
    assert statuses == Counter({200: BURST}), "every request is answered, none fails on the pool"
    assert join_page == 200, "a page that needs no database is answered during the burst"
    assert swept == [], "the deadline sweep ran during the burst"


def hostile_run(db: Session, session_id: int) -> int:
    """A queued test run of the hostile participant's session, whose stream stays open."""
    run = create_test_run(
        db, RunRequest("soccer-v1", "Q"), limits_for("soccer-v1", "test").as_dict(), session_id=session_id
    )
    db.commit()
    return run.id


def test_a_hostile_participants_burst_and_streams_are_bounded_and_others_are_served(
    app: FastAPI, db: Session
) -> None:
    hostile, hostile_session = in_editor(app, db)
    honest, _ = in_editor(app, db)
    run_id = hostile_run(db, hostile_session.id)

    async def scenario(base: str) -> dict[str, Any]:
        async with (
            httpx.AsyncClient(base_url=base, cookies=cookies(hostile), timeout=TIMEOUT) as bad,
            httpx.AsyncClient(base_url=base, cookies=cookies(honest), timeout=TIMEOUT) as good,
        ):
            streams = [bad.stream("GET", f"/api/runs/{run_id}/events") for _ in range(10)]
            opened = await asyncio.gather(*(stream.__aenter__() for stream in streams))
            refused = [response for response in opened if response.status_code == 429]
            for response in refused:
                await response.aread()
            load = asyncio.create_task(burst(base, hostile, BURST))
            saved = await good.post(
                "/api/editor/save",
                json={"source": "# honest\n", "seq": 1},
                headers={"X-CSRF-Token": honest.csrf},
            )
            statuses = await load
            for stream in streams:
                await stream.__aexit__(None, None, None)
            return {
                "streams": Counter(response.status_code for response in opened),
                "burst": statuses,
                "saved": saved.status_code,
                "refusal": refused[0].json() if refused else None,
            }

    with served(app) as base:
        seen = asyncio.run(scenario(base))
    assert seen["streams"] == Counter({200: 4, 429: 6}), "four live curves per participant"
    assert "live curves open" in seen["refusal"]["detail"]
    assert seen["burst"][429] > 0 and set(seen["burst"]) <= {200, 429}, "the burst is cut, not queued"
    assert seen["saved"] == 200, "the other participant's autosave goes through"
