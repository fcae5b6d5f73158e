"""The platform's commands: serve, study files, participants, researcher accounts, session clocks,
a study's evaluations and its data export."""

from __future__ import annotations

import functools
import json

import click
from rich.console import Console
from rich.table import Table
from sqlalchemy.orm import Session, sessionmaker

from app.core.config import get_settings
from app.core.db import make_engine, make_session_factory, upgrade
from app.core.errors import Conflict
from app.evaluations.cli import evaluate
from app.exports.cli import export
from app.health.cli import health
from app.models import Role
from app.serve import Welcome
from app.studies.schemas import StudyFileError, load_study_file

console = Console(stderr=True)


def database() -> sessionmaker[Session]:
    """A migrated database's session factory, from the settings."""
    settings = get_settings()
    upgrade(settings.effective_database_url)
    return make_session_factory(make_engine(settings.effective_database_url))


@click.command()
@click.option("--host", default="127.0.0.1", show_default=True)
@click.option("--port", default=8000, show_default=True, type=int)
@click.option("--no-worker", is_flag=True, help="Do not start a worker (one runs elsewhere).")
@click.option("--concurrency", default=2, show_default=True, help="Runs the worker executes at once.")
def serve(host: str, port: int, no_worker: bool, concurrency: int) -> None:
    """Start the platform: web app, deadline scheduler and a worker, with the demo study."""
    import uvicorn

    from app.main import create_app
    from app.serve import prepare, proxy_options, start_worker, stop_worker

    settings = get_settings()
    if settings.base_url == "http://127.0.0.1:8000" and (host, port) != ("127.0.0.1", 8000):
        settings = settings.model_copy(update={"base_url": f"http://{host}:{port}"})
    welcome = prepare(settings)
    worker = None if no_worker else start_worker(concurrency)
    print_welcome(welcome)
    try:
        uvicorn.run(
            create_app(settings), host=host, port=port, log_level="warning", **proxy_options(settings)
        )
    finally:
        if worker is not None:
            stop_worker(worker)


@click.command()
@click.option("--host", default="127.0.0.1", show_default=True)
@click.option("--port", default=8000, show_default=True, type=int)
@click.option("--workers", default=2, show_default=True, type=click.IntRange(1, 64), help="Web processes.")
@click.option("--log-level", default="info", show_default=True)
def web(host: str, port: int, workers: int, log_level: str) -> None:
    """Serve the web app alone, in WORKERS processes (production: migrations, studies and workers
    are run separately; the deadline scheduler runs in whichever process holds its lease)."""
    import uvicorn

    from app.serve import proxy_options

    uvicorn.run(
        "app.main:create_app",
        factory=True,
        host=host,
        port=port,
        workers=workers,
        log_level=log_level,
        **proxy_options(get_settings()),
    )


def print_welcome(welcome: Welcome) -> None:
    """The address, the researcher's login and the demo participants' links."""
    say = functools.partial(console.print, soft_wrap=True)  # links and passwords stay whole
    say(f"\n[bold]sasslab is running at {welcome.url}[/bold]")
    say(
        f"Researchers: {welcome.url}/researcher/login  "
        f"user [bold]{welcome.username}[/bold]  password [bold]{welcome.password}[/bold]"
    )
    say("Demo participants (open each in its own browser or private window):")
    for link, code in zip(welcome.participant_links, welcome.participant_codes, strict=True):
        say(f"  {link}   code {code}")
    say("Press Ctrl+C to stop.\n")


@click.group()
def study() -> None:
    """Study files: check and load them."""


@study.command("check")
@click.argument("path", type=click.Path(exists=True, dir_okay=False))
def study_check(path: str) -> None:
    """Validate a study file and say exactly what is wrong."""
    try:
        parsed = load_study_file(path)
    except StudyFileError as error:
        raise click.ClickException(str(error)) from None
    console.print(f"{path}: a valid study '{parsed.slug}' with {parsed.session_count()} sessions")


@study.command("load")
@click.argument("path", type=click.Path(exists=True, dir_okay=False))
def study_load(path: str) -> None:
    """Validate a study file and store it as a new version (unchanged files make none)."""
    from app.studies.service import load_study_path

    sessions = database()
    try:
        with sessions() as db, db.begin():
            version = load_study_path(db, path)
            slug, number = version.study.slug, version.number
    except StudyFileError as error:
        raise click.ClickException(str(error)) from None
    console.print(f"study '{slug}' is at version {number}")


@click.group()
def participants() -> None:
    """Enrol participants."""


@participants.command("add")
@click.argument("slug")
@click.option("--count", default=1, show_default=True, type=click.IntRange(1, 10_000))
@click.option("--json", "as_json", is_flag=True, help="Print JSON (codes, links, groups, orders).")
def participants_add(slug: str, count: int, as_json: bool) -> None:
    """Enrol COUNT participants in the newest version of the study; print their codes and links."""
    from app.participation.service import enrol
    from app.serve import enrolled_version, participant_link

    settings = get_settings()
    with database()() as db, db.begin():
        try:
            version = enrolled_version(db, slug)
        except ValueError as error:
            raise click.ClickException(str(error)) from None
        rows = [
            {
                "pseudonym": e.participant.pseudonym,
                "code": e.code,
                "link": participant_link(settings, e.token),
                "group": e.participant.group_key,
                "order": e.participant.condition_order,
            }
            for e in enrol(db, version, count)
        ]
    if as_json:
        click.echo(json.dumps(rows, indent=2))
        return
    table = Table("pseudonym", "code", "link", "group", "order")
    for row in rows:
        cells = (str(row[key]) for key in ("pseudonym", "code", "link", "group"))
        table.add_row(*cells, " → ".join(row["order"]))
    Console().print(table)


@click.group()
def researcher() -> None:
    """Researcher accounts."""


@researcher.command("add")
@click.argument("username")
@click.option(
    "--role", type=click.Choice([r.value for r in Role]), default=Role.RESEARCHER.value, show_default=True
)
@click.password_option()
def researcher_add(username: str, role: str, password: str) -> None:
    """Create a researcher account."""
    from app.researchers.service import create_researcher

    with database()() as db, db.begin():
        try:
            create_researcher(db, username, password, Role(role))
        except ValueError as error:
            raise click.ClickException(str(error)) from None
    console.print(f"researcher '{username}' ({role}) created")


@click.group("session")
def session_clock() -> None:
    """A participant's session clock: pause, resume, extend (each with a reason, audited)."""


def change_clock(who: str, change: str, reason: str, minutes: float = 0) -> None:
    """Apply one clock change to the participant's current session."""
    from app.editor import service as editor
    from app.participation.service import by_code, by_pseudonym, session_of
    from app.sessions.service import change_session

    with database()() as db, db.begin():
        participant = by_pseudonym(db, who) or by_code(db, who)
        session = None if participant is None else session_of(db, participant)
        if participant is None or session is None:
            raise click.ClickException(f"no participant {who!r} (a pseudonym such as P0007, or a code)")
        try:
            change_session(db, participant, session, change, "cli", reason, minutes)
        except (ValueError, Conflict) as error:
            raise click.ClickException(str(error)) from None
        left = editor.remaining_seconds(session)
    console.print(f"{who}: {change} done; {'no limit' if left is None else f'{left / 60:.1f} min left'}")


@session_clock.command("pause")
@click.argument("participant")
@click.option("--reason", required=True)
def session_pause(participant: str, reason: str) -> None:
    """Stop the clock of the current session of PARTICIPANT (pseudonym or code)."""
    change_clock(participant, "pause", reason)


@session_clock.command("resume")
@click.argument("participant")
@click.option("--reason", required=True)
def session_resume(participant: str, reason: str) -> None:
    """Restart PARTICIPANT's paused clock (the deadline moves on by the pause)."""
    change_clock(participant, "resume", reason)


@session_clock.command("extend")
@click.argument("participant")
@click.option("--minutes", required=True, type=float)
@click.option("--reason", required=True)
def session_extend(participant: str, minutes: float, reason: str) -> None:
    """Give PARTICIPANT's current session more time."""
    change_clock(participant, "extend", reason, minutes)


COMMANDS = (serve, web, health, study, participants, researcher, session_clock, evaluate, export)
