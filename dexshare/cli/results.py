"""``dexshare results``: record a command's JSON lines as a result file, and generate docs/results.md from them."""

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


@results.command("render")
@_results_dir
@_page
@dexshare_errors
def render(results_dir: str | None, page: str | None) -> None:
    """Write docs/results.md from the result files."""
    from dexshare.experiments.results import write_page

    rdir, out = _dirs(results_dir, page)
    click.echo(f"wrote {write_page(rdir, out)}", err=True)


@results.command("check")
@_results_dir
@_page
@dexshare_errors
def check(results_dir: str | None, page: str | None) -> None:
    """Exit with status 1 when docs/results.md is not what `dexshare results render` writes."""
    from dexshare.experiments.results import is_stale

    rdir, out = _dirs(results_dir, page)
    if is_stale(rdir, out):
        click.echo(f"{out} is stale: run `dexshare results render`", err=True)
        sys.exit(1)
    click.echo(f"{out} is up to date", err=True)
