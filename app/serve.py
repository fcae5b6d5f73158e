"""The embedded platform in one process tree: web app and deadline scheduler, plus a worker.

On first start it loads the bundled studies, creates a researcher account and two demo
participants, and keeps their credentials (owner-only) in the data folder so that every
later start prints the same ones.
"""

from __future__ import annotations

import contextlib
import ctypes
import json
import os
import secrets
import signal
import subprocess
import sys
from dataclasses import dataclass
from typing import Any

from sqlalchemy.orm import Session

from app.core.config import Settings
from app.core.db import make_engine, make_session_factory, upgrade
from app.core.security import write_private
from app.models import Role, StudyVersion
from app.participation.service import enrol, personal_link
from app.researchers.service import set_password
from app.studies.schemas import STUDIES_DIR
from app.studies.service import latest_version, load_study_path

DEMO_SLUG = "demo"
RESEARCHER = "researcher"
DEMO_PARTICIPANTS = 2
PR_SET_PDEATHSIG = 1
WORKER_NICENESS = 10


@dataclass(frozen=True)
class Welcome:
    """What the person who started the platform needs: where it is and how to get in."""

    url: str
    username: str
    password: str
    participant_links: list[str]
    participant_codes: list[str]


def proxy_options(settings: Settings) -> dict[str, Any]:
    """uvicorn's options for X-Forwarded-For: believed only from the configured proxies.

    uvicorn believes it from 127.0.0.1 by default, so anyone reaching a server on the same host
    (or through an unconfigured proxy) could pick their own address and escape every
    per-address limit by changing it.
    """
    proxies = [address.strip() for address in settings.trusted_proxies.split(",") if address.strip()]
    if not proxies:
        return {"proxy_headers": False}
    return {"proxy_headers": True, "forwarded_allow_ips": ",".join(proxies)}


def participant_link(settings: Settings, token: str) -> str:
    """A participant's personal link."""
    return personal_link(settings.base_url, token)


def prepare(settings: Settings) -> Welcome:
    """Migrate, load the bundled studies, and make sure the demo accounts exist."""
    upgrade(settings.effective_database_url)
    sessions = make_session_factory(make_engine(settings.effective_database_url))
    with sessions() as db, db.begin():
        for path in sorted(STUDIES_DIR.glob("*.toml")):
            load_study_path(db, path)
        password = researcher_password(db, settings)
        links, codes = demo_participants(db, settings)
    return Welcome(settings.base_url, RESEARCHER, password, links, codes)


def researcher_password(db: Session, settings: Settings) -> str:
    """The demo researcher's password: made once, kept in the data folder."""
    path = settings.data_dir / "researcher-password"
    if path.exists():
        return path.read_text().strip()
    password = secrets.token_urlsafe(12)
    set_password(db, RESEARCHER, password, Role.ADMINISTRATOR)
    write_private(path, password)
    return password


def demo_participants(db: Session, settings: Settings) -> tuple[list[str], list[str]]:
    """Links and codes of the demo study's two participants, enrolled on first start (the links
    follow the address the platform is served at now)."""
    path = settings.data_dir / "demo-participants.json"
    if not path.exists():
        version = latest_version(db, DEMO_SLUG)
        if version is None:
            raise RuntimeError(f"the demo study is missing from {STUDIES_DIR}")
        enrolled = enrol(db, version, DEMO_PARTICIPANTS)
        saved = {"tokens": [e.token for e in enrolled], "codes": [e.code for e in enrolled]}
        write_private(path, json.dumps(saved))
    saved = json.loads(path.read_text())
    return [participant_link(settings, token) for token in saved["tokens"]], saved["codes"]


def start_worker(concurrency: int) -> subprocess.Popen[bytes]:
    """A `sasslab worker` process beside the web app (same settings, same environment), in a
    process group of its own, which dies with this process even if it is killed.

    It runs at a lower CPU priority: on one host, a roomful of participants' runs would
    otherwise slow every page and autosave (dedicated worker hosts run at the usual one).
    """
    command = [
        "nice",
        "-n",
        str(WORKER_NICENESS),
        sys.executable,
        "-c",
        "from app.cli import main; main()",
        "worker",
        f"--concurrency={concurrency}",
        "--loglevel=warning",
    ]
    return subprocess.Popen(command, start_new_session=True, preexec_fn=die_with_parent)


def die_with_parent() -> None:
    """Ask Linux to send SIGTERM to this (child) process when its parent dies."""
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)


def stop_worker(worker: subprocess.Popen[bytes], timeout: float = 30) -> None:
    """Stop the worker and its pool processes: a warm shutdown, then a kill."""
    with contextlib.suppress(ProcessLookupError):
        os.killpg(worker.pid, signal.SIGTERM)
    try:
        worker.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(worker.pid, signal.SIGKILL)
        worker.wait()


def enrolled_version(db: Session, slug: str) -> StudyVersion:
    """The newest version of a study, or ValueError naming the loaded ones."""
    version = latest_version(db, slug)
    if version is None:
        raise ValueError(f"no study {slug!r} is loaded; load it with `sasslab study load FILE`")
    return version
