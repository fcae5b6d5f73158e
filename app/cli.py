"""The ``sasslab`` command line: train agents, benchmark the engine, make baseline reports."""

from __future__ import annotations

import json
import sys
import tomllib
from pathlib import Path
from typing import Any

import click
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from app.rl.agents.config import CONDITIONS
from app.rl.domains.registry import DomainSpec, get_domain
from app.rl.runs import RunRequest, stream
from app.rl.training import get_procedure

ASSETS = Path(__file__).resolve().parent.parent / "study_assets"
console = Console(stderr=True)


@click.group()
def main() -> None:
    """sasslab: human knowledge in tabular reinforcement learning, studied."""


def parse_options(options: tuple[str, ...]) -> dict[str, bool]:
    """``NAME=true|false`` pairs as a dict (the request checks the names)."""
    parsed: dict[str, bool] = {}
    for item in options:
        name, _, value = item.partition("=")
        if value.lower() not in ("true", "false"):
            raise click.UsageError(f"--option {item!r}: expected NAME=true|false")
        parsed[name] = value.lower() == "true"
    return parsed


@main.command()
@click.argument("domain")
@click.argument("condition", type=click.Choice(CONDITIONS, case_sensitive=False))
@click.option(
    "--agent",
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    help="The participant's Python file.",
)
@click.option("--procedure", default="test", show_default=True, help="test, evaluate or evaluate-exp3.")
@click.option("--protocol", "legacy_procedure", hidden=True, help="Deprecated: the old name of --procedure.")
@click.option("--seed", default=0, show_default=True, type=int)
@click.option("--repetitions", type=int, help="Override the procedure's repetitions.")
@click.option("--tile-coding", is_flag=True, help="QA with tiles(state) (Pursuit).")
@click.option("--lam", type=float, help="Watkins Q(lambda) with this lambda (0: one-step).")
@click.option(
    "--option",
    "options",
    multiple=True,
    metavar="NAME=true|false",
    help="A study option, e.g. bootstrap_after_goal=true (repeatable).",
)
@click.option(
    "--json",
    "json_path",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Write the result as JSON here ('-' for stdout).",
)
@click.option(
    "--no-sandbox", is_flag=True, help="Run in this process, for trusted code (default: in the sandbox)."
)
def train(
    domain: str,
    condition: str,
    agent: Path | None,
    procedure: str,
    legacy_procedure: str | None,
    seed: int,
    repetitions: int | None,
    tile_coding: bool,
    lam: float | None,
    options: tuple[str, ...],
    json_path: Path | None,
    no_sandbox: bool,
) -> None:
    """Train and test an agent by a domain's procedure, with a progress bar and a summary."""
    if legacy_procedure is not None:
        click.echo("--protocol is deprecated and will be removed: use --procedure.", err=True)
        procedure = legacy_procedure
    request = RunRequest(
        domain=domain,
        condition=condition.upper(),
        source=agent.read_text() if agent else None,
        procedure=procedure,
        seed=seed,
        repetitions=repetitions,
        tile_coding=tile_coding,
        lam=lam,
        options=parse_options(options),
    )
    try:
        request.check()
    except ValueError as error:
        raise click.UsageError(str(error)) from None
    if no_sandbox:
        result = run_with_progress(request, str(agent) if agent else "agent.py")
    else:
        result = run_jailed_with_progress(request)
    result.pop("type")
    write_json(json_path, result)
    if result["error"]:
        failure = result["error"]
        where = f" (line {failure['line']})" if failure["line"] else ""
        console.print(f"[red]Error in your code[/red]: {failure['message']}{where}")
        sys.exit(1)
    print_summary(get_domain(domain), result)


def run_with_progress(request: RunRequest, filename: str) -> dict[str, Any]:
    """Run the request in this process with a bar that advances batch by batch; the result record."""
    domain = get_domain(request.domain)
    progress, task = progress_bar(request, "")
    with progress:
        for record in stream(request, filename):
            if record["type"] == "result":
                return record
            progress.update(task, advance=1, score=f"{domain.score_name} {record['score']:.3f}")
    raise RuntimeError("the run ended without a result")


def progress_bar(request: RunRequest, where: str) -> tuple[Progress, Any]:
    """A progress bar for the request's batches, and its task."""
    domain = get_domain(request.domain)
    procedure = get_procedure(domain, request.procedure)
    total = procedure.points * (request.repetitions or procedure.repetitions)
    columns = (
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[score]}"),
        TimeElapsedColumn(),
    )
    progress = Progress(*columns, console=console)
    return progress, progress.add_task(f"{domain.id} {request.condition}{where}", total=total, score="")


def run_jailed_with_progress(request: RunRequest) -> dict[str, Any]:
    """Run the request in the sandbox (as workers do), with a progress bar; the result record."""
    # The command line composes the engine and the sandbox; the web side never imports worker.
    from app.rl.limits import limits_for
    from worker.sandbox.jail import SandboxUnavailable, find_jail
    from worker.sandbox.supervisor import run_sandboxed

    try:
        jail = find_jail()
    except SandboxUnavailable as error:
        raise click.ClickException(f"{error} (or pass --no-sandbox for trusted code)") from None
    domain = get_domain(request.domain)
    limits = limits_for(
        domain.id,
        request.procedure,
        request.repetitions or get_procedure(domain, request.procedure).repetitions,
    )
    warm_if_cold()
    progress, task = progress_bar(request, " (sandboxed)")

    def advance(record: dict[str, Any]) -> None:
        progress.update(task, advance=1, score=f"{domain.score_name} {record['score']:.3f}")

    with progress:
        outcome = run_sandboxed(jail, request.as_dict(), limits, on_batch=advance)
    if outcome.output:
        console.print("[dim]your code printed:[/dim]")
        print_verbatim(outcome.output)
    if outcome.detail:
        print_verbatim(outcome.detail)
    return outcome.result or failed_result(request, domain, outcome.error)


def warm_if_cold() -> None:
    """Fill the compile cache first if this engine version has none: the jail only reads it."""
    from app.rl.warmup import is_warm, warm_all

    if is_warm():
        return
    console.print("compiling the engine into its cache (once per install or engine change, about 2 minutes)")
    console.print(f"engine compiled and cached in {warm_all():.1f} s")


def print_verbatim(text: str) -> None:
    """Text from the run as it is, on stderr.

    Not through rich: its markup would read the participant's brackets, and wrapping one
    line of 256 KB without spaces takes it hours.
    """
    click.echo(text.rstrip(), err=True)


def failed_result(request: RunRequest, domain: DomainSpec, error: dict[str, Any] | None) -> dict[str, Any]:
    """The result record of a run the sandbox stopped."""
    return {
        "type": "result",
        "domain": domain.id,
        "condition": request.condition.upper(),
        "procedure": request.procedure,
        "seed": request.seed,
        "batches": [],
        "average": None,
        "asymptotic": None,
        "lower_is_better": domain.lower_is_better,
        "error": error,
    }


def print_summary(domain: DomainSpec, result: dict[str, Any]) -> None:
    """The curve and the scores as a table."""
    table = Table(
        title=f"{result['domain']} {result['condition']} ({result['procedure']}, seed {result['seed']})"
    )
    table.add_column("games", justify="right")
    table.add_column(domain.score_name, justify="right")
    table.add_column("± s.e.", justify="right")
    for batch in result["batches"]:
        table.add_row(str(batch["games"]), f"{batch['score']:.4f}", f"{batch['stderr']:.4f}")
    console.print(table)
    better = "lower is better" if domain.lower_is_better else "higher is better"
    console.print(f"average {result['average']:.4f}  asymptotic {result['asymptotic']:.4f}  ({better})")
    console.print(
        f"{result['env_steps']:,} environment steps, {result['q_updates']:,} weight "
        f"updates, {result['hook_calls']:,} hook calls, {result['seconds']:.2f} s"
    )


def write_json(path: Path | None, payload: dict[str, Any]) -> None:
    """Write the payload where ``--json`` says."""
    if path is None:
        return
    text = json.dumps(payload, indent=2)
    if str(path) == "-":
        click.echo(text)
    else:
        path.write_text(text + "\n")


@main.command()
@click.option("--seed", default=0, show_default=True, type=int)
@click.option("--repetitions", default=5, show_default=True, type=int)
@click.option(
    "--out", type=click.Path(file_okay=False, path_type=Path), default=ASSETS / "baselines", show_default=True
)
@click.option("--domain", "domains", multiple=True, help="Only this domain's files (repeatable).")
def baselines(seed: int, repetitions: int, out: Path, domains: tuple[str, ...]) -> None:
    """Run the Q baseline of each domain's participant test, and of every bundled study
    group's options, and store its curve."""
    try:
        only = {get_domain(name).id for name in domains}
    except KeyError as error:
        raise click.BadParameter(error.args[0], param_hint="--domain") from None
    out.mkdir(parents=True, exist_ok=True)
    for filename, (domain_id, procedure, options) in baseline_variants().items():
        if only and domain_id not in only:
            continue
        request = RunRequest(
            domain_id, "Q", procedure=procedure, seed=seed, repetitions=repetitions, options=options
        )
        payload = run_with_progress(request, "agent.py")
        for key in ("type", "curves"):
            payload.pop(key)
        target = out / filename
        target.write_text(json.dumps(payload, indent=2) + "\n")
        console.print(f"{target}: average {payload['average']:.4f}, asymptotic {payload['asymptotic']:.4f}")


def baseline_variants() -> dict[str, tuple[str, str, dict[str, bool]]]:
    """Each baseline file's (domain, procedure, options): every domain's defaults, then each
    bundled study group's options (the editor picks a group's file by the same name)."""
    from app.editor.service import baseline_name

    Variant = tuple[str, str, dict[str, bool]]
    wanted: list[Variant] = [(get_domain(name).id, "test", {}) for name in ("soccer", "pursuit", "mario")]
    for path in sorted((ASSETS / "studies").glob("*.toml")):
        study = tomllib.loads(path.read_text())
        test = study.get("procedures", {}).get("test", "test")
        wanted += [
            (group["domain"], test, dict(group.get("options", {}))) for group in study.get("groups", [])
        ]
    variants: dict[str, Variant] = {}
    for variant in wanted:  # the first of those that share a file: the defaults' own
        variants.setdefault(baseline_name(*variant), variant)
    return variants


@main.command()
def warm() -> None:
    """Compile the engine into numba's on-disk cache, so no participant waits for it."""
    from app.rl.warmup import warm_all

    seconds = warm_all()
    console.print(f"engine compiled and cached in {seconds:.1f} s")


@main.command()
@click.option("--quick", is_flag=True, help="Smaller runs (a smoke test, not the figures).")
@click.option("--evaluation", is_flag=True, help="Also time one Pursuit evaluation repetition.")
@click.option(
    "--sandbox",
    is_flag=True,
    help="Instead: the sandbox's overhead on the participant tests (in process vs jailed).",
)
@click.option("--rounds", default=5, show_default=True, help="Rounds of the sandbox benchmark.")
@click.option(
    "--latency", is_flag=True, help="Instead: the delay from a batch's emission to its committed row."
)
@click.option(
    "--load",
    is_flag=True,
    help="Instead: autosave latency with many participants in the editor of a running platform.",
)
@click.option(
    "--participants",
    default=30,
    show_default=True,
    type=click.IntRange(1, 500),
    help="With --load: simulated participants.",
)
@click.option(
    "--seconds",
    default=60,
    show_default=True,
    type=click.IntRange(1, 540),
    help="With --load: how long they work in the editor (the demo's sessions last 10 min).",
)
@click.option("--database-url", help="With --latency or --load: the database (default: a fresh SQLite file).")
@click.option(
    "--hostile",
    is_flag=True,
    help="With --load: one participant is a hostile client; measured without it, then with it.",
)
@click.option(
    "--split", is_flag=True, help="With --load: the web app and the worker on separate cores (taskset)."
)
@click.option(
    "--evaluation-scale",
    is_flag=True,
    help="Instead: a study's evaluation on 1 and 2 worker processes, and Experiment 2's projection.",
)
@click.option(
    "--repetitions",
    default=4,
    show_default=True,
    type=click.IntRange(1, 50),
    help="With --evaluation-scale: repetitions per agent.",
)
@click.option(
    "--references",
    is_flag=True,
    help="Instead: every reference agent's participant test (the wait a participant sees).",
)
@click.option(
    "--against", metavar="REV", help="With --references: also time git revision REV, in the same run."
)
@click.option(
    "--python-hooks", is_flag=True, help="With --references: also with the functions kept in Python."
)
@click.option("--json", "json_path", type=click.Path(dir_okay=False, path_type=Path))
def bench(
    quick: bool,
    evaluation: bool,
    sandbox: bool,
    rounds: int,
    latency: bool,
    load: bool,
    participants: int,
    seconds: int,
    database_url: str | None,
    hostile: bool,
    split: bool,
    evaluation_scale: bool,
    repetitions: int,
    references: bool,
    against: str | None,
    python_hooks: bool,
    json_path: Path | None,
) -> None:
    """Benchmark the engine against the pure-Python reference (or the sandbox), in one run."""
    if references:
        from benchmarks.references import run_reference_benchmarks

        write_json(json_path, run_reference_benchmarks(against, python_hooks, log=console.print))
        return
    if evaluation_scale:
        from benchmarks.evaluation_scale import run_evaluation_scale

        write_json(json_path, run_evaluation_scale(repetitions=repetitions, log=console.print))
        return
    if load:
        from benchmarks.load import run_load_benchmark

        figures = run_load_benchmark(
            participants, seconds, database_url, log=console.print, hostile=hostile, split=split
        )
        write_json(json_path, figures)
        return
    if latency:
        from benchmarks.latency import run_latency_benchmark

        write_json(json_path, run_latency_benchmark(database_url, log=console.print))
        return
    if sandbox:
        from benchmarks.sandbox import run_sandbox_benchmarks

        write_json(json_path, run_sandbox_benchmarks(rounds=rounds, log=console.print))
        return
    from benchmarks.engine import run_benchmarks

    figures = run_benchmarks(quick=quick, evaluation=evaluation, log=console.print)
    write_json(json_path, figures)


@main.group()
def db() -> None:
    """The platform's database."""


@db.command("upgrade")
def db_upgrade() -> None:
    """Migrate the database (DATABASE_URL, or SQLite in the data folder) to the latest schema."""
    from app.core.config import get_settings
    from app.core.db import upgrade

    upgrade(get_settings().effective_database_url)
    console.print("database is up to date")


@main.command()
@click.option("--concurrency", type=int, help="Runs at once (default: WORKER_CONCURRENCY, 2).")
@click.option("--loglevel", default="info", show_default=True)
def worker(concurrency: int | None, loglevel: str) -> None:
    """Start a worker: checks the sandbox, migrates, fills the compile cache, then takes runs."""
    import os

    from app.core.config import get_settings
    from app.core.db import upgrade
    from app.core.queue import QUEUE
    from app.rl.warmup import warm_all
    from worker.sandbox.jail import SandboxUnavailable, find_jail

    settings = get_settings()
    try:
        jail = find_jail(settings.allow_unsandboxed)
    except SandboxUnavailable as error:
        raise click.ClickException(str(error)) from None
    if jail.bwrap is None:
        console.print(
            f"[bold red]WARNING: participant code will run WITHOUT a sandbox "
            f"({jail.description}). Every run records it.[/bold red]"
        )
    upgrade(settings.effective_database_url)
    console.print(f"compile cache ready in {warm_all():.1f} s; sandbox: {jail.description}")
    from worker.celery_app import app as celery

    celery.worker_main(
        [
            "worker",
            f"--concurrency={concurrency or settings.worker_concurrency}",
            "--pool=prefork",
            f"--loglevel={loglevel}",
            "-Q",
            QUEUE,
            "-n",
            f"sasslab-{os.getpid()}@%h",
            "--without-gossip",
            "--without-mingle",
            "--without-heartbeat",
        ]
    )


def add_platform_commands() -> None:
    """The web platform's commands, kept in their own module."""
    from app.platform_cli import COMMANDS

    for command in COMMANDS:
        main.add_command(command)


add_platform_commands()
