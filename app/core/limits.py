"""Sliding-window rate limits: in Redis, shared by all the platform's processes, or in this one."""

from __future__ import annotations

import hashlib
import logging
import math
import secrets
import threading
import time
from collections import deque
from typing import Protocol

import redis
from fastapi import Request
from redis.backoff import NoBackoff
from redis.retry import Retry
from starlette.datastructures import State

from app.core.config import Settings
from app.core.security import secret_key

log = logging.getLogger(__name__)
WINDOW = 60.0
REDIS_TIMEOUT = 0.5
"""Seconds: a Redis slower than this is taken as gone, so a request waits no longer for its limit."""
WARN_EVERY = 60.0
"""Seconds between warnings that Redis is gone: while it is, every limited request fails over."""
KEY_PREFIX = "sasslab:limits"

SLIDING_WINDOW = """
-- KEYS[1]: a sorted set of the key's events, scored by their time in microseconds.
-- ARGV: the limit, the window in microseconds, 1 to record an allowed event (0 to check only),
-- and a member naming this event uniquely.
-- Redis's own clock, so that processes on hosts whose clocks disagree count one window.
local time = redis.call('TIME')
local now = tonumber(time[1]) * 1000000 + tonumber(time[2])
local window = tonumber(ARGV[2])
redis.call('ZREMRANGEBYSCORE', KEYS[1], '-inf', now - window)
if redis.call('ZCARD', KEYS[1]) >= tonumber(ARGV[1]) then
    local oldest = redis.call('ZRANGE', KEYS[1], 0, 0, 'WITHSCORES')
    return math.max(1, tonumber(oldest[2]) + window - now)
end
if ARGV[3] == '1' then
    redis.call('ZADD', KEYS[1], now, ARGV[4])
    -- Every event it holds is older than its newest: the whole set is stale a window after it.
    redis.call('PEXPIRE', KEYS[1], math.ceil(window / 1000))
end
return false
"""


class Limiter(Protocol):
    """What the routes use of a limiter."""

    def hit(self, key: str) -> float | None:
        """Count one event; None if allowed, else the seconds until one would be."""

    def blocked(self, key: str) -> float | None:
        """None if an event would be allowed, else the seconds until one would be; counts nothing."""


class RateLimiter:
    """At most ``limit`` events per key in any ``window`` seconds, within this process."""

    def __init__(self, limit: int, window: float = WINDOW) -> None:
        self.limit = limit
        self.window = window
        self._events: dict[str, deque[float]] = {}
        self._lock = threading.Lock()

    def hit(self, key: str) -> float | None:
        """Count one event; None if allowed, else the seconds until one would be."""
        return self.count(key, record=True)

    def blocked(self, key: str) -> float | None:
        """Without counting anything: None if an event would be allowed, else the seconds until one
        would be (for limits that count failures only, recorded with ``hit`` once one fails)."""
        return self.count(key, record=False)

    def count(self, key: str, record: bool) -> float | None:
        """``hit`` when ``record``, else ``blocked``."""
        now = time.monotonic()
        with self._lock:
            events = self._events.setdefault(key, deque())
            while events and events[0] <= now - self.window:
                events.popleft()
            if len(events) >= self.limit:
                return events[0] + self.window - now
            if record:
                events.append(now)
            elif not events:
                del self._events[key]
            return None


class RedisLimits:
    """One app's Redis for its limits: a client (a connection pool) and the app's namespace."""

    def __init__(self, url: str, namespace: str) -> None:
        # No retries: a retried call would keep the request waiting for Redis several times over.
        self.client = redis.Redis.from_url(
            url,
            socket_timeout=REDIS_TIMEOUT,
            socket_connect_timeout=REDIS_TIMEOUT,
            retry=Retry(NoBackoff(), 0),
        )
        self.namespace = namespace
        self._script = self.client.register_script(SLIDING_WINDOW)
        self._warned_at = -math.inf
        self._lock = threading.Lock()

    def key(self, name: str, limit: int, key: str) -> str:
        """The Redis key of one limit's events for ``key``."""
        return f"{KEY_PREFIX}:{self.namespace}:{name}:{limit}:{key}"

    def count(self, name: str, limit: int, window: float, key: str, record: bool) -> float | None:
        """One atomic check (and, if ``record`` and allowed, count); raises redis.RedisError."""
        micros = round(window * 1_000_000)
        args: list[int | str] = [limit, micros, int(record), secrets.token_hex(8)]
        wait = self._script(keys=[self.key(name, limit, key)], args=args)
        return None if wait is None else int(wait) / 1_000_000

    def warn(self, error: redis.RedisError) -> None:
        """Say that Redis failed, at most once every WARN_EVERY seconds."""
        with self._lock:
            now = time.monotonic()
            if now - self._warned_at < WARN_EVERY:
                return
            self._warned_at = now
        log.warning(
            "Redis failed for the rate limits (%s); each process counts its own until it answers",
            error,
        )

    def close(self) -> None:
        """Close the client's connections."""
        self.client.close()


class RedisRateLimiter:
    """RateLimiter's counts kept in Redis for all the platform's processes (here while Redis fails)."""

    def __init__(self, limits: RedisLimits, name: str, limit: int, window: float = WINDOW) -> None:
        self.limits = limits
        self.name = name
        self.limit = limit
        self.window = window
        self.fallback = RateLimiter(limit, window)

    def hit(self, key: str) -> float | None:
        """Count one event; None if allowed, else the seconds until one would be."""
        return self.count(key, record=True)

    def blocked(self, key: str) -> float | None:
        """None if an event would be allowed, else the seconds until one would be; counts nothing."""
        return self.count(key, record=False)

    def count(self, key: str, record: bool) -> float | None:
        """``hit`` when ``record``, else ``blocked``: in Redis, or here while Redis fails."""
        try:
            return self.limits.count(self.name, self.limit, self.window, key, record)
        except redis.RedisError as error:
            self.limits.warn(error)
            return self.fallback.count(key, record)


def namespace(settings: Settings) -> str:
    """The platform's name in Redis: processes sharing a secret key are one platform."""
    return hashlib.sha256(secret_key(settings).encode()).hexdigest()[:16]


_CREATING = threading.Lock()
"""Routes run in a thread pool: two first requests must not each make the app's limiter."""


def limiter(request: Request, name: str, limit: int) -> Limiter:
    """The app's limiter ``name`` (one per app; apps share counts only through Redis and a secret key)."""
    state = request.app.state
    limiters: dict[tuple[str, int], Limiter] = state.limiters
    with _CREATING:
        found = limiters.get((name, limit))
        if found is None:
            found = limiters[(name, limit)] = new_limiter(state, name, limit)
    return found


def new_limiter(state: State, name: str, limit: int) -> Limiter:
    """A limiter for an app whose state is ``state``."""
    settings: Settings = state.settings
    if not settings.redis_url:
        return RateLimiter(limit)
    return RedisRateLimiter(redis_limits(state, settings.redis_url), name, limit)


def redis_limits(state: State, url: str) -> RedisLimits:
    """The app's Redis for its limits, made on first use (callers hold _CREATING)."""
    limits: RedisLimits | None = getattr(state, "redis_limits", None)
    if limits is None:
        limits = state.redis_limits = RedisLimits(url, namespace(state.settings))
    return limits


def close_limits(state: State) -> None:
    """Close the app's Redis connections for its limits, if it made any."""
    limits: RedisLimits | None = getattr(state, "redis_limits", None)
    if limits is not None:
        limits.close()
