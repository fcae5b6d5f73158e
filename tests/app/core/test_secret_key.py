"""The secret key generated in the data folder: one key, whichever process creates it."""

from __future__ import annotations

import multiprocessing
import stat
from multiprocessing.queues import Queue
from multiprocessing.synchronize import Barrier
from pathlib import Path

from app.core.security import create_private, secret_key
from tests.fixtures.web import web_settings

PROCESSES = 8
ROUNDS = 10


def read_key(folder: str, start: Barrier, keys: Queue[str]) -> None:
    """One web process starting: its secret key, once all the others are ready to read theirs."""
    settings = web_settings(folder, SASSLAB_SECRET_KEY=None)
    start.wait()
    keys.put(secret_key(settings))


def test_processes_starting_at_once_on_an_empty_folder_all_read_one_key(tmp_path: Path) -> None:
    context = multiprocessing.get_context("fork")  # forked at once, so they all race for the file
    for round_ in range(ROUNDS):
        folder = tmp_path / str(round_)
        start, keys = context.Barrier(PROCESSES), context.Queue()
        processes = [
            context.Process(target=read_key, args=(str(folder), start, keys)) for _ in range(PROCESSES)
        ]
        for process in processes:
            process.start()
        read = [keys.get(timeout=30) for _ in processes]
        for process in processes:
            process.join(timeout=30)
            assert process.exitcode == 0
        assert len(set(read)) == 1 and read[0] == (folder / "secret_key").read_text()
        assert [path.name for path in folder.iterdir()] == ["secret_key"], "no temporary file is left"
        assert stat.S_IMODE((folder / "secret_key").stat().st_mode) == 0o600


def test_a_key_already_there_is_kept(tmp_path: Path) -> None:
    create_private(tmp_path / "secret_key", "first")
    create_private(tmp_path / "secret_key", "second")
    assert secret_key(web_settings(str(tmp_path), SASSLAB_SECRET_KEY=None)) == "first"
    assert [path.name for path in tmp_path.iterdir()] == ["secret_key"]
