"""The results page is generated from the committed result files, deterministically, and only from commands."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from dexshare.cli import main
from dexshare.errors import DexshareError, ExperimentError, ResultFileError, ResultWithoutCommandError
from dexshare.experiments import results as R

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / R.RESULTS_DIR
PAGE = ROOT / R.PAGE


def _result(name: str = "a", **over: object) -> dict:
    data = {
        "name": name,
        "command": ["bench", "dataset", "--episodes", "2", "--json"],
        "commit": "0123456789abcdef0123456789abcdef01234567",
        "dirty": False,
        "date": "2026-01-01T00:00:00Z",
        "machine": {"nproc": 2, "python": "3.11.7", "platform": "Linux-x86_64"},
        "note": "",
        "records": [{"x": 1.5, "y": "a|b", "nested": {"k": 2}, "solvers": {"gn": {"ms": 0.1}, "placo": {"ms": 1}}}],
    }
    data.update(over)
    return data


def _write(folder: Path, data: dict) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{data['name']}.json"
    path.write_text(json.dumps(data))
    return path


def test_committed_page_matches_committed_results():
    """docs/results.md is exactly what `dexshare results render` makes of results/*.json."""
    assert RESULTS.is_dir() and list(RESULTS.glob("*.json")), "results/ holds no result file"
    assert PAGE.read_text() == R.render(RESULTS), "docs/results.md is stale: run `dexshare results render`"
    assert not R.is_stale(RESULTS, PAGE)


def test_every_committed_result_names_a_registered_command():
    from dexshare.cli import BENCHMARKS, COMMANDS

    for result in R.load_results(RESULTS):
        assert result.command[0] in COMMANDS, result.path
        if result.command[0] == "bench":
            assert result.command[1] in BENCHMARKS, result.path
        assert len(result.commit) == 40, result.path


def test_render_is_deterministic(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    for name in ("zeta", "alpha", "mid"):
        _write(a, _result(name))
    for name in ("mid", "zeta", "alpha"):  # written in another order
        _write(b, _result(name))
    page = R.render(a)
    assert page == R.render(a) == R.render(b)
    assert page.index("## alpha") < page.index("## mid") < page.index("## zeta")


def test_render_shows_command_commit_and_values_as_printed(tmp_path):
    _write(tmp_path, _result(dirty=True, note="Small run."))
    page = R.render(tmp_path)
    assert "dexshare bench dataset --episodes 2 --json" in page
    assert "`0123456789ab` (with uncommitted changes)" in page
    assert "Small run." in page
    assert "| x | 1.5 |" in page and "| y | a\\|b |" in page and "| nested.k | 2 |" in page
    assert "| gn | 0.1 |" in page and "| placo | 1 |" in page


def test_several_lines_give_one_row_each(tmp_path):
    _write(tmp_path, _result(records=[{"gamma": 0.1, "v": 1}, {"gamma": 0.5, "v": 2}]))
    page = R.render(tmp_path)
    assert "| gamma | v |" in page and "| 0.1 | 1 |" in page and "| 0.5 | 2 |" in page


@pytest.mark.parametrize("command", [None, [], ""])
def test_a_result_without_a_command_is_rejected(tmp_path, command):
    data = _result()
    if command is None:
        del data["command"]
    else:
        data["command"] = command
    path = _write(tmp_path, data)
    with pytest.raises(ResultWithoutCommandError, match="names no command") as info:
        R.load_result(path)
    assert isinstance(info.value, ExperimentError) and isinstance(info.value, DexshareError)
    assert info.value.path == str(path)
    with pytest.raises(ResultWithoutCommandError):
        R.render(tmp_path)


def test_malformed_result_files_are_named(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(ResultFileError, match=r"bad\.json"):
        R.load_result(bad)
    with pytest.raises(ResultFileError, match="records"):
        R.from_dict(_result(records=[]))
    with pytest.raises(ResultFileError, match="command"):
        R.from_dict(_result(command="bench dataset"))


def test_save_load_roundtrip(tmp_path):
    result = R.from_dict(_result())
    path = R.save_result(result, tmp_path)
    assert path == tmp_path / "a.json"
    assert R.load_result(path) == result


def test_check_fails_on_a_stale_page(tmp_path):
    results, page = tmp_path / "results", tmp_path / "results.md"
    _write(results, _result())
    runner = CliRunner()
    args = ["--results-dir", str(results), "--page", str(page)]
    assert runner.invoke(main, ["results", "check", *args]).exit_code == 1  # missing
    assert runner.invoke(main, ["results", "render", *args]).exit_code == 0
    assert runner.invoke(main, ["results", "check", *args]).exit_code == 0
    _write(results, _result("b"))
    assert runner.invoke(main, ["results", "check", *args]).exit_code == 1


def test_run_records_the_command_and_its_json_lines(tmp_path):
    """`dexshare results run` runs a real command in a subprocess and saves its JSON line."""
    out = tmp_path / "results"
    cmd = [sys.executable, "-m", "dexshare.cli", "results", "run", "--name", "robots", "--results-dir", str(out)]
    proc = subprocess.run([*cmd, "--", "robots", "--json"], cwd=ROOT, capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr
    result = R.load_result(out / "robots.json")
    assert result.command == ("robots", "--json")
    assert (
        result.commit
        == subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    )
    assert {r["name"] for r in result.records[0]["robots"]} >= {"allegro_right", "panda_gripper"}
    assert result.machine["nproc"] >= 1


def test_run_refuses_a_command_that_prints_no_json(tmp_path):
    runner = CliRunner()
    res = runner.invoke(main, ["results", "run", "--name", "x", "--results-dir", str(tmp_path), "--", "robots"])
    assert res.exit_code != 0 and "ResultCommandError" in res.output
    assert not list(tmp_path.iterdir())


def test_committed_results_copy_renders_the_same(tmp_path):
    """The page does not depend on where the result files are."""
    shutil.copytree(RESULTS, tmp_path / "r")
    assert R.render(tmp_path / "r") == R.render(RESULTS)


def test_a_list_of_objects_is_a_table(tmp_path):
    _write(tmp_path, _result(records=[{"cpus": 1, "results": [{"robot": "a", "ms": 0.1}, {"robot": "b", "ms": 0.2}]}]))
    page = R.render(tmp_path)
    assert "| robot | ms |" in page and "| a | 0.1 |" in page and "| b | 0.2 |" in page


def test_git_state_counts_code_changes_only(tmp_path):
    def git(*args: str) -> None:
        subprocess.run(["git", *args], cwd=tmp_path, check=True, capture_output=True)

    git("init", "-q")
    (tmp_path / "code.py").write_text("x = 1\n")
    git("add", ".")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "init")
    head, dirty = R.git_state(tmp_path)
    assert len(head) == 40 and not dirty
    (tmp_path / "results").mkdir()
    (tmp_path / "results" / "a.json").write_text("{}")
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "results.md").write_text("")
    (tmp_path / "README.md").write_text("")
    assert R.git_state(tmp_path) == (head, False)
    (tmp_path / "code.py").write_text("x = 2\n")
    assert R.git_state(tmp_path) == (head, True)
