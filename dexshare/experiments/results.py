"""Result files: what one ``dexshare`` command printed, where it ran, and how to run it again.

A result file ``results/NAME.json`` holds::

    {"name": "retarget-allegro_right-vector",
     "command": ["bench", "retarget", "--robot", "allegro_right", ..., "--json"],   # argv after `dexshare`
     "commit": "<git rev-parse HEAD>", "dirty": false,                               # the tree it ran from
     "date": "2026-12-15T20:10:00Z",                                                 # UTC, to the second
     "machine": {"nproc": 2, "python": "3.11.9", "platform": "Linux-x86_64"},
     "note": "",                                                                     # optional, one line
     "version": "0.1.0",                                                             # dexshare.__version__
     "records": [{...}, ...]}                                                        # the JSON lines, in order

:func:`run_result` runs the command (``python -m dexshare.cli ARGS`` in the current folder) and builds one.
:func:`rerun_plan` says what to run, in order, to re-run a file from a clean clone (the commands that make
its inputs first); :func:`superseded` names the files a newer file of the same command replaced;
:func:`from_release` says whether a file was run at the current release. The page is
:mod:`dexshare.experiments.results_page`. A file without a command raises
:class:`~dexshare.errors.ResultWithoutCommandError`: a figure no command produced is not published.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import platform
import shlex
import subprocess
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import dexshare
from dexshare.errors import ResultCommandError, ResultFileError, ResultWithoutCommandError
from dexshare.paths import write_json_atomic

RESULTS_DIR = "results"
ARCHIVE_DIR = "results/archive"  # superseded files and files that cannot be re-run: off the page
PAGE = "docs/results.md"
# Paths whose changes do not make a run "dirty": the result files and the documentation (no code runs from them).
_NOT_CODE = (RESULTS_DIR, "docs", "README.md", "CHANGELOG.md")


@dataclass(frozen=True)
class Result:
    """One result file: a dexshare command, where it ran, and the JSON records it printed."""

    name: str
    command: tuple[str, ...]  # argv after `dexshare`
    commit: str
    dirty: bool
    date: str  # UTC, ISO 8601, e.g. 2026-12-15T20:10:00Z
    machine: Mapping[str, Any]
    records: tuple[Mapping[str, Any], ...]
    note: str = ""
    version: str = ""  # dexshare.__version__ of the checkout it ran from ("" in files from before it was recorded)
    path: str = field(default="", compare=False)

    def to_dict(self) -> dict[str, Any]:
        """The JSON object written to ``results/NAME.json``."""
        return {
            "name": self.name,
            "command": list(self.command),
            "commit": self.commit,
            "dirty": self.dirty,
            "date": self.date,
            "machine": dict(self.machine),
            "note": self.note,
            **({"version": self.version} if self.version else {}),
            "records": [dict(r) for r in self.records],
        }

    @property
    def command_line(self) -> str:
        """The command as typed in a shell: ``dexshare bench ...``."""
        return shlex.join(["dexshare", *self.command])


# ------------------------------------------------------------------------------------------ reading, writing
def from_dict(data: Any, path: str = "<result>") -> Result:
    """Validate a result file's JSON object; a missing or empty command raises ResultWithoutCommandError."""
    if not isinstance(data, dict):
        raise ResultFileError(path, f"a result file holds a JSON object, got {type(data).__name__}")
    command = data.get("command")
    if not command:
        raise ResultWithoutCommandError(path)
    if not isinstance(command, list) or not all(isinstance(a, str) for a in command):
        raise ResultFileError(path, f"'command' must be a list of strings (argv after `dexshare`), got {command!r}")
    for key, kind in (("name", str), ("commit", str), ("date", str), ("machine", dict), ("records", list)):
        if not isinstance(data.get(key), kind):
            raise ResultFileError(path, f"field {key!r} must be a {kind.__name__}, got {data.get(key)!r}")
    records = data["records"]
    if not records or not all(isinstance(r, dict) for r in records):
        raise ResultFileError(path, "'records' must be a non-empty list of JSON objects (the command's JSON lines)")
    return Result(
        name=data["name"],
        command=tuple(command),
        commit=data["commit"],
        dirty=bool(data.get("dirty", False)),
        date=data["date"],
        machine=data["machine"],
        records=tuple(records),
        note=str(data.get("note") or ""),
        version=str(data.get("version") or ""),
        path=path,
    )


def load_result(path: str | Path) -> Result:
    """Read and validate ``results/NAME.json``."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ResultFileError(str(path), f"cannot be read as JSON: {exc}") from exc
    return from_dict(data, str(path))


def load_results(results_dir: str | Path) -> list[Result]:
    """Every ``*.json`` of the folder, sorted by name."""
    results = [load_result(p) for p in sorted(Path(results_dir).glob("*.json"))]
    return sorted(results, key=lambda r: r.name)


def save_result(result: Result, results_dir: str | Path) -> Path:
    """Write ``results_dir/NAME.json`` (indented, keys in a fixed order, a final newline)."""
    out = Path(results_dir) / f"{result.name}.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    return write_json_atomic(out, result.to_dict(), indent=1, ensure_ascii=False)


# ----------------------------------------------------------------------------------------------- running
def git_state(root: str | Path) -> tuple[str, bool]:
    """``(git rev-parse HEAD, dirty)``: dirty when files other than results/, docs/, README.md, CHANGELOG.md differ."""
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, check=False)
    if head.returncode != 0:
        return "unknown", True
    excludes = [f":(exclude){p}" for p in _NOT_CODE]
    status = subprocess.run(
        ["git", "status", "--porcelain", "--", ".", *excludes], cwd=root, capture_output=True, text=True, check=False
    )
    return head.stdout.strip(), bool(status.stdout.strip()) or status.returncode != 0


def machine() -> dict[str, Any]:
    """What the result depends on beyond the commit: cores, Python, platform."""
    return {
        "nproc": os.cpu_count(),
        "python": platform.python_version(),
        "platform": f"{platform.system()}-{platform.machine()}",
    }


def parse_json_lines(stdout: str) -> list[dict[str, Any]]:
    """The JSON objects among a command's output lines (other lines are ignored)."""
    records = []
    for line in stdout.splitlines():
        line = line.strip()
        if not line.startswith("{"):
            continue
        try:
            obj = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(obj, dict):
            records.append(obj)
    return records


def run_result(name: str, command: Sequence[str], *, root: str | Path = ".", note: str = "") -> Result:
    """Run ``dexshare COMMAND`` (``python -m dexshare.cli``, in ``root``) and return its Result.

    The command's stdout is captured (its JSON lines become the records); stderr is passed through. The commit
    is read before the command runs. A failing command, or one that prints no JSON line, raises
    ResultCommandError.
    """
    argv = list(command)
    if argv and argv[0] == "dexshare":
        argv = argv[1:]
    if not argv:
        raise ResultCommandError(argv, "no command given; usage: dexshare results run --name NAME -- <command>")
    if argv[0] == "results":
        raise ResultCommandError(argv, "a results command cannot be recorded as a result")
    if not name or "/" in name or name.startswith("."):
        raise ResultCommandError(argv, f"invalid result name {name!r}: a file name without '/', not starting with '.'")
    commit, dirty = git_state(root)
    date = _dt.datetime.now(_dt.UTC).replace(microsecond=0).strftime("%Y-%m-%dT%H:%M:%SZ")
    proc = subprocess.run(
        [sys.executable, "-m", "dexshare.cli", *argv], cwd=root, stdout=subprocess.PIPE, text=True, check=False
    )
    if proc.returncode != 0:
        raise ResultCommandError(argv, f"exited with status {proc.returncode}")
    records = parse_json_lines(proc.stdout)
    if not records:
        raise ResultCommandError(argv, "printed no JSON line (benchmarks print one with --json)")
    return Result(name, tuple(argv), commit, dirty, date, machine(), tuple(records), note, version=release())


# ----------------------------------------------------------------------------------- release, reruns, archive
def release() -> str:
    """The current release: ``dexshare.__version__`` of this checkout."""
    return str(dexshare.__version__)


def from_release(result: Result, version: str | None = None) -> bool:
    """True when ``result`` was run, from a clean tree, at release ``version`` (default: :func:`release`)."""
    return bool(result.version) and result.version == (version or release()) and not result.dirty


def option_values(command: Sequence[str], option: str) -> list[str]:
    """The values given to ``option`` in ``command`` (``--out X`` and ``--out=X`` forms)."""
    values = []
    for i, arg in enumerate(command):
        if arg == option and i + 1 < len(command):
            values.append(command[i + 1])
        elif arg.startswith(option + "="):
            values.append(arg.split("=", 1)[1])
    return values


def outputs(result: Result) -> list[str]:
    """The folders the command writes (its ``--out``): what a later command may read as its input."""
    return option_values(result.command, "--out")


def family(result: Result) -> tuple[str, ...]:
    """The command without its output folder: two files of one family ran the same experiment."""
    out: list[str] = []
    skip = False
    for arg in result.command:
        if skip:
            skip = False
        elif arg == "--out":
            skip = True
        elif not arg.startswith("--out="):
            out.append(arg)
    return tuple(out)


def _newest_first(results: Sequence[Result]) -> list[Result]:
    return sorted(results, key=lambda r: (r.date, r.name), reverse=True)


def superseded(results: Sequence[Result]) -> dict[str, str]:
    """``{older name: newer name}`` for files whose command (:func:`family`) a newer file ran again."""
    newest: dict[tuple[str, ...], str] = {}
    out = {}
    for result in _newest_first(results):
        key = family(result)
        if key in newest:
            out[result.name] = newest[key]
        else:
            newest[key] = result.name
    return out


def _under(path: str, folder: str) -> bool:
    p, f = Path(os.path.normpath(path)).parts, Path(os.path.normpath(folder)).parts
    return p[: len(f)] == f


def shared_input(path: str) -> bool:
    """An input read from ``../shared`` (the read-only data beside the repository)."""
    return _under(path, "../shared")


def producer(path: str, results: Sequence[Result]) -> Result | None:
    """The newest result whose command writes ``path`` (its ``--out`` is ``path`` or a folder above it)."""
    for result in _newest_first(results):
        if any(_under(path, out) for out in outputs(result)):
            return result
    return None


def rerun_plan(
    name: str, results: Sequence[Result], inputs: Callable[[Result], Sequence[str]], *, root: str | Path = "."
) -> list[Result]:
    """The results to run, in order, to re-run ``name`` from a clean clone: the producers of its inputs, then it.

    ``inputs(result)`` lists the paths a command reads (the CLI knows which options are paths). An input is
    satisfied by ``../shared``, by a file committed in ``root``, or by the ``--out`` of another result file (its
    committed recipe, planned first, recursively). An input nothing makes raises ResultFileError naming it.
    """
    by_name = {r.name: r for r in results}
    if name not in by_name:
        raise ResultFileError(
            f"{RESULTS_DIR}/{name}.json", f"no such result; the results are: {', '.join(sorted(by_name))}"
        )
    plan: list[Result] = []

    def visit(result: Result, chain: tuple[str, ...]) -> None:
        if result.name in chain:
            raise ResultFileError(result.path or result.name, f"its inputs need itself: {' -> '.join(chain)}")
        for path in inputs(result):
            if shared_input(path) or (not os.path.isabs(path) and _tracked(root, path)):
                continue
            made_by = producer(path, [r for r in results if r.name != result.name])
            if made_by is None:
                raise ResultFileError(
                    result.path or result.name,
                    f"reads {path!r}, which no result file's command writes (and it is neither under ../shared nor "
                    "committed): the command cannot be re-run from a clean clone; archive it (results/archive/) or "
                    "record the command that makes its input",
                )
            visit(made_by, (*chain, result.name))
        if result not in plan:
            plan.append(result)

    visit(by_name[name], ())
    return plan


def _tracked(root: str | Path, path: str) -> bool:
    proc = subprocess.run(
        ["git", "ls-files", "--error-unmatch", "--", path], cwd=root, capture_output=True, text=True, check=False
    )
    return proc.returncode == 0


def same_code(commit: str, root: str | Path = ".", ref: str = "HEAD") -> bool | None:
    """Whether ``commit`` has the code of ``ref`` (no difference outside results/, docs/ and the two pages).

    None when git cannot tell (no checkout, an unknown commit).
    """
    excludes = [f":(exclude){p}" for p in _NOT_CODE]
    proc = subprocess.run(
        ["git", "diff", "--quiet", commit, ref, "--", ".", *excludes], cwd=root, capture_output=True, check=False
    )
    return {0: True, 1: False}.get(proc.returncode)
