"""Request bodies are capped for every route before anything parses them; uploads are refused."""

from __future__ import annotations

import socket
from collections.abc import Iterator
from urllib.parse import urlsplit

import pytest
from fastapi import FastAPI
from sqlalchemy.orm import Session

from tests.app.hardening.conftest import in_editor, served
from tests.fixtures.web import Bot

pytestmark = pytest.mark.db
MIB = 1 << 20


def chunks(total: int, size: int = 64 * 1024) -> Iterator[bytes]:
    """A form body of ``total`` bytes, streamed (no Content-Length: chunked)."""
    yield b"code="
    for _ in range(total // size):
        yield b"A" * size


def test_an_unauthenticated_gibibyte_announced_by_its_length_is_refused_before_it_is_sent(
    app: FastAPI,
) -> None:
    with served(app) as base:
        address = urlsplit(base)
        with socket.create_connection((address.hostname, address.port), timeout=10) as connection:
            connection.sendall(
                b"POST /join HTTP/1.1\r\nHost: lab\r\nContent-Type: application/x-www-form-urlencoded\r\n"
                b"Content-Length: 1073741824\r\n\r\n"
            )
            head = connection.recv(4096).decode("latin-1")
    assert head.startswith("HTTP/1.1 413"), head.splitlines()[:1]


def test_a_streamed_form_body_past_the_cap_is_cut_off_with_a_413(app: FastAPI) -> None:
    answer = Bot(app).client.post(
        "/join", content=chunks(2 * MIB), headers={"Content-Type": "application/x-www-form-urlencoded"}
    )
    assert answer.status_code == 413 and "limit" in answer.text


def test_uploads_are_refused_before_they_are_parsed(app: FastAPI) -> None:
    answer = Bot(app).client.post("/join", files={"code": ("big.bin", b"\0" * (2 * MIB))})
    assert answer.status_code == 415 and "no file uploads" in answer.text


def test_editor_calls_take_the_code_cap_and_forms_the_form_cap(app: FastAPI, db: Session) -> None:
    bot, _ = in_editor(app, db)
    fits = "x = 1\n" * 10_000  # 60 kB: under the code's 64 KiB, over nothing
    assert bot.api("POST", "/api/editor/save", {"source": fits, "seq": 1}).status_code == 200
    big_form = bot.client.post("/s/editor", data={"csrf_token": bot.csrf, "x": "y" * (70 * 1024)})
    assert big_form.status_code == 413
