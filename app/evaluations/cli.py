"""``sasslab evaluate STUDY``: the dashboard's evaluate action on the command line."""

from __future__ import annotations

import json
import time
from pathlib import Path

import click
from rich.console import Console

from app.core.config import get_settings
from app.core.db import make_engine, make_session_factory, upgrade

console = Console(stderr=True)
POLL_SECONDS = 2.0


@click.command("evaluate")
@click.argument("slug")
@click.option("--repetitions", type=click.IntRange(1, 1000), help="Instead of the procedure's own count.")
@click.option("--wait", is_flag=True, help="Follow the progress until every repetition has finished.")
@click.option(
    "--json", "json_path", type=click.Path(dir_okay=False, writable=True), help="Write the report here."
)
def evaluate(slug: str, repetitions: int | None, wait: bool, json_path: str | None) -> None:
    """Evaluate every participant's agents and the baselines of study SLUG (what is missing only).

    The workers run the repetitions; with --wait the command follows them and exits when all
    have finished (status 1 if any evaluation failed). --json writes one record per agent:
    participant, condition, scores with standard errors, verdict, and its baseline.
    """
    from app.evaluations import service

    settings = get_settings()
    upgrade(settings.effective_database_url)
    sessions = make_session_factory(make_engine(settings.effective_database_url))
    with sessions() as db, db.begin():
        try:
            launch = service.evaluate_study(db, slug, "cli", repetitions)
        except LookupError as error:
            raise click.ClickException(str(error)) from None
    console.print(
        f"{slug}: {launch.created} evaluations made, {launch.resumed} resumed, {launch.kept} kept"
        + (f", {len(launch.skipped)} skipped" if launch.skipped else "")
    )
    for reason in launch.skipped:
        console.print(f"  skipped: {reason}")
    failed = False
    if wait:
        failed = follow(sessions, slug)
    if json_path:
        with sessions() as db:
            records = service.report(db, slug)
        Path(json_path).write_text(json.dumps(records, indent=2) + "\n")
        console.print(f"{len(records)} records written to {json_path}")
    if failed:
        raise SystemExit(1)


def follow(sessions: object, slug: str) -> bool:
    """Print the progress whenever it changes until nothing is queued or running; True if any
    evaluation failed."""
    from app.evaluations import service
    from app.runs.service import workers_alive

    with sessions() as db:  # type: ignore[operator]
        if not workers_alive(db, get_settings().worker_silent_after_seconds):
            console.print("no worker is running: start one (sasslab worker, or sasslab serve) to go on")
    last = ""
    while True:
        with sessions() as db:  # type: ignore[operator]
            found = service.progress(db, slug)
        line = (
            f"{found.totals['succeeded']} done, {found.totals['running']} running, "
            f"{found.totals['queued']} queued, {found.totals['failed']} failed"
            + (f"; about {found.seconds_left / 60:.1f} min left" if found.seconds_left else "")
        )
        if line != last:
            console.print(line)
            last = line
        if not found.active and all(row.evaluation.status != "running" for row in found.rows):
            return any(row.evaluation.status == "failed" for row in found.rows)
        time.sleep(POLL_SECONDS)
