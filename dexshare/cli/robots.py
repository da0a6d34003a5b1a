"""``dexshare robots``: list the registered robots; ``robots init`` guesses a hand's ``robot.yaml``; ``robots check``.

``dexshare robots init URDF`` writes the ``robot.yaml`` that :func:`dexshare.robot.guess.guess_hand` finds (palm,
fingertips, keypoint correspondences, human frame, scaling); ``dexshare robots check robot.yaml`` retargets
recorded keypoints and random FK poses onto it and reports error, limit violations, self-collisions and speed,
with an HTML page of the result.
"""

from __future__ import annotations

import os
from pathlib import Path

import click

from dexshare.cli._util import dexshare_errors, print_json

#: The shared recording of the project (``../shared`` beside the repository); ``$DEXSHARE_KEYPOINTS`` overrides it.
DEFAULT_KEYPOINTS = "../shared/data/human_joint_right.npy"


@click.group(invoke_without_command=True)
@click.option("--json", "as_json", is_flag=True, help="Print one JSON line instead of a table.")
@click.pass_context
@dexshare_errors
def robots(ctx: click.Context, as_json: bool) -> None:
    """List the registered robots: name, kind, side, degrees of freedom (``init`` and ``check``: your own hand)."""
    if ctx.invoked_subcommand is not None:
        return
    from dexshare.errors import HandPackageNotFoundError
    from dexshare.robot import list_robots, load_robot

    rows = []
    for name in list_robots():
        try:
            robot = load_robot(name)
        except HandPackageNotFoundError as exc:  # a hand of the [hands] extra that is not installed
            rows.append({"name": name, "kind": "hand", "side": "", "dof": 0, "missing": str(exc)})
            continue
        rows.append(
            {
                "name": name,
                "kind": robot.kind,
                "side": robot.side,
                "dof": robot.nq,
                "joints": list(robot.joint_names),
                "passive_joints": list(robot.passive_joint_names),
                "fingertips": dict(robot.config.fingertips),
                "urdf": str(robot.urdf_path),
            }
        )
    if as_json:
        print_json({"robots": rows})
        return
    click.echo(f"{'name':16s} {'kind':8s} {'side':6s} {'dof':>3s}  urdf")
    for r in rows:
        click.echo(f"{r['name']:16s} {r['kind']:8s} {r['side']:6s} {r['dof']:3d}  {r.get('urdf', r.get('missing'))}")


@robots.command("init")
@click.argument("model", type=click.Path(exists=True, dir_okay=False))
@click.option("--mjcf", is_flag=True, help="MODEL is an MJCF (turned into URDF at load time; needs [sim]).")
@click.option("--root-link", default=None, help="Use only the subtree below this link (MJCF: body).")
@click.option("--name", default=None, help="The robot's name (default: the file's stem).")
@click.option(
    "--out",
    type=click.Path(dir_okay=False),
    default=None,
    help="Where to write the robot.yaml (default: robot.yaml beside MODEL).",
)
@click.option("--force", is_flag=True, help="Overwrite an existing robot.yaml.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON line.")
@dexshare_errors
def robots_init(model, mjcf, root_link, name, out, force, as_json) -> None:
    """Guess a hand's robot.yaml from its URDF: palm, fingertips, correspondences, human frame, scaling."""
    import yaml

    from dexshare.errors import RobotYamlExistsError
    from dexshare.robot.guess import guess_hand

    model_path = Path(model).resolve()
    out_path = Path(out) if out else model_path.parent / "robot.yaml"
    if out_path.exists() and not force:
        raise RobotYamlExistsError(str(out_path))
    guess = guess_hand(model_path, fmt="mjcf" if mjcf else "urdf", root_link=root_link)
    try:  # relative where the model lies at or below the robot.yaml's folder, else absolute
        rel = os.path.relpath(model_path, out_path.resolve().parent)
    except ValueError:  # another drive
        rel = str(model_path)
    if rel.startswith(".."):
        rel = str(model_path)
    urdf = {"source": "file", "path": rel}
    if guess.root_link != _root_of(model_path, mjcf) or root_link:
        urdf["root_link"] = guess.root_link
    if mjcf:
        urdf["format"] = "mjcf"
    robot_name = name or model_path.stem
    data = guess.to_yaml(robot_name, urdf, f"{robot_name}: written by dexshare robots init from {model_path.name}")
    out_path.parent.mkdir(parents=True, exist_ok=True)
    header = (
        "# Written by `dexshare robots init`: the correspondences are guesses. Check them with\n"
        f"# `dexshare robots check {out_path.name}` and edit what it shows wrong (fingertips, keypoints, scaling).\n"
        f"# Fingertip candidates per finger: {guess.candidates}\n"
    )
    out_path.write_text(header + yaml.safe_dump(data, sort_keys=False, width=118, allow_unicode=True))
    report = {"robot_yaml": str(out_path), **data, "candidates": guess.candidates}
    if as_json:
        print_json(report)
    else:
        click.echo(f"wrote {out_path}: {guess.side} hand, palm {guess.root_link}, fingertips {guess.fingertips}")


def _root_of(path: Path, mjcf: bool) -> str | None:
    if mjcf:
        return None
    import xml.etree.ElementTree as ET

    robot = ET.parse(path).getroot()
    children = {c.attrib["link"] for j in robot.findall("joint") if (c := j.find("child")) is not None}
    return next((lk.attrib["name"] for lk in robot.findall("link") if lk.attrib["name"] not in children), None)


@robots.command("check")
@click.argument("robot_yaml")
@click.option("--method", default="vector", show_default=True, help="vector, position or dexpilot.")
@click.option(
    "--keypoints",
    "keypoints_file",
    default=None,
    help=f"An .npy (N, 21, 3) of right-hand keypoints (canonical wrist frame) [default: $DEXSHARE_KEYPOINTS, else "
    f"{DEFAULT_KEYPOINTS}].",
)
@click.option("--roundtrip-samples", default=50, show_default=True, help="Random in-limit q for the round trip.")
@click.option("--collision-every", default=10, show_default=True, help="Check self-collision on every n-th frame.")
@click.option("--html", "html_path", default=None, help="The result page (default: <robot>_check.html beside it).")
@click.option("--max-roundtrip-mm", default=0.5, show_default=True, help="The round-trip bound of `passed`.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON line.")
@dexshare_errors
def robots_check(
    robot_yaml, method, keypoints_file, roundtrip_samples, collision_every, html_path, max_roundtrip_mm, as_json
) -> None:
    """Retarget the recorded keypoints and random FK poses onto a robot.yaml; error, limits, collisions, speed."""
    from dexshare.cli.robots_check import check_robot

    keypoints = keypoints_file or os.environ.get("DEXSHARE_KEYPOINTS") or DEFAULT_KEYPOINTS
    report = check_robot(
        robot_yaml,
        method=method,
        keypoints_file=keypoints,
        roundtrip_samples=roundtrip_samples,
        collision_every=collision_every,
        html_path=html_path,
        max_roundtrip_mm=max_roundtrip_mm,
    )
    if as_json:
        print_json(report)
        return
    for key, value in report.items():
        click.echo(f"{key:28s} {value}")
