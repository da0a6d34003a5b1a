"""``dexshare results``: record, re-run and check result files, and generate docs/results.md from them.

The CLI knows which options of a command read a path (a ``click.Path(exists=True)``): :func:`command_inputs`
gives them to :func:`~dexshare.experiments.results.rerun_plan`, which finds the result file whose command
makes each one.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import click

from dexshare.cli._util import dexshare_errors


def _root() -> Path:
    """The repository root (``git rev-parse --show-toplevel``), or the current folder outside a checkout."""
    out = subprocess.run(["git", "rev-parse", "--show-toplevel"], capture_output=True, text=True, check=False)
    return Path(out.stdout.strip()) if out.returncode == 0 and out.stdout.strip() else Path.cwd()


def _resolve(command: tuple[str, ...] | list[str]) -> tuple[click.Command, list[str]]:
    """The click command a recorded argv names, and the arguments left for it."""
    from dexshare.cli import main

    cmd: click.Command = main
    args = list(command)
    while isinstance(cmd, click.Group):
        if not args:
            raise click.UsageError(f"`dexshare {' '.join(command)}` names a group, not a command")
        sub = cmd.get_command(click.Context(cmd), args[0])
        if sub is None:
            raise click.UsageError(f"`dexshare {' '.join(command)}`: no command {args[0]!r}")
        cmd, args = sub, args[1:]
    return cmd, args


def _parsed(command: tuple[str, ...] | list[str]) -> tuple[click.Command, dict[str, object]]:
    cmd, args = _resolve(command)
    opts, _, _ = cmd.make_parser(click.Context(cmd)).parse_args(args)
    return cmd, opts


def command_problem(command: tuple[str, ...] | list[str]) -> str | None:
    """Why the current CLI would not accept a recorded command (an unknown command or option), or None."""
    try:
        _parsed(command)
    except click.ClickException as exc:
        return exc.format_message()
    return None


def command_inputs(command: tuple[str, ...] | list[str]) -> list[str]:
    """The paths a recorded command reads: the values of its options and arguments that must exist."""
    cmd, opts = _parsed(command)
    out: list[str] = []
    for param in cmd.params:
        if isinstance(param.type, click.Path) and param.type.exists and param.name in opts:
            value = opts[param.name]
            out += [str(v) for v in value] if isinstance(value, (list, tuple)) else [str(value)]
    return out


def _dirs(results_dir: str | None, page: str | None) -> tuple[Path, Path]:
    from dexshare.experiments.results import PAGE, RESULTS_DIR

    root = _root()
    return Path(results_dir) if results_dir else root / RESULTS_DIR, Path(page) if page else root / PAGE


_results_dir = click.option(
    "--results-dir", type=click.Path(file_okay=False), default=None, help="Result files (default: <repo>/results)."
)
_page = click.option("--page", type=click.Path(dir_okay=False), default=None, help="Default: <repo>/docs/results.md.")


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
def results() -> None:
    """Result files (results/NAME.json) and the page generated from them (docs/results.md)."""


@results.command("run", context_settings={"ignore_unknown_options": True, "allow_interspersed_args": False})
@click.option("--name", required=True, help="The result's name: writes <results-dir>/NAME.json.")
@click.option("--note", default="", help="One line shown above the command on the page.")
@_results_dir
@click.argument("command", nargs=-1, type=click.UNPROCESSED, required=True)
@dexshare_errors
def run(name: str, note: str, results_dir: str | None, command: tuple[str, ...]) -> None:
    """Run `dexshare COMMAND` (after `--`; it must print JSON lines, e.g. a `bench ... --json`) and save its result.

    The file holds the command, the commit (git rev-parse HEAD, and whether the tree had uncommitted changes),
    the date, the machine and the JSON lines. The command runs in the current folder; run it from the
    repository root, as the page says.
    """
    from dexshare.experiments.results import run_result, save_result

    result = run_result(name, list(command), root=Path.cwd(), note=note)
    for record in result.records:
        click.echo(json.dumps(record))
    out = save_result(result, _dirs(results_dir, None)[0])
    click.echo(
        f"wrote {out} ({len(result.records)} JSON lines, commit {result.commit[:12]}"
        f"{', dirty' if result.dirty else ''})",
        err=True,
    )


@results.command("rerun")
@click.argument("names", nargs=-1)
@click.option("--headline", is_flag=True, help="Every file the headline tables read (before a release).")
@click.option("--dry-run", is_flag=True, help="Print the commands, in order, without running them.")
@click.option("--fresh", is_flag=True, help="Also re-run the commands whose outputs another file reads, if present.")
@_results_dir
@dexshare_errors
def rerun(names: tuple[str, ...], headline: bool, dry_run: bool, fresh: bool, results_dir: str | None) -> None:
    """Run the command of results/NAME.json again and rewrite the file (run from the repository root).

    The commands that make its inputs (an agent, a dataset: another file's `--out`) run first, unless their
    output is there already (`--fresh` runs them anyway); each file re-run is rewritten.
    """
    from dexshare.experiments.headline import headline_results
    from dexshare.experiments.results import load_results, outputs, rerun_plan, run_result, save_result

    rdir = _dirs(results_dir, None)[0]
    results = load_results(rdir)
    targets = list(names) + ([r.name for r in headline_results(results)] if headline else [])
    if not targets:
        raise click.UsageError("name a result file (or --headline)")
    done: set[str] = set()
    for target in targets:
        for step in rerun_plan(target, results, lambda r: command_inputs(r.command), root=_root()):
            if step.name in done:
                continue
            done.add(step.name)
            made = outputs(step)
            if step.name != target and not fresh and made and all(Path(p).exists() for p in made):
                click.echo(f"# {step.name}: its output {', '.join(made)} is there; not re-run", err=True)
                continue
            click.echo(step.command_line, err=True)
            if dry_run:
                continue
            if step.name == target and any(
                Path(p).exists() and any(Path(p).iterdir()) for p in made if Path(p).is_dir()
            ):
                raise click.ClickException(f"{', '.join(made)} exists: remove it first, so that the run starts clean")
            out = save_result(run_result(step.name, list(step.command), root=Path.cwd(), note=step.note), rdir)
            click.echo(f"wrote {out}", err=True)


@results.command("archive")
@_results_dir
@dexshare_errors
def archive(results_dir: str | None) -> None:
    """Move the superseded files and the files that cannot be re-run to results/archive/ (off the page)."""
    from dexshare.experiments.results import load_results

    rdir = _dirs(results_dir, None)[0]
    target = rdir / "archive"
    target.mkdir(parents=True, exist_ok=True)
    for name, why in _problems(load_results(rdir)).items():
        if why[0] in ("superseded", "not re-runnable"):
            (rdir / f"{name}.json").replace(target / f"{name}.json")
            click.echo(f"archived {name}: {why[0]} ({why[1]})", err=True)


def _problems(results: list) -> dict[str, tuple[str, str]]:
    """``{name: (problem, detail)}``: superseded, not re-runnable, or a command the CLI no longer accepts."""
    from dexshare.errors import ResultFileError
    from dexshare.experiments.results import rerun_plan, superseded

    found: dict[str, tuple[str, str]] = {}
    for old, new in superseded(results).items():
        found[old] = ("superseded", f"by {new}")
    live = [r for r in results if r.name not in found]
    for result in live:
        problem = command_problem(result.command)
        if problem:
            found[result.name] = ("command not accepted", problem)
            continue
        try:
            rerun_plan(result.name, live, lambda r: command_inputs(r.command), root=_root())
        except ResultFileError as exc:
            found[result.name] = ("not re-runnable", str(exc).split(": ", 1)[-1])
    return found


@results.command("render")
@_results_dir
@_page
@dexshare_errors
def render(results_dir: str | None, page: str | None) -> None:
    """Write docs/results.md from the result files."""
    from dexshare.experiments.results_page import write_page

    rdir, out = _dirs(results_dir, page)
    click.echo(f"wrote {write_page(rdir, out)}", err=True)


@results.command("check")
@_results_dir
@_page
@click.option("--release", "need_release", is_flag=True, help="Also fail when a file is not from the current release.")
@dexshare_errors
def check(results_dir: str | None, page: str | None, need_release: bool) -> None:
    """Report the files not from the current release; exit 1 on a stale page or a file that cannot be re-run.

    Also exit 1 on a superseded file (a newer file ran the same command: `dexshare results archive`) and on a
    command the CLI no longer accepts; with `--release`, on any file not run at the current release.
    """
    from dexshare.experiments.results import from_release, load_results, release, same_code
    from dexshare.experiments.results_page import is_stale

    rdir, out = _dirs(results_dir, page)
    results = load_results(rdir)
    failed = False
    if is_stale(rdir, out):
        click.echo(f"{out} is stale: run `dexshare results render`", err=True)
        failed = True
    for name, (problem, detail) in sorted(_problems(results).items()):
        click.echo(f"{name}: {problem}: {detail}", err=True)
        failed = True
    old = [r for r in results if not from_release(r)]
    for r in old:
        code = {True: "same code as HEAD", False: "older code", None: "code unknown"}[same_code(r.commit, _root())]
        click.echo(f"{r.name}: not from release {release()} ({r.version or 'no version'}, {r.commit[:12]}, {code})")
    click.echo(f"{len(results) - len(old)} of {len(results)} files are from release {release()}", err=True)
    if failed or (need_release and old):
        sys.exit(1)
    click.echo(f"{out} is up to date", err=True)
