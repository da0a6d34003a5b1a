"""The headline of the results page: one table per claim of the method, generated from the result files.

Each table reads the result files of the commands that measure its claim (chosen by command, not by file
name, so a new file of a known command joins its table): :func:`assistance_rows` the studies and the demo,
:func:`loop_autonomy_rows` the agent alone after their loops, :func:`agent_alone_rows` ``bench autonomy``,
:func:`diagnosis_rows` how the agent alone fails (``bench autonomy`` with its diagnosis), :func:`downstream_rows`
``downstream``. Where several files measure the same row (same task, operator and
setting), the newest one is the row. Each row gives the goals it meets (:data:`~dexshare.experiments.study.GOALS`),
links its file and says whether that file was run at the current release; :data:`METHOD` holds the method's own
figures, the only figures not read from a result file.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from dexshare.experiments.results import Result, from_release, release
from dexshare.experiments.study import GOALS

__all__ = [
    "METHOD",
    "METHOD_SOURCE",
    "Row",
    "agent_alone_rows",
    "assistance_rows",
    "diagnosis_rows",
    "downstream_rows",
    "headline",
    "headline_results",
    "kind",
    "loop_autonomy_rows",
]

METHOD_SOURCE = (
    "Luo, Peng, Lv et al., *Human-Agent Joint Learning for Efficient Robot Manipulation Skill Acquisition*, "
    "ICRA 2025: the user study (typical operators, three tasks) and the downstream experiment"
)
METHOD: Mapping[str, str] = {
    "success_gain": "+0.42 / +0.26 / +0.23",
    "horizon_ratio": "≈ 0.5×",
    "speed_ratio": "1.4–2.7×",
    "diffusion_40H": "0.42–0.89",
    "bc_40H": "0.35 / 0.42 (two gripper tasks)",
}
"""The method's own figures (:data:`METHOD_SOURCE`), typed once here: the page's only figures no command made."""


@dataclass(frozen=True)
class Row:
    """One row of a headline table: its cells, the key it is the newest of, and the file it comes from."""

    key: tuple[Hashable, ...]
    cells: tuple[str, ...]
    result: Result


def kind(result: Result) -> str:
    """The command a file ran: ``"study"``, ``"demo"``, ``"bench autonomy"``, ..."""
    cmd = result.command
    return f"bench {cmd[1]}" if cmd[0] == "bench" and len(cmd) > 1 else cmd[0]


# ------------------------------------------------------------------------------------------------- cells
def num(value: Any, digits: int = 2) -> str:
    """A number as a cell: ``0.63``; ``—`` when missing."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return "—"
    return f"{value:.{digits}f}"


def rate(stats: Any) -> str:
    """A success rate with its Wilson 95 % interval: ``0.63 [0.46, 0.78]``."""
    if not isinstance(stats, Mapping):
        return num(stats)
    ci = stats.get("wilson95")
    text = num(stats.get("success_rate"))
    return f"{text} [{num(ci[0])}, {num(ci[1])}]" if isinstance(ci, Sequence) and len(ci) == 2 else text


def paired(diff: Any) -> str:
    """A paired difference with its 95 % interval: ``+0.37 [+0.19, +0.54]``."""
    if not isinstance(diff, Mapping) or not isinstance(diff.get("diff"), (int, float)):
        return "—"
    ci = diff.get("ci95")
    text = f"{diff['diff']:+.2f}"
    return f"{text} [{ci[0]:+.2f}, {ci[1]:+.2f}]" if isinstance(ci, Sequence) and len(ci) == 2 else text


def ratio(value: Any) -> str:
    """A ratio as a cell: ``0.60×``."""
    return "—" if num(value) == "—" else f"{num(value)}×"


def goals_cell(goals: Mapping[str, Any]) -> str:
    """``met: a, b; missed: c`` over the goals that apply (None: not measurable, left out)."""
    met = [k for k, v in goals.items() if v is True]
    missed = [k for k, v in goals.items() if v is False]
    parts = ([f"met: {', '.join(met)}"] if met else []) + ([f"missed: {', '.join(missed)}"] if missed else [])
    return "; ".join(parts) or "—"


def link(result: Result) -> str:
    """The file, linked from docs/results.md."""
    return f"[{result.name}](../results/{result.name}.json)"


def release_cell(result: Result) -> str:
    """``yes``, or ``no`` with the version and commit the file was run at."""
    if from_release(result):
        return "yes"
    return f"no ({result.version or 'no version'}, `{result.commit[:8]}`{', dirty' if result.dirty else ''})"


def _newest(rows: Iterable[Row]) -> list[Row]:
    """The newest file's row for each key, sorted by key."""
    best: dict[tuple[Hashable, ...], Row] = {}
    for row in rows:
        old = best.get(row.key)
        if old is None or (row.result.date, row.result.name) > (old.result.date, old.result.name):
            best[row.key] = row
    return [best[k] for k in sorted(best, key=lambda k: tuple(str(p) for p in k))]


def _goal(value: Any, at_least: float) -> str:
    """``met`` / ``missed`` for a rate against its goal; ``—`` when the file has no rate."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return "—"
    return "met" if value >= at_least else "missed"


def _skill(operator: Any) -> str:
    text = str(operator or "")
    return text.split(":", 1)[1] if ":" in text else text


# ---------------------------------------------------------------------------------------------- the tables
def on_calibration_seeds(result: Result) -> bool:
    """Whether the file's command evaluated on the calibration seeds (``--seed-set calibration``).

    Such a file chose a setting; it reports none, and the headline leaves it out.
    """
    argv = list(result.command)
    return any(a == "--seed-set" and argv[i + 1 : i + 2] == ["calibration"] for i, a in enumerate(argv))


def _loop_runs(results: Sequence[Result]) -> Iterable[tuple[Result, str, str, str, Mapping[str, Any]]]:
    """(file, task, skill, assisting γ, the skill's figures) of every held-out study and demo, in a common shape."""
    for result in results:
        if on_calibration_seeds(result):
            continue
        if kind(result) == "study":
            for rec in result.records:
                gamma = str((rec.get("config") or {}).get("gamma", "—"))
                for sk in rec.get("skills") or []:
                    yield result, str(rec.get("task")), str(sk.get("skill")), gamma, sk
        elif kind(result) == "demo":
            for rec in result.records:
                ratios = rec.get("ratios") or {}
                sk = {
                    "assisted": rec.get("assisted"),
                    "unassisted": rec.get("unassisted"),
                    "autonomy": rec.get("autonomy"),
                    "paired": rec.get("paired") or {},
                    "success_gain": ratios.get("success_gain"),
                    "horizon_ratio": ratios.get("horizon"),
                    "speed_ratio": ratios.get("collection_speed"),
                    "rounds": rec.get("rounds") or [],
                }
                sk["goals"] = _demo_goals(sk)
                yield result, str(rec.get("task")), _skill(rec.get("operator")), str(rec.get("gamma")), sk


def _demo_goals(sk: Mapping[str, Any]) -> dict[str, bool | None]:
    """The study's goals that a demo's figures measure."""

    def test(value: Any, ok: Callable[[float], bool]) -> bool | None:
        return None if isinstance(value, bool) or not isinstance(value, (int, float)) else ok(value)

    autonomy = (sk.get("autonomy") or {}).get("success_rate")
    return {
        "success_gain": test(sk.get("success_gain"), lambda v: v >= GOALS["success_gain"]),
        "no_harm": test(sk.get("success_gain"), lambda v: v >= -GOALS["no_harm"]),
        "horizon_ratio": test(sk.get("horizon_ratio"), lambda v: v <= GOALS["horizon_ratio"]),
        "speed_ratio": test(sk.get("speed_ratio"), lambda v: v >= GOALS["speed_ratio"]),
        "autonomy": test(autonomy, lambda v: v >= GOALS["autonomy"]),
    }


ASSISTANCE_HEADER = (
    "task",
    "operator",
    "run",
    "unassisted",
    "assisted (γ)",
    "agent alone",
    "paired Δ, 95 % CI",
    "horizon",
    "speed",
    "goals",
    "file",
    "at release",
)


def assistance_rows(results: Sequence[Result]) -> list[Row]:
    """Unassisted vs assisted success per task and operator skill, after the loop (studies and the demo)."""
    rows = []
    for result, task, skill, gamma, sk in _loop_runs(results):
        cells = (
            task,
            skill,
            kind(result),
            rate(sk.get("unassisted")),
            f"{rate(sk.get('assisted'))} ({gamma})",
            rate(sk.get("autonomy")),
            paired((sk.get("paired") or {}).get("vs_unassisted")),
            ratio(sk.get("horizon_ratio")),
            ratio(sk.get("speed_ratio")),
            goals_cell(sk.get("goals") or {}),
            link(result),
            release_cell(result),
        )
        rows.append(Row((task, skill, kind(result)), cells, result))
    return _newest(rows)


LOOP_AUTONOMY_HEADER = ("task", "operator", "run", "rounds", "agent alone (γ = 1)", "goal", "file", "at release")


def loop_autonomy_rows(results: Sequence[Result]) -> list[Row]:
    """The agent alone after the loop's last round, per task and the skill that trained it."""
    rows = []
    for result, task, skill, _, sk in _loop_runs(results):
        goal = _goal((sk.get("autonomy") or {}).get("success_rate"), GOALS["autonomy"])
        cells = (
            task,
            skill,
            kind(result),
            str(len(sk.get("rounds") or [])),
            rate(sk.get("autonomy")),
            f"≥ {GOALS['autonomy']}: {goal}",
            link(result),
            release_cell(result),
        )
        rows.append(Row((task, skill, kind(result)), cells, result))
    return _newest(rows)


AGENT_ALONE_HEADER = ("task", "demonstrations", "setting", "agent alone (held out)", "goal", "file", "at release")
_SETTING = ("obs_horizon", "consensus", "action_smoothing", "idle_window", "cond_noise", "hidden")


def agent_alone_rows(results: Sequence[Result]) -> list[Row]:
    """The diffusion agent fitted on N demonstrations of one operator, alone on held-out seeds (bench autonomy)."""
    rows = []
    for result in results:
        if kind(result) != "bench autonomy":
            continue
        for rec in result.records:
            setting = tuple((k, rec.get(k)) for k in _SETTING if k in rec)
            value = rec.get("autonomy_heldout")
            goal = _goal(value, GOALS["autonomy"])
            stats = {"success_rate": value, "wilson95": rec.get("wilson95_heldout")}
            cells = (
                str(rec.get("task")),
                f"{rec.get('valid_episodes', '—')} of {rec.get('operator', '—')}",
                ", ".join(f"{k} {v}" for k, v in setting),
                rate(stats),
                f"≥ {GOALS['autonomy']}: {goal}",
                link(result),
                release_cell(result),
            )
            key = (str(rec.get("task")), str(rec.get("operator")), str(rec.get("valid_episodes")), str(setting))
            rows.append(Row(key, cells, result))
    return _newest(rows)


DIAGNOSIS_HEADER = (
    "task",
    "demonstrations",
    "pause filter (sampling)",
    "frames",
    "steps / episode",
    "pause frames",
    "largest phase",
    "agent alone (held out)",
    "held-out failures: timeout / left",
    "failures stalled in",
    "action error (held-out demos)",
    "file",
)


def diagnosis_rows(results: Sequence[Result]) -> list[Row]:
    """How the agent alone fails, per demonstration source (``bench autonomy`` rows with the diagnosis)."""
    rows = []
    for result in results:
        if kind(result) != "bench autonomy":
            continue
        for rec in result.records:
            demos, fails = rec.get("demonstrations"), rec.get("failures")
            if not isinstance(demos, Mapping) or not isinstance(fails, Mapping):
                continue
            phase, share = max(demos.get("phase_share", {}).items(), key=lambda kv: kv[1], default=("—", 0.0))
            out = fails.get("outcomes", {})
            stalled = ", ".join(
                f"{k} {v}" for k, v in sorted(fails.get("stalled_in", {}).items(), key=lambda kv: -kv[1])
            )
            err = rec.get("action_error_holdout")
            cells = (
                str(rec.get("task")),
                f"{rec.get('valid_episodes', '—')} of {rec.get('operator', '—')}",
                f"window {rec.get('idle_window', 0)}: {num(rec.get('idle_frames_dropped', 0.0))} dropped"
                + ("" if rec.get("consensus", 1) == 1 else f"; medoid of {rec.get('consensus')}"),
                str(demos.get("frames", "—")),
                num(demos.get("mean_steps"), 1),
                num(demos.get("pause_frames")),
                f"{phase} {num(share)}",
                rate({"success_rate": rec.get("autonomy_heldout"), "wilson95": rec.get("wilson95_heldout")}),
                f"{out.get('timeout', '—')} / {out.get('left_task', '—')}",
                stalled or "—",
                num(err.get("all"), 3) if isinstance(err, Mapping) else "—",
                link(result),
            )
            key = ("diagnosis", str(rec.get("task")), str(rec.get("operator")), str(rec.get("idle_window")),
                   str(rec.get("obs_horizon")), str(rec.get("consensus")))  # fmt: skip
            rows.append(Row(key, cells, result))
    return _newest(rows)


DOWNSTREAM_HEADER = (
    "task",
    "policy",
    "40H",
    "10H+30S",
    "paired gap, 95 % CI",
    "goal",
    "the method, 40H",
    "file",
    "at release",
)


def downstream_rows(results: Sequence[Result]) -> list[Row]:
    """Policies trained on 40 human episodes vs 10 human + 30 shared-control ones, as policies (downstream)."""
    rows = []
    for result in results:
        if kind(result) != "downstream":
            continue
        for rec in result.records:
            task, within = str(rec.get("task")), rec.get("goal_within", GOALS["downstream_gap"])
            for policy, sets in (rec.get("policies") or {}).items():
                goal = (rec.get("goals") or {}).get(policy)
                goal_text = "—" if goal is None else f"within {within}: {'met' if goal else 'missed'}"
                cells = (
                    task,
                    policy,
                    rate(sets.get("40H")),
                    rate(sets.get("10H+30S")),
                    paired((rec.get("paired") or {}).get(policy)),
                    goal_text,
                    METHOD.get(f"{policy}_40H", "—"),
                    link(result),
                    release_cell(result),
                )
                rows.append(Row((task, policy), cells, result))
    return _newest(rows)


# ---------------------------------------------------------------------------------------------------- page
def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    def cell(text: str) -> str:
        return text.replace("|", "\\|").replace("\n", " ")

    lines = ["| " + " | ".join(cell(h) for h in header) + " |", "|" + "---|" * len(header)]
    return lines + ["| " + " | ".join(cell(c) for c in row) + " |" for row in rows]


def headline_results(results: Sequence[Result]) -> list[Result]:
    """The files the headline tables read (one row or more each), sorted by name."""
    rows = [*assistance_rows(results), *loop_autonomy_rows(results), *agent_alone_rows(results)]
    rows += downstream_rows(results)
    return sorted({row.result.name: row.result for row in rows}.values(), key=lambda r: r.name)


def headline(results: Sequence[Result]) -> str:
    """The headline section of the page: the claims, each table beside the method's figures."""
    version = release()
    tables = [
        (
            "Assistance: the operator alone vs with the assistant",
            "After the joint-learning loop, on the same held-out seeds: the operator alone (γ = 0), with the "
            "assistant at the run's γ, and the agent alone (γ = 1); success with its Wilson 95 % interval, the "
            "paired difference assisted − unassisted, and the assisted / unassisted horizon and collection speed.",
            ASSISTANCE_HEADER,
            [
                (
                    "the method",
                    "typical",
                    "user study",
                    "—",
                    "—",
                    "—",
                    METHOD["success_gain"],
                    METHOD["horizon_ratio"],
                    METHOD["speed_ratio"],
                    "—",
                    "the paper",
                    "—",
                )
            ],
            assistance_rows(results),
        ),
        (
            "Autonomy after the loop",
            "The assistant the loop trained, alone (γ = 1), on the held-out seeds.",
            LOOP_AUTONOMY_HEADER,
            [],
            loop_autonomy_rows(results),
        ),
        (
            "The agent alone from N demonstrations",
            "`dexshare bench autonomy`: the diffusion agent fitted on N successful episodes of one operator, "
            "alone on held-out seeds. The method's diffusion policy from 40 human demonstrations: "
            f"{METHOD['diffusion_40H']}.",
            AGENT_ALONE_HEADER,
            [],
            agent_alone_rows(results),
        ),
        (
            "Why the agent alone fails: scripted vs teleoperated demonstrations",
            "`dexshare bench autonomy --sources ...`: what the demonstrations are made of (frames, steps per "
            "episode, the share of frames inside a pause of the demonstrator, the task expert's phase with the "
            "most frames), the agent alone on held-out seeds, how its failures ended and the phase they stalled "
            "in, and its action error on held-out demonstrations (normalised units).",
            DIAGNOSIS_HEADER,
            [],
            diagnosis_rows(results),
        ),
        (
            "Downstream: 40H vs 10H+30S",
            "BC, BC-RNN and the diffusion policy trained on 40 valid human episodes (40H) or on 10 of them plus 30 "
            "collected with the assistant (10H+30S), evaluated as policies on the same held-out seeds.",
            DOWNSTREAM_HEADER,
            [],
            downstream_rows(results),
        ),
    ]
    files = headline_results(results)
    current = sum(from_release(r) for r in files)
    lines = [
        "## Headline: the method's claims",
        "",
        f"The method's figures: {METHOD_SOURCE}. Every other figure is read from the linked result file; a row is "
        "the newest file measuring it. *At release* says whether the file was run, from a clean tree, at release "
        f"{version} (`dexshare results check` lists the others; `dexshare results rerun NAME` runs one again). "
        f"{current} of the {len(files)} files below are from release {version}.",
        "",
    ]
    for title, text, header, method_rows, rows in tables:
        lines += [f"### {title}", "", text, ""]
        body = [*method_rows, *(row.cells for row in rows)]
        lines += [*_table(header, body), ""] if rows else ["No result file measures this yet.", ""]
    return "\n".join(lines)
