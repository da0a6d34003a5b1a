"""Operator calibration: bad targets are named errors before any work, unreachable ones name the task, the file is
written whole or not at all, and the committed file is what ``typical`` reads."""

from __future__ import annotations

import json
import os

import pytest
from click.testing import CliRunner

from dexshare.cli import main
from dexshare.errors import (
    CalibrationTargetError,
    OperatorCalibrationError,
    OperatorNotCalibratedError,
    UnreachableTargetError,
)
from dexshare.operators import calibration as cal
from dexshare.operators.calibration import (
    CALIBRATION_PATH,
    CALIBRATION_SEED_OFFSET,
    TARGET_SUCCESS,
    calibrated_severity,
    fit_severity,
    wilson_interval,
    write_calibration,
)
from dexshare.sim import list_tasks


def test_wilson_interval_known_values():
    lo, hi = wilson_interval(15, 30)
    assert lo == pytest.approx(0.3315, abs=1e-3) and hi == pytest.approx(0.6685, abs=1e-3)
    assert wilson_interval(0, 30)[0] == 0.0 and wilson_interval(30, 30)[1] == 1.0


@pytest.mark.parametrize("target", [-0.1, 1.2, float("nan"), "half"])
def test_a_target_outside_0_1_is_refused_before_any_episode(target):
    with pytest.raises(CalibrationTargetError, match="gripper_drawer") as e:
        fit_severity("gripper_drawer", target, episodes=1)
    assert isinstance(e.value, OperatorCalibrationError) and e.value.task == "gripper_drawer"


def test_an_unreachable_target_names_the_task_and_the_measured_ends():
    """A severity range too narrow to bring success down to 0 (the range's low end succeeds)."""
    with pytest.raises(UnreachableTargetError, match="gripper_drawer") as e:
        fit_severity("gripper_drawer", 0.0, episodes=2, severity_range=(0.0, 0.01))
    assert e.value.low[0] == 0.0 and e.value.low[1] > 0.0


def test_cli_bad_target_writes_nothing(tmp_path):
    out = tmp_path / "cal.json"
    res = CliRunner().invoke(
        main, ["calibrate", "operator", "--task", "hand_door", "--target", "1.5", "--write", str(out)]
    )
    assert res.exit_code != 0
    assert "CalibrationTargetError" in res.output and "hand_door" in res.output
    assert not out.exists()
    res = CliRunner().invoke(main, ["calibrate", "operator", "--task", "nope"])
    assert res.exit_code != 0 and "gripper_drawer" in res.output  # lists the valid tasks


def _fit(task: str, severity: float, first_seed: int = CALIBRATION_SEED_OFFSET) -> cal.SeverityFit:
    seeds = (first_seed, first_seed + 29)
    r = cal.Rollouts(30, 15, 0.5, wilson_interval(15, 30), 100.0, 90.0, 200, seeds, 1.0)
    return cal.SeverityFit(task, 0.5, severity, r, ((0.0, 1.0), (severity, 0.5)), {"name": "typical"})


def _seed_problems(entry: dict) -> list[str]:
    """What is wrong with the seeds a calibration entry's episodes actually ran on (``result.seeds``)."""
    first, last = entry["result"]["seeds"]
    problems = []
    if first != CALIBRATION_SEED_OFFSET:
        problems.append(f"first seed {first}, not the calibration seeds' {CALIBRATION_SEED_OFFSET}")
    if last - first + 1 != entry["result"]["episodes"]:
        problems.append(f"seeds {first}..{last} are not {entry['result']['episodes']} consecutive seeds")
    if entry["seed_offset"] != first:
        problems.append(f"seed_offset {entry['seed_offset']} is not the first seed used, {first}")
    return problems


def test_the_seed_check_fails_on_a_fit_run_on_the_evaluation_seeds(tmp_path):
    """Planted defect: a fit whose episodes ran on the evaluation seeds (1_000_000 + i) is caught."""
    path = tmp_path / "cal.json"
    write_calibration([_fit("gripper_drawer", 0.5), _fit("hand_door", 0.5, first_seed=1_000_000)], path)
    tasks = json.loads(path.read_text())["tasks"]
    assert _seed_problems(tasks["gripper_drawer"]) == []
    assert _seed_problems(tasks["hand_door"]) == ["first seed 1000000, not the calibration seeds' 2000000"]


def test_the_file_records_the_commit_and_date(tmp_path):
    path = tmp_path / "cal.json"
    write_calibration([_fit("gripper_drawer", 0.5)], path, "dexshare calibrate operator", commit="abc", date="D")
    entry = json.loads(path.read_text())["tasks"]["gripper_drawer"]
    assert (entry["command"], entry["commit"], entry["date"]) == ("dexshare calibrate operator", "abc", "D")
    write_calibration([_fit("gripper_drawer", 0.5)], path)  # defaults: this checkout's HEAD, now
    entry = json.loads(path.read_text())["tasks"]["gripper_drawer"]
    assert len(entry["commit"]) == 40 and entry["date"].endswith("Z")


def test_the_file_is_written_atomically_and_keeps_the_other_tasks(tmp_path, monkeypatch):
    path = tmp_path / "operator_calibration.json"
    write_calibration([_fit("gripper_drawer", 0.5)], path)
    write_calibration([_fit("gripper_push_cube", 0.7)], path)
    assert calibrated_severity("gripper_drawer", path) == 0.5
    assert calibrated_severity("gripper_push_cube", path) == 0.7
    before = path.read_bytes()

    def crash(src, dst):  # the process dies at the rename: the new content exists only in the temporary file
        raise OSError("killed before the rename")

    monkeypatch.setattr(os, "replace", crash)
    with pytest.raises(OSError):
        write_calibration([_fit("gripper_drawer", 3.0)], path)
    assert path.read_bytes() == before  # the old file, whole
    assert sorted(p.name for p in tmp_path.iterdir()) == [path.name]  # no half file left beside it


def test_a_task_missing_from_the_file_is_a_named_error(tmp_path):
    path = tmp_path / "none.json"
    with pytest.raises(OperatorNotCalibratedError, match=r"hand_door.*calibrate operator --task hand_door"):
        calibrated_severity("hand_door", path)


def test_the_committed_file_holds_every_task_fitted_on_calibration_seeds():
    data = json.loads(CALIBRATION_PATH.read_text())
    assert set(data["tasks"]) == set(list_tasks()) == set(TARGET_SUCCESS)
    for name, entry in data["tasks"].items():
        assert entry["target"] == TARGET_SUCCESS[name]
        assert _seed_problems(entry) == [], name  # the seeds its episodes ran on, not a constant written beside them
        assert entry["result"]["episodes"] >= 30
        assert "calibrate operator" in entry["command"]
        assert abs(entry["result"]["success"] - entry["target"]) <= 0.1


def test_bench_operator_prints_success_with_its_wilson_interval():
    args = ["bench", "operator", "--task", "gripper_drawer", "--pilot", "laggy:0.85", "--episodes", "2", "--json"]
    res = CliRunner().invoke(main, args)
    assert res.exit_code == 0, res.output
    row = json.loads(res.output.strip().splitlines()[-1])["rows"][0]
    assert row["episodes"] == 2 and row["seeds"] == [1_000_000, 1_000_001]
    assert row["wilson95"] == [round(v, 4) for v in wilson_interval(row["wins"], 2)]
    for bad, name in ((["--pilot", "sticky:0.5"], "noisy:<probability>"), (["--skill", "pro"], "typical")):
        res = CliRunner().invoke(main, ["bench", "operator", "--task", "gripper_drawer", *bad])
        assert res.exit_code != 0 and name in res.output
