"""``dexshare bench``: benchmarks, one JSON line each. Layers register theirs in ``dexshare.cli.BENCHMARKS``."""

from __future__ import annotations

import time

import click
import numpy as np

from dexshare.cli import BENCHMARKS, LazyGroup
from dexshare.cli._util import dexshare_errors, one_core, print_json


@click.group(cls=LazyGroup, lazy=BENCHMARKS)
def bench() -> None:
    """Benchmarks of the SDK; each prints one JSON line (run on one core)."""


@click.command("fk")
@click.option("--robot", "robot_name", default=None, help="Robot name (default: every registered robot).")
@click.option("--samples", default=2000, show_default=True, help="Random configurations per robot.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON line.")
@dexshare_errors
def bench_fk(robot_name: str | None, samples: int, as_json: bool) -> None:
    """Forward kinematics: time per call and pinocchio-vs-yourdfpy agreement on random in-limit q."""
    from dexshare.robot import list_robots, load_robot

    one_core()
    rows: list[dict[str, object]] = []
    for name in [robot_name] if robot_name else list_robots():
        robot = load_robot(name)
        rng = np.random.default_rng(0)
        qs = [robot.random_q(rng) for _ in range(samples)]
        t0 = time.perf_counter()
        for q in qs:
            robot.fk(q)
        ms = (time.perf_counter() - t0) / samples * 1e3
        err = 0.0
        for q in qs[:50]:
            a, b = robot.fk(q), robot.fk_yourdfpy(q)
            err = max(err, max(float(np.abs(a[k][:3, 3] - b[k][:3, 3]).max()) for k in a))
        rows.append({"robot": name, "ms_per_fk": round(ms, 5), "max_pin_vs_yourdfpy_m": err})
    if as_json:
        print_json({"results": rows})
    else:
        for r in rows:
            worst = r["max_pin_vs_yourdfpy_m"]
            click.echo(f"{r['robot']:16s} {r['ms_per_fk']:.4f} ms/fk  max |pin - yourdfpy| = {worst:.2e} m")
