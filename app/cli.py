"""The ``sasslab`` command line: train agents, benchmark the engine, make baseline reports."""

from __future__ import annotations

import json
import sys
from dataclasses import fields, replace
from pathlib import Path
from typing import Any

import click
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from app.rl.agents.config import (
    CONDITIONS,
    PURSUIT_TILES_LEARNER,
    AgentSpec,
)
from app.rl.domains.registry import DomainSpec, get_domain
from app.rl.hooks import HookError, Hooks, load_hooks
from app.rl.protocols import Batch, RunResult, get_procedure, run_procedure

ASSETS = Path(__file__).resolve().parent.parent / "study_assets"
console = Console(stderr=True)


@click.group()
def main() -> None:
    """sasslab: human knowledge in tabular reinforcement learning, studied."""


def agent_spec(domain: DomainSpec, condition: str, tile_coding: bool) -> AgentSpec:
    """The learner and options a condition runs with in a domain."""
    learner = PURSUIT_TILES_LEARNER if tile_coding else domain.learner
    return AgentSpec(condition, learner, domain.default_options(), tile_coding=tile_coding)


def with_overrides(spec: AgentSpec, lam: float | None, options: tuple[str, ...]) -> AgentSpec:
    """The spec with ``--lam`` and ``--option`` applied; unknown names are usage errors."""
    learner = spec.learner if lam is None else spec.learner.with_(lam=lam, trace_cutoff=1e-9)
    changes: dict[str, bool] = {}
    known = {f.name for f in fields(spec.options)}
    for item in options:
        name, _, value = item.partition("=")
        if name not in known or value.lower() not in ("true", "false"):
            raise click.UsageError(f"--option {item!r}: expected NAME=true|false with NAME one "
                                   f"of {sorted(known)}")
        changes[name] = value.lower() == "true"
    study_options: Any = spec.options
    return replace(spec, learner=learner, options=replace(study_options, **changes))


def read_hooks(domain: DomainSpec, condition: str, agent: Path | None, tiles: bool) -> Hooks | None:
    """The participant's file loaded and checked, or None for the baseline."""
    if condition == "Q":
        return None
    if agent is None:
        raise click.UsageError(f"condition {condition} needs --agent FILE")
    return load_hooks(agent.read_text(), condition, domain.rules, tile_coding=tiles,
                      filename=str(agent))


@main.command()
@click.argument("domain")
@click.argument("condition", type=click.Choice(CONDITIONS, case_sensitive=False))
@click.option("--agent", type=click.Path(exists=True, dir_okay=False, path_type=Path),
              help="The participant's Python file.")
@click.option("--protocol", default="test", show_default=True,
              help="test, evaluate or evaluate-exp3.")
@click.option("--seed", default=0, show_default=True, type=int)
@click.option("--repetitions", type=int, help="Override the procedure's repetitions.")
@click.option("--tile-coding", is_flag=True, help="QA with tiles(state) (Pursuit).")
@click.option("--lam", type=float, help="Watkins Q(lambda) with this lambda (0: one-step).")
@click.option("--option", "options", multiple=True, metavar="NAME=true|false",
              help="A study option, e.g. bootstrap_after_goal=true (repeatable).")
@click.option("--json", "json_path", type=click.Path(dir_okay=False, path_type=Path),
              help="Write the result as JSON here ('-' for stdout).")
def train(domain: str, condition: str, agent: Path | None, protocol: str, seed: int,
          repetitions: int | None, tile_coding: bool, lam: float | None,
          options: tuple[str, ...], json_path: Path | None) -> None:
    """Train and test an agent by a domain's procedure, with a progress bar and a summary."""
    spec_domain = get_domain(domain)
    condition = condition.upper()
    procedure = get_procedure(spec_domain, protocol)
    spec = with_overrides(agent_spec(spec_domain, condition, tile_coding), lam, options)
    count = repetitions or procedure.repetitions
    try:
        hooks = read_hooks(spec_domain, condition, agent, tile_coding)
        result = run_with_progress(spec_domain, spec, hooks, procedure, seed, count)
    except HookError as error:
        write_json(json_path, error_payload(spec_domain, condition, protocol, seed, error))
        console.print(f"[red]Error in your code[/red]: {error}")
        sys.exit(1)
    print_summary(spec_domain, result)
    write_json(json_path, result.as_dict())


def run_with_progress(domain: DomainSpec, spec: AgentSpec, hooks: Hooks | None,
                      procedure: Any, seed: int, repetitions: int) -> RunResult:
    """Run the procedure with a bar that advances batch by batch."""
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
               TextColumn("{task.fields[score]}"), TimeElapsedColumn())
    with Progress(*columns, console=console) as progress:
        task = progress.add_task(f"{domain.id} {spec.condition}", total=procedure.points * repetitions,
                                 score="")

        def advance(batch: Batch) -> None:
            progress.update(task, advance=1, score=f"{domain.score_name} {batch.score:.3f}")

        return run_procedure(domain, spec, hooks, procedure, seed, repetitions, advance)


def print_summary(domain: DomainSpec, result: RunResult) -> None:
    """The curve and the scores as a table."""
    table = Table(title=f"{result.domain} {result.condition} ({result.protocol}, seed {result.seed})")
    table.add_column("games", justify="right")
    table.add_column(domain.score_name, justify="right")
    table.add_column("± s.e.", justify="right")
    for games, score, err in zip(result.games, result.mean_curve, result.stderr_curve, strict=True):
        table.add_row(str(games), f"{score:.4f}", f"{err:.4f}")
    console.print(table)
    better = "lower is better" if domain.lower_is_better else "higher is better"
    console.print(f"average {result.average:.4f}  asymptotic {result.asymptotic:.4f}  ({better})")
    console.print(f"{result.env_steps:,} environment steps, {result.q_updates:,} weight updates, "
                  f"{result.hook_calls:,} hook calls, {result.seconds:.2f} s")


def error_payload(domain: DomainSpec, condition: str, protocol: str, seed: int,
                  error: HookError) -> dict[str, Any]:
    """The ``--json`` object of a run that ended in the participant's error."""
    return {"domain": domain.id, "condition": condition, "protocol": protocol, "seed": seed,
            "batches": [], "average": None, "asymptotic": None,
            "lower_is_better": domain.lower_is_better, "env_steps": 0, "q_updates": 0,
            "seconds": 0.0, "error": {"kind": error.kind, "message": error.message,
                                      "line": error.line, "function": error.function}}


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
@click.option("--repetitions", default=10, show_default=True, type=int)
@click.option("--out", type=click.Path(file_okay=False, path_type=Path),
              default=ASSETS / "baselines", show_default=True)
def baselines(seed: int, repetitions: int, out: Path) -> None:
    """Run the Q baseline of each domain's participant test and store its curve."""
    out.mkdir(parents=True, exist_ok=True)
    for name in ("soccer", "pursuit"):
        domain = get_domain(name)
        procedure = get_procedure(domain, "test")
        spec = agent_spec(domain, "Q", False)
        result = run_with_progress(domain, spec, None, procedure, seed, repetitions)
        payload = result.as_dict()
        payload.pop("curves")
        target = out / f"{domain.id}-test.json"
        target.write_text(json.dumps(payload, indent=2) + "\n")
        console.print(f"{target}: average {result.average:.4f}, asymptotic {result.asymptotic:.4f}")


@main.command()
def warm() -> None:
    """Compile the engine into numba's on-disk cache, so no participant waits for it."""
    from app.rl.warmup import warm_all

    seconds = warm_all()
    console.print(f"engine compiled and cached in {seconds:.1f} s")


@main.command()
@click.option("--quick", is_flag=True, help="Smaller runs (a smoke test, not the figures).")
@click.option("--evaluation", is_flag=True, help="Also time one Pursuit evaluation repetition.")
@click.option("--json", "json_path", type=click.Path(dir_okay=False, path_type=Path))
def bench(quick: bool, evaluation: bool, json_path: Path | None) -> None:
    """Benchmark the engine against the pure-Python reference, in one run."""
    from benchmarks.engine import run_benchmarks

    figures = run_benchmarks(quick=quick, evaluation=evaluation, log=console.print)
    write_json(json_path, figures)
