"""``dexshare robots``: list the registered robots."""

from __future__ import annotations

import click

from dexshare.cli._util import dexshare_errors, print_json


@click.command()
@click.option("--json", "as_json", is_flag=True, help="Print one JSON line instead of a table.")
@dexshare_errors
def robots(as_json: bool) -> None:
    """List the registered robots: name, kind, side, degrees of freedom."""
    from dexshare.robot import list_robots, load_robot

    rows = []
    for name in list_robots():
        robot = load_robot(name)
        rows.append(
            {
                "name": name,
                "kind": robot.kind,
                "side": robot.side,
                "dof": robot.nq,
                "joints": list(robot.joint_names),
                "fingertips": dict(robot.config.fingertips),
                "urdf": str(robot.urdf_path),
            }
        )
    if as_json:
        print_json({"robots": rows})
        return
    click.echo(f"{'name':16s} {'kind':8s} {'side':6s} {'dof':>3s}  urdf")
    for r in rows:
        click.echo(f"{r['name']:16s} {r['kind']:8s} {r['side']:6s} {r['dof']:3d}  {r['urdf']}")
