"""Rate limits: in this process, and in Redis shared by every process with the same secret key."""

from __future__ import annotations

import logging
import secrets
import socket
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
import redis
from fastapi import FastAPI
from sqlalchemy import Engine
from sqlalchemy.orm import Session

from app.core.db import make_session_factory
from app.core.limits import (
    KEY_PREFIX,
    Limiter,
    RateLimiter,
    RedisLimits,
    RedisRateLimiter,
    close_limits,
    namespace,
    new_limiter,
)
from tests.fixtures.cluster import Redis
from tests.fixtures.web import Bot, make_app, web_settings

MakeLimiter = Callable[[int, float], Limiter]


def namespace_of(key: str) -> str:
    """The Redis namespace of the platform whose secret key is ``key``."""
    return namespace(web_settings("/tmp", SASSLAB_SECRET_KEY=key))


def forget(client: redis.Redis, space: str) -> None:
    """Delete the keys of one namespace, and no one else's."""
    for name in client.scan_iter(match=f"{KEY_PREFIX}:{space}:*"):
        client.delete(name)


@pytest.fixture(scope="module")
def redis_url(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """A private redis-server for this module; each test keeps to its own namespace in it."""
    server = Redis(tmp_path_factory.mktemp("redis"))
    server.start()
    yield server.url
    server.stop()


@pytest.fixture
def client(redis_url: str) -> Iterator[redis.Redis]:
    """A client of the module's Redis."""
    connection = redis.Redis.from_url(redis_url)
    yield connection
    connection.close()


@pytest.fixture
def secret(client: redis.Redis) -> Iterator[str]:
    """A secret key of this test's own: its counts are nobody else's, and go afterwards."""
    key = secrets.token_urlsafe(16)
    yield key
    forget(client, namespace_of(key))


@pytest.fixture
def shared(secret: str, redis_url: str) -> Iterator[Callable[[str], RedisLimits]]:
    """Make a process's Redis for its limits, as a platform whose secret key is given would."""
    made: list[RedisLimits] = []

    def make(key: str = secret) -> RedisLimits:
        made.append(RedisLimits(redis_url, namespace_of(key)))
        return made[-1]

    yield make
    for limits in made:
        limits.close()


@pytest.fixture(params=["process", "redis"])
def make_limiter(request: pytest.FixtureRequest) -> MakeLimiter:
    """Make a limiter of either kind: both must behave alike."""
    if request.param == "process":
        return RateLimiter
    limits: RedisLimits = request.getfixturevalue("shared")()
    return lambda limit, window: RedisRateLimiter(limits, "test", limit, window)


def test_hit_counts_only_allowed_events_and_says_how_long_to_wait(make_limiter: MakeLimiter) -> None:
    limiter = make_limiter(2, 60.0)
    assert [limiter.hit("a"), limiter.hit("a")] == [None, None]
    waits = [limiter.hit("a"), limiter.hit("a")]
    assert all(wait is not None and 59 < wait <= 60 for wait in waits), waits
    assert limiter.hit("b") is None, "each key has its own count"


def test_blocked_counts_nothing(make_limiter: MakeLimiter) -> None:
    limiter = make_limiter(2, 60.0)
    assert [limiter.blocked("a") for _ in range(5)] == [None] * 5
    assert [limiter.hit("a"), limiter.hit("a")] == [None, None]
    wait = limiter.blocked("a")
    assert wait is not None and 59 < wait <= 60


def test_the_window_slides(make_limiter: MakeLimiter) -> None:
    limiter = make_limiter(2, 1.0)
    assert limiter.hit("a") is None
    time.sleep(0.4)
    assert limiter.hit("a") is None
    wait = limiter.hit("a")
    assert wait is not None and 0 < wait <= 0.601, "the first event leaves the window first"
    time.sleep(wait + 0.05)
    assert limiter.hit("a") is None
    wait = limiter.blocked("a")
    assert wait is not None and wait < 0.5, "the second event is still in the window"


def test_limiters_of_processes_sharing_a_secret_key_share_counts(
    shared: Callable[[str], RedisLimits], secret: str, client: redis.Redis
) -> None:
    first = RedisRateLimiter(shared(secret), "login", 3)
    second = RedisRateLimiter(shared(secret), "login", 3)
    other = RedisRateLimiter(shared(secrets.token_urlsafe(16)), "login", 3)
    try:
        assert [first.hit("10.0.0.1"), second.hit("10.0.0.1"), first.hit("10.0.0.1")] == [None] * 3
        assert second.hit("10.0.0.1") is not None and first.blocked("10.0.0.1") is not None
        assert other.hit("10.0.0.1") is None, "another platform's counts are its own"
        assert RedisRateLimiter(shared(secret), "join", 3).hit("10.0.0.1") is None, "so are another limit's"
    finally:
        forget(client, other.limits.namespace)


def test_counts_live_under_the_platforms_namespace_and_expire(
    shared: Callable[[str], RedisLimits], secret: str, client: redis.Redis
) -> None:
    limiter = RedisRateLimiter(shared(secret), "save", 120, window=1.0)
    limiter.hit("participant:7")
    name = f"sasslab:limits:{namespace_of(secret)}:save:120:participant:7"
    assert len(namespace_of(secret)) == 16
    assert client.zcard(name) == 1 and 0 < client.pttl(name) <= 1000
    limiter.blocked("participant:8")
    assert not client.exists(name.replace(":7", ":8")), "a check leaves nothing behind"


def test_with_redis_gone_limits_are_counted_in_the_process_with_one_warning(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    server = Redis(tmp_path)
    server.start()
    limits = RedisLimits(server.url, namespace_of("key"))
    limiter = RedisRateLimiter(limits, "save", 2)
    try:
        assert limiter.hit("p") is None
        server.stop()
        with caplog.at_level(logging.WARNING, logger="app.core.limits"):
            answers = [limiter.hit("p"), limiter.hit("p"), limiter.hit("p"), limiter.blocked("p")]
        assert answers[:2] == [None, None] and None not in answers[2:], "this process still limits"
        assert len(caplog.records) == 1 and "Redis failed" in caplog.records[0].getMessage()
        server.start()  # a restarted Redis, empty, is used again at once
        assert limiter.hit("q") is None
        assert limits.client.exists(limits.key("save", 2, "q"))
    finally:
        limits.close()
        server.stop()


def test_a_redis_that_does_not_answer_costs_one_short_timeout() -> None:
    with socket.socket() as silent:
        silent.bind(("127.0.0.1", 0))
        silent.listen(8)  # connections are accepted by the kernel, and nothing ever answers
        port = silent.getsockname()[1]
        limits = RedisLimits(f"redis://127.0.0.1:{port}/0", namespace_of("key"))
        started = time.monotonic()
        assert RedisRateLimiter(limits, "save", 2).hit("p") is None
        assert time.monotonic() - started < 1.5, "no retries: the request is not held up for long"
        limits.close()


def test_an_app_without_redis_counts_in_its_process(tmp_path: Path) -> None:
    app = FastAPI()
    app.state.settings = web_settings(str(tmp_path))
    assert isinstance(new_limiter(app.state, "login", 3), RateLimiter)


@pytest.mark.db
def test_two_apps_on_one_redis_and_secret_key_share_the_sign_in_limit(
    engine: Engine, db: Session, tmp_path: Path, secret: str, client: redis.Redis, redis_url: str
) -> None:
    def app(name: str, key: str) -> FastAPI:
        settings = web_settings(
            str(tmp_path / name), REDIS_URL=redis_url, SASSLAB_SECRET_KEY=key, JOINS_PER_MINUTE="3"
        )
        return make_app(settings, make_session_factory(engine))

    apps = [app("one", secret), app("two", secret), app("other", secrets.token_urlsafe(16))]
    bots = [Bot(each) for each in apps]
    try:

        def guess(bot: Bot) -> int:
            bot.open("/researcher/login")
            return bot.submit("/researcher/login", {"username": "x", "password": "y"}).status_code

        one, two, other = bots
        assert [guess(one), guess(two), guess(one)] == [400, 400, 400]
        assert [guess(two), guess(one)] == [429, 429], "the failures of both processes count"
        assert guess(other) == 400, "a platform with another key has its own count"
    finally:
        for each in apps:
            close_limits(each.state)
        forget(client, namespace(apps[2].state.settings))
