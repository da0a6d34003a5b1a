"""``dexshare bench retarget``: retargeting speed, FK round trip and tracking error, one JSON line."""

from __future__ import annotations

import time

import click
import numpy as np

from dexshare.cli._util import dexshare_errors, one_core, print_json


def _measure(rt, keypoints: np.ndarray, roundtrip_samples: int, hold: int) -> dict[str, object]:
    robot = rt.robot
    times, tip_err, violations, iters = [], [], 0, []
    tip_frames = set(robot.config.fingertips.values())
    # A term of a fingertip frame: the frame itself, or "<frame>-<origin>" (frame names may hold "-" themselves).
    tips = [i for i, n in enumerate(rt.target_names) if any(n == f or n.startswith(f + "-") for f in tip_frames)]
    for k in keypoints:
        t0 = time.perf_counter()
        res = rt.retarget(k)
        times.append(time.perf_counter() - t0)
        tip_err.append(float(res.error[tips].mean()))
        iters.append(res.info["iterations"])
        violations += int(not robot.within_limits(res.q, tol=0.0))
    rng = np.random.default_rng(0)
    first, held, projected = [], [], []
    for _ in range(roundtrip_samples):
        q_true = robot.random_q(rng)
        human = rt.human_keypoints_for(q_true)
        rt.reset()
        ref = rt.fingertip_positions(q_true)
        for j in range(hold):
            res = rt.retarget(human)
            violations += int(not robot.within_limits(res.q, tol=0.0))
            err = float(np.linalg.norm(rt.fingertip_positions(res.q) - ref, axis=1).mean())
            if j == 0:
                first.append(err)
        held.append(err)
        projected.append(any(res.info.get("pinch", {}).values()))  # DexPilot moved a pair's target to a pinch
    ms = np.array(times) * 1e3
    free = [e for e, p in zip(held, projected, strict=True) if not p]
    return {
        "median_ms": round(float(np.median(ms)), 4),
        "p95_ms": round(float(np.percentile(ms, 95)), 4),
        "mean_iterations": round(float(np.mean(iters)), 2),
        "roundtrip_mean_mm": round(float(np.mean(held)) * 1e3, 4),
        "roundtrip_max_mm": round(float(np.max(held)) * 1e3, 4),
        "roundtrip_first_frame_mean_mm": round(float(np.mean(first)) * 1e3, 4),
        "roundtrip_pinch_projected": int(sum(projected)),
        "roundtrip_unprojected_mean_mm": round(float(np.mean(free)) * 1e3, 4) if free else None,
        "roundtrip_unprojected_max_mm": round(float(np.max(free)) * 1e3, 4) if free else None,
        "tip_vector_error_mm": round(float(np.mean(tip_err)) * 1e3, 3),
        "joint_limit_violations": violations,
    }


def _loadable(name: str, missing: type[Exception]) -> bool:
    from dexshare.robot import load_robot

    try:
        load_robot(name)
    except missing:
        return False
    return True


def _solver_only(rt, kps) -> dict[str, float]:
    """The stages of a frame on the same stream, each timed alone [ms, median].

    ``prepare``: the keypoint checks and the canonical frame (``Retargeter._prepare`` of the (21, 3) array the
    timed stream passes); ``targets``: the targets with the method's adjustment; ``solver``: ``solver.solve``.
    The rest of a frame (the errors, the wrist delta, the result) is ``median_ms`` minus these.
    """
    if not hasattr(rt, "targets"):
        return {}
    rt.reset()
    positions = [k.positions for k in kps]
    prep, made = [], []
    for k in positions:
        t0 = time.perf_counter()
        p = rt._prepare(k)
        prep.append(time.perf_counter() - t0)
        made.append(p)
    targets, tgt = [], []
    for p in made:
        t0 = time.perf_counter()
        targets.append(rt.objective.adjust(p, rt.targets(p), rt.terms.weights, {}))
        tgt.append(time.perf_counter() - t0)
    q, times = rt.q, []
    for t, w in targets:
        t0 = time.perf_counter()
        q, _ = rt.solver.solve(t, q, q, w)
        times.append(time.perf_counter() - t0)
    ms = float(np.median(times)) * 1e3
    return {
        "solver_median_ms": round(ms, 4),
        "solver_ms_per_joint": round(ms / rt.robot.nq, 5),
        "prepare_median_ms": round(float(np.median(prep)) * 1e3, 4),
        "targets_median_ms": round(float(np.median(tgt)) * 1e3, 4),
    }


def _interleaved_medians(names: list[str], method: str, data: np.ndarray, solver: str, repeats: int) -> dict:
    """The lowest, over ``repeats`` rounds that visit every robot in turn, median time per frame [ms] of each."""
    from dexshare.hand.keypoints import HandKeypoints
    from dexshare.retarget import SolverConfig, load_retargeter

    variants = {"lm": ("lm", "auto"), "lm-numpy": ("lm", "numpy"), "placo": ("placo", "auto"), "gn": ("lm", "auto")}
    name, backend = variants.get(solver, ("lm", "auto"))
    rts, streams = {}, {}
    for n in names:
        rts[n] = load_retargeter(n, method, solver=name, solver_config=SolverConfig(backend=backend))
        kps = [HandKeypoints(k, side="right") for k in data]
        streams[n] = np.stack([(k.mirrored() if rts[n].side == "left" else k).positions for k in kps])
    best = {n: np.inf for n in names}
    for _ in range(repeats):
        for n in names:
            rt, times = rts[n], []
            rt.reset()
            for k in streams[n]:
                t0 = time.perf_counter()
                rt.retarget(k)
                times.append(time.perf_counter() - t0)
            best[n] = min(best[n], float(np.median(times)) * 1e3)
    return {n: round(v, 4) for n, v in best.items()}


def _bench_one(robot_name: str, method: str, data: np.ndarray, solvers: str, roundtrip_samples: int, hold: int):
    from dexshare.hand.keypoints import HandKeypoints
    from dexshare.retarget import SolverConfig, load_retargeter

    rows = {}
    variants = {"lm": ("lm", "auto"), "lm-numpy": ("lm", "numpy"), "placo": ("placo", "auto")}
    aliases = {"gn": "lm", "gn-numpy": "lm-numpy"}  # deprecated names
    for solver in solvers.split(","):
        if aliases.get(solver, solver) not in variants:
            from dexshare.errors import UnknownChoiceError

            raise UnknownChoiceError("bench solver", solver, variants)
        name, backend = variants[aliases.get(solver, solver)]
        options = {"solver": name, "solver_config": SolverConfig(backend=backend)}
        rt = load_retargeter(robot_name, method, **options)
        kps = [HandKeypoints(k, side="right") for k in data]  # the recording is of a right hand
        if rt.side == "left":
            kps = [k.mirrored() for k in kps]
        t0 = time.perf_counter()
        load_retargeter(robot_name, method, **options).retarget(kps[0])  # compiles (or loads) the numba kernel
        warmup_s = time.perf_counter() - t0
        rows[solver] = _measure(rt, np.stack([k.positions for k in kps]), roundtrip_samples, hold)
        rows[solver]["backend"] = getattr(getattr(rt, "solver", None), "backend", name)
        rows[solver]["warmup_s"] = round(warmup_s, 3)
        rows[solver].update(_solver_only(rt, kps))
        rows[solver]["actuated_joints"] = rt.robot.nq
        rows[solver]["passive_joints"] = len(rt.robot.passive_joint_names)
    return rows


@click.command("retarget")
@click.option(
    "--robot",
    "robot_name",
    default="allegro_right",
    show_default=True,
    help="A hand robot, a comma-separated list of them, or 'hands' (every registered hand but human_hand); with "
    "several, each row also gives its time against allegro_right's in the same run, scaled by joints / 16.",
)
@click.option("--method", default="vector", show_default=True, help="vector, position or dexpilot.")
@click.option(
    "--keypoints",
    "keypoints_file",
    required=True,
    type=click.Path(exists=True, dir_okay=False),
    help="An .npy array (N, 21, 3) of right-hand keypoints in the canonical wrist frame [m].",
)
@click.option(
    "--solvers",
    default="lm,lm-numpy,placo",
    show_default=True,
    help="Comma-separated solvers to compare: lm (compiled loop), lm-numpy (the same solver in numpy), placo; "
    "gn and gn-numpy are deprecated aliases of lm and lm-numpy (their rows keep the name given).",
)
@click.option("--roundtrip-samples", default=100, show_default=True, help="Random in-limit q for the round trip.")
@click.option("--hold", default=8, show_default=True, help="Frames each round-trip pose is held.")
@click.option(
    "--repeats",
    default=5,
    show_default=True,
    help="With several robots: timing rounds that visit every robot in turn; each robot's median_ms is its lowest.",
)
@click.option("--json", "as_json", is_flag=True, help="Print one JSON line.")
@dexshare_errors
def bench_retarget(robot_name, method, keypoints_file, solvers, roundtrip_samples, hold, repeats, as_json) -> None:
    """Retarget recorded keypoints (warm start) and random FK round trips; time per frame on one core.

    The round trip: random in-limit q -> the robot's keypoint frames mapped back to human keypoints ->
    retarget from a reset, the pose held for --hold frames -> mean fingertip distance to FK(q).
    Before timing, one frame on a throwaway retargeter loads the compiled solver (``warmup_s``).
    """
    from dexshare.errors import HandPackageNotFoundError
    from dexshare.robot import list_robots, load_robot, load_robot_config

    hands = [r for r in list_robots() if r != "human_hand" and load_robot_config(r).kind == "hand"]
    names = hands if robot_name == "hands" else robot_name.split(",")
    if robot_name == "hands":  # the hands whose package ([hands] extra) is installed
        names = [n for n in names if _loadable(n, HandPackageNotFoundError)]
    for name in names:
        robot = load_robot(name)
        if robot.kind != "hand":  # the round trip maps hand keypoint frames back to human keypoints
            from dexshare.errors import UnknownChoiceError

            raise UnknownChoiceError(f"bench robot (of kind hand, not {robot.kind})", name, hands)
    one_core()
    data = np.load(keypoints_file)
    first = solvers.split(",")[0]
    if len(names) == 1:
        rows = _bench_one(names[0], method, data, solvers, roundtrip_samples, hold)
        out = {"robot": names[0], "method": method, "frames": len(data), **rows[first], "solvers": rows}
        if as_json:
            print_json(out)
        else:
            for name, r in rows.items():
                click.echo(f"{name:6s} {r}")
        return
    if "allegro_right" not in names:
        names = ["allegro_right", *names]
    per_robot = {n: _bench_one(n, method, data, first, roundtrip_samples, hold)[first] for n in names}
    if repeats > 1:  # interleaved timing rounds: a load spike on a shared machine hits every hand alike
        best = _interleaved_medians(names, method, data, first, repeats)
        for n, ms in best.items():
            per_robot[n]["median_ms_first_pass"] = per_robot[n]["median_ms"]
            per_robot[n]["median_ms"] = ms
    ref = per_robot["allegro_right"]
    for r in per_robot.values():
        budget = ref["median_ms"] * r["actuated_joints"] / ref["actuated_joints"]
        r["ms_per_joint"] = round(r["median_ms"] / r["actuated_joints"], 5)
        r["budget_ms"] = round(budget, 4)  # allegro_right's time scaled by actuated joints / 16, same run
        r["within_budget"] = bool(r["median_ms"] <= budget)
    out = {"robots": list(per_robot), "method": method, "solver": first, "frames": len(data), "hands": per_robot}
    if as_json:
        print_json(out)
    else:
        for name, r in per_robot.items():
            click.echo(
                f"{name:14s} {r['median_ms']:7.4f} ms ({r['actuated_joints']:2d} joints, budget {r['budget_ms']:.4f})"
                f"  round trip {r['roundtrip_mean_mm']:.4f} mm  violations {r['joint_limit_violations']}"
                f"  tip error {r['tip_vector_error_mm']} mm"
            )
