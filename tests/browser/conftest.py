"""The browser tests' platform (a worker, and the web app served by uvicorn) and Debian's
Chromium driven by Playwright (no browser is downloaded)."""

from __future__ import annotations

import shutil
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest
import uvicorn

from tests.fixtures.cluster import Cluster, cluster, free_port, wait_until
from tests.fixtures.web import make_app, web_settings

playwright_api = pytest.importorskip("playwright.sync_api")

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-sync",
    "--disable-component-update",
    "--no-first-run",
    "--disable-quic",
]


class Server:
    """The web app served by uvicorn in a thread of the test."""

    def __init__(self, app: object) -> None:
        self.port = free_port()
        self.server = uvicorn.Server(
            uvicorn.Config(
                app,
                host="127.0.0.1",
                port=self.port,  # type: ignore[arg-type]
                log_level="warning",
            )
        )
        self.thread = threading.Thread(target=self.server.run, daemon=True)

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def __enter__(self) -> Server:
        self.thread.start()
        wait_until(lambda: self.server.started, 30, "uvicorn did not start")
        return self

    def __exit__(self, *_: object) -> None:
        self.server.should_exit = True
        self.thread.join(timeout=10)


@pytest.fixture
def platform(
    tmp_path: Path, database_url: str, monkeypatch: pytest.MonkeyPatch
) -> Iterator[tuple[Cluster, Server]]:
    """A worker, and the web app on the same database."""
    if not Path(CHROMIUM).exists():
        pytest.skip("Debian's chromium is not installed (apt-get install chromium)")
    with cluster(tmp_path, database_url, None, monkeypatch) as group:
        group.start_worker(concurrency=1)
        with Server(make_app(web_settings(str(tmp_path / "web")), group.sessions)) as server:
            yield group, server


@pytest.fixture
def browser() -> Iterator[object]:
    """Headless Debian Chromium."""
    with playwright_api.sync_playwright() as driver:
        chromium = driver.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)
        yield chromium
        chromium.close()
