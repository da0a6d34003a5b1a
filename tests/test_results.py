"""The results page is generated from the committed result files, deterministically, and only from commands.

The committed files must also match the code: every command is one the current CLI accepts, every input it reads
is made by another committed file's command (or is under ../shared), and no file is superseded by a newer run of
the same command. Each check is shown failing on a planted defect.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from dexshare.cli import main
from dexshare.cli.results import command_inputs, command_problem
from dexshare.errors import DexshareError, ExperimentError, ResultFileError, ResultWithoutCommandError
from dexshare.experiments import headline as H
from dexshare.experiments import results as R
from dexshare.experiments import results_page as P

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / R.RESULTS_DIR
PAGE = ROOT / R.PAGE


def _result(name: str = "a", **over: object) -> dict:
    data = {
        "name": name,
        # one command per name: files of one command are one experiment, the older superseded
        "command": ["bench", "dataset", "--episodes", "2", "--json", "--frames", str(100 + sum(map(ord, name)))],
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
    assert PAGE.read_text() == P.render(RESULTS), "docs/results.md is stale: run `dexshare results render`"


def test_is_stale_sees_one_changed_character(tmp_path):
    """Planted defect: the committed page with one figure edited by hand."""
    page = tmp_path / "results.md"
    page.write_text(PAGE.read_text())
    assert not P.is_stale(RESULTS, page)
    page.write_text(PAGE.read_text().replace("| gripper_drawer |", "| gripper_drawer  |", 1))
    assert P.is_stale(RESULTS, page)
    assert P.is_stale(RESULTS, tmp_path / "missing.md")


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
    page = P.render(a)
    assert page == P.render(a) == P.render(b)
    assert page.index("### alpha") < page.index("### mid") < page.index("### zeta")


def test_render_shows_command_commit_and_values_as_printed(tmp_path):
    _write(tmp_path, _result(dirty=True, note="Small run."))
    page = P.render(tmp_path)
    assert "dexshare bench dataset --episodes 2 --json" in page
    assert "`0123456789ab` (with uncommitted changes)" in page
    assert "Small run." in page
    assert "| x | 1.5 |" in page and "| y | a\\|b |" in page and "| nested.k | 2 |" in page
    assert "| gn | 0.1 |" in page and "| placo | 1 |" in page


def test_several_lines_give_one_row_each(tmp_path):
    _write(tmp_path, _result(records=[{"gamma": 0.1, "v": 1}, {"gamma": 0.5, "v": 2}]))
    page = P.render(tmp_path)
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
        P.render(tmp_path)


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
    assert P.render(tmp_path / "r") == P.render(RESULTS)


def test_a_list_of_objects_is_a_table(tmp_path):
    _write(tmp_path, _result(records=[{"cpus": 1, "results": [{"robot": "a", "ms": 0.1}, {"robot": "b", "ms": 0.2}]}]))
    page = P.render(tmp_path)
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


# ------------------------------------------------------------------------------ the files match the code
def test_every_committed_command_is_accepted_by_the_cli():
    """A renamed or removed option makes a committed command fail here, not when someone re-runs it."""
    problems = {r.name: command_problem(r.command) for r in R.load_results(RESULTS)}
    assert {k: v for k, v in problems.items() if v} == {}
    # planted defect: an option the benchmark does not have
    assert "no-such-option" in command_problem(["bench", "assist", "--task", "gripper_drawer", "--no-such-option"])
    assert command_problem(["bench", "no-such-bench"]) is not None


def test_every_committed_result_can_be_rerun_from_a_clean_clone():
    """Each input a command reads is under ../shared, committed, or made by another live file's command."""
    results = R.load_results(RESULTS)
    for result in results:
        plan = R.rerun_plan(result.name, results, lambda r: command_inputs(r.command), root=ROOT)
        assert plan[-1] == result
        for step in plan[:-1]:  # a recipe writes what a later step reads
            assert R.outputs(step), step.name


def test_a_prior_agent_is_made_by_its_recipe():
    """assist-cal-prior-* reads the agent that studyprior-* writes: the study runs first."""
    results = R.load_results(RESULTS)
    plan = R.rerun_plan("assist-cal-prior-gripper_drawer-typical", results, lambda r: command_inputs(r.command))
    assert [r.name for r in plan] == ["studyprior-gripper_drawer", "assist-cal-prior-gripper_drawer-typical"]


def test_an_input_nothing_makes_is_refused(tmp_path):
    """Planted defect: an agent under /tmp that no result file's command writes."""
    data = _result("needs-agent", command=["bench", "assist", "--task", "gripper_drawer", "--agent", "/tmp/x/agent"])
    results = [R.from_dict(data)]
    with pytest.raises(ResultFileError, match="/tmp/x/agent"):
        R.rerun_plan("needs-agent", results, lambda r: command_inputs(r.command))
    maker = R.from_dict(_result("maker", command=["study", "--task", "gripper_drawer", "--json", "--out", "/tmp/x"]))
    plan = R.rerun_plan("needs-agent", [*results, maker], lambda r: command_inputs(r.command))
    assert [r.name for r in plan] == ["maker", "needs-agent"]


def test_no_committed_file_is_superseded():
    assert R.superseded(R.load_results(RESULTS)) == {}
    # planted defect: the same command run twice; the older file is superseded and left off the page
    old = R.from_dict(_result("old", date="2026-01-01T00:00:00Z", command=["study", "--out", "/tmp/a", "--json"]))
    new = R.from_dict(_result("new", date="2026-01-02T00:00:00Z", command=["study", "--out", "/tmp/b", "--json"]))
    assert R.superseded([old, new]) == {"old": "new"}
    page = P.render([old, new])
    assert "### new" in page and "### old" not in page and "| `old` | `new` |" in page


def test_check_names_superseded_and_unrunnable_files(tmp_path):
    results, page = tmp_path / "results", tmp_path / "results.md"
    _write(results, _result("old", date="2026-01-01T00:00:00Z"))
    _write(results, _result("new", date="2026-01-02T00:00:00Z", command=_result("old")["command"]))
    _write(results, _result("orphan", command=["bench", "assist", "--agent", "/tmp/nothing/agent", "--json"]))
    runner = CliRunner()
    args = ["--results-dir", str(results), "--page", str(page)]
    assert runner.invoke(main, ["results", "render", *args]).exit_code == 0
    res = runner.invoke(main, ["results", "check", *args])
    assert res.exit_code == 1
    assert "old: superseded: by new" in res.output and "orphan: not re-runnable" in res.output
    assert runner.invoke(main, ["results", "archive", "--results-dir", str(results)]).exit_code == 0
    assert sorted(p.name for p in (results / "archive").iterdir()) == ["old.json", "orphan.json"]


def test_release_is_recorded_and_checked(tmp_path):
    version = R.release()
    at_release = R.from_dict(_result(version=version))
    assert R.from_release(at_release)
    assert not R.from_release(R.from_dict(_result()))  # a file from before versions were recorded
    assert not R.from_release(R.from_dict(_result(version=version, dirty=True)))
    assert not R.from_release(R.from_dict(_result(version="0.0.1")))
    assert R.from_dict(R.from_dict(_result(version=version)).to_dict()).version == version
    results = tmp_path / "results"
    _write(results, _result("new", version=version))
    _write(results, _result("old"))
    runner = CliRunner()
    args = ["--results-dir", str(results), "--page", str(tmp_path / "p.md")]
    runner.invoke(main, ["results", "render", *args])
    res = runner.invoke(main, ["results", "check", *args])
    assert res.exit_code == 0 and "old: not from release" in res.output and "new: not from" not in res.output
    assert runner.invoke(main, ["results", "check", "--release", *args]).exit_code == 1


def test_rerun_dry_run_prints_the_plan():
    res = CliRunner().invoke(main, ["results", "rerun", "--dry-run", "--fresh", "assist-cal-prior-hand_door-typical"])
    assert res.exit_code == 0, res.output
    lines = [line for line in res.output.splitlines() if line.startswith("dexshare ")]
    assert lines[0].startswith("dexshare study --task hand_door") and lines[1].startswith("dexshare bench assist")


# ---------------------------------------------------------------------------------------------- headline
def _study(name: str, task: str, date: str, assisted: float) -> dict:
    def stats(rate: float) -> dict:
        return {"success_rate": rate, "wilson95": [rate - 0.1, rate + 0.1]}

    skill = {
        "skill": "typical",
        "assisted": stats(assisted),
        "unassisted": stats(0.5),
        "autonomy": stats(0.95),
        "paired": {"vs_unassisted": {"diff": assisted - 0.5, "ci95": [0.1, 0.6]}},
        "horizon_ratio": 0.5,
        "speed_ratio": 2.5,
        "goals": {"success_gain": assisted - 0.5 >= 0.3, "autonomy": True},
        "rounds": [{}, {}, {}],
    }
    record = {"task": task, "config": {"gamma": "confidence"}, "skills": [skill]}
    return _result(
        name, date=date, command=["study", "--task", task, "--json", "--out", f"/tmp/{name}"], records=[record]
    )


def test_a_new_file_of_a_known_command_joins_its_table(tmp_path):
    """Whatever its name, a study file is a row of the assistance table; the newest file of a row wins."""
    _write(tmp_path, _study("study9-gripper_drawer", "gripper_drawer", "2026-01-01T00:00:00Z", 0.9))
    page = P.render(tmp_path)
    head = page[: page.index("## Assistance: the operator with")]
    assert "| gripper_drawer | typical | study | 0.50 [0.40, 0.60] | 0.90 [0.80, 1.00] (confidence) |" in head
    assert "+0.40 [+0.10, +0.60] | 0.50× | 2.50× | met: success_gain, autonomy |" in head
    assert "[study9-gripper_drawer](../results/study9-gripper_drawer.json)" in head
    # planted: a newer file measures the same row with another figure; the row follows the file, not the text
    _write(tmp_path, _study("studyz-gripper_drawer", "gripper_drawer", "2026-01-02T00:00:00Z", 0.6))
    rows = H.assistance_rows(R.load_results(tmp_path))
    assert [r.result.name for r in rows] == ["studyz-gripper_drawer"]
    assert rows[0].cells[4] == "0.60 [0.50, 0.70] (confidence)" and "missed: success_gain" in rows[0].cells[9]


def test_a_study_on_the_calibration_seeds_is_no_headline_row(tmp_path):
    """Planted: the newest file of the row ran on the calibration seeds; the row stays the held-out file."""
    _write(tmp_path, _study("study9-gripper_drawer", "gripper_drawer", "2026-01-01T00:00:00Z", 0.9))
    cal = _study("studyz-gripper_drawer", "gripper_drawer", "2026-01-02T00:00:00Z", 0.6)
    cal["command"] = [*cal["command"], "--seed-set", "calibration"]
    _write(tmp_path, cal)
    rows = H.assistance_rows(R.load_results(tmp_path))
    assert [r.result.name for r in rows] == ["study9-gripper_drawer"]


def test_headline_rows_say_whether_they_are_from_the_release(tmp_path):
    _write(tmp_path, _study("s", "hand_door", "2026-01-01T00:00:00Z", 0.9) | {"version": R.release()})
    (row,) = H.assistance_rows(R.load_results(tmp_path))
    assert row.cells[-1] == "yes"
    _write(tmp_path, _study("s", "hand_door", "2026-01-01T00:00:00Z", 0.9))
    (row,) = H.assistance_rows(R.load_results(tmp_path))
    assert row.cells[-1].startswith("no (no version")


def test_committed_headline_covers_every_claim():
    head = PAGE.read_text().split("\n## Assistance: the operator with")[0]
    for title in ("### Assistance", "### Autonomy after the loop", "### The agent alone", "### Downstream"):
        assert title in head
    assert H.METHOD["success_gain"] in head and H.METHOD["diffusion_40H"] in head
    for policy in ("bc", "bc_rnn", "diffusion"):
        assert f"| gripper_drawer | {policy} |" in head


def test_cells_hold_values_not_json():
    """No table cell of the committed page is a JSON object or list, nor over 200 characters."""
    for line in PAGE.read_text().splitlines():
        if line.startswith("| "):
            for cell in line.strip("| ").split(" | "):
                assert len(cell) <= 200 and not cell.startswith(("{", "[{", '["')), cell[:80]
    assert P.value_text([True, False, True]) == "2 of 3 true"
    assert P.value_text(list(range(30))) == "30 values (in the file)"
    assert P.value_text({"a": 1, "b": [0.5, 0.25]}) == "2 entries (in the file)"


def test_new_autonomy_and_downstream_files_join_their_tables(tmp_path):
    autonomy = {"task": "hand_door", "operator": "simulated_human:expert", "valid_episodes": 40, "consensus": 1}
    autonomy |= {"obs_horizon": 2, "autonomy_heldout": 0.9, "wilson95_heldout": [0.74, 0.97]}
    _write(tmp_path, _result("autonomy-later-hand_door", command=["bench", "autonomy", "--json"], records=[autonomy]))
    stats = {"success_rate": 0.5, "wilson95": [0.3, 0.7]}
    downstream = {"task": "gripper_push_cube", "policies": {"diffusion": {"40H": stats, "10H+30S": stats}}}
    downstream |= {"paired": {"diffusion": {"diff": 0.0, "ci95": [-0.2, 0.2]}}, "goals": {"diffusion": True}}
    _write(tmp_path, _result("downstream-later", command=["downstream", "--json"], records=[downstream]))
    results = R.load_results(tmp_path)
    (alone,) = H.agent_alone_rows(results)
    expected = ("hand_door", "40 of simulated_human:expert", "obs_horizon 2, consensus 1", "0.90 [0.74, 0.97]")
    assert alone.cells[:4] == expected
    (down,) = H.downstream_rows(results)
    assert down.cells[:7] == ("gripper_push_cube", "diffusion", "0.50 [0.30, 0.70]", "0.50 [0.30, 0.70]",
                              "+0.00 [-0.20, +0.20]", "within 0.05: met", H.METHOD["diffusion_40H"])  # fmt: skip
    assert [r.name for r in H.headline_results(results)] == ["autonomy-later-hand_door", "downstream-later"]


def test_an_autonomy_file_with_the_diagnosis_joins_the_diagnosis_table(tmp_path):
    """The diagnosis table reads bench autonomy rows that carry it; a row without it is left out (planted)."""
    base = {"task": "hand_hammer", "valid_episodes": 20, "obs_horizon": 2, "consensus": 1, "idle_window": 10}
    demos = {"frames": 2597, "mean_steps": 129.9, "pause_frames": 0.61, "phase_share": {"close": 0.7, "lift": 0.3}}
    fails = {"outcomes": {"success": 20, "timeout": 9, "left_task": 1}, "stalled_in": {"lift": 7, "approach": 3}}
    row = base | {"operator": "simulated_human:perfect:no_noise", "autonomy_heldout": 0.67}
    row |= {"wilson95_heldout": [0.49, 0.81], "idle_frames_dropped": 0.55, "demonstrations": demos}
    row |= {"failures": fails, "action_error_holdout": {"all": 0.2345}}
    bare = base | {"operator": "expert", "autonomy_heldout": 0.97, "wilson95_heldout": [0.83, 0.99]}
    _write(tmp_path, _result("autonomy-sources-x", command=["bench", "autonomy", "--json"], records=[row, bare]))
    (diag,) = H.diagnosis_rows(R.load_results(tmp_path))
    assert diag.cells[:11] == (
        "hand_hammer", "20 of simulated_human:perfect:no_noise", "window 10: 0.55 dropped", "2597", "129.9",
        "0.61", "close 0.70", "0.67 [0.49, 0.81]", "9 / 1", "lift 7, approach 3", "0.234",
    )  # fmt: skip
    assert "### Why the agent alone fails" in P.render(tmp_path)
