"""How many requests may use the database at once: never more than the pool has connections.

A request's dependencies run in one thread-pool hop and its endpoint in another; a session
that checked out a connection in the first holds it across the wait for the second. With
more requests in flight than connections, threads holding hops wait for connections that
requests waiting for hops hold, and everything stalls for the pool's timeout. So a request
takes a slot here, on the event loop and before any hop, and gives it back after its
commit: admitted requests never outnumber connections, and the rest wait their turn (in
order) holding neither a thread nor a connection. One connection stays outside the gate for
the deadline scheduler.
"""

from __future__ import annotations

import asyncio
import weakref
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import HTTPException
from sqlalchemy import Engine
from sqlalchemy.pool import QueuePool

BUSY = "The server is busy; try again in a moment (your code is kept in this browser)."


def pool_capacity(engine: Engine) -> int | None:
    """How many connections the engine's pool hands out at most; None when it does not cap them."""
    pool = engine.pool
    if isinstance(pool, QueuePool):
        overflow = max(0, pool._max_overflow)
        return pool.size() + overflow
    return None


def gate_capacity(engine: Engine, pool_size: int) -> int:
    """Slots for requests: the pool's connections but one (the scheduler's)."""
    capacity = pool_capacity(engine)
    return max(1, min(pool_size, capacity if capacity is not None else pool_size) - 1)


class DatabaseGate:
    """At most ``capacity`` holders at once, first come first served, per event loop."""

    def __init__(self, capacity: int, wait_seconds: float) -> None:
        self.capacity = capacity
        self.wait_seconds = wait_seconds
        self._semaphores: weakref.WeakKeyDictionary[asyncio.AbstractEventLoop, asyncio.Semaphore] = (
            weakref.WeakKeyDictionary()
        )

    def _semaphore(self) -> asyncio.Semaphore:
        loop = asyncio.get_running_loop()
        semaphore = self._semaphores.get(loop)
        if semaphore is None:
            semaphore = self._semaphores[loop] = asyncio.Semaphore(self.capacity)
        return semaphore

    @asynccontextmanager
    async def slot(self) -> AsyncIterator[None]:
        """Hold a slot while the block runs; 503 after waiting ``wait_seconds`` for one."""
        semaphore = self._semaphore()
        try:
            await asyncio.wait_for(semaphore.acquire(), self.wait_seconds)
        except TimeoutError:
            raise HTTPException(503, BUSY, headers={"Retry-After": "2"}) from None
        try:
            yield
        finally:
            semaphore.release()
