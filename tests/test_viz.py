"""The viz layer without a server or a browser: configs, meshes, the scene a HandView builds, recordings, pages."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
import umsgpack
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st

import dexshare
import dexshare.viz
from dexshare.cli import main
from dexshare.errors import InvalidFieldError, InvalidViewInputError, MissingDependencyError
from dexshare.viz import HandView, SceneObject, ViewConfig, ViewFrame, render_episode, synthetic_grasp_episode
from dexshare.viz.meshes import hand_extent, link_meshes
from dexshare.viz.scene import OfflineScene, pack_set_transform
from dexshare.viz.view import _skeleton_mesh, _skeleton_template


@pytest.fixture(scope="module")
def allegro():
    return dexshare.load_robot("allegro_right")


@pytest.fixture(scope="module")
def human_hand():
    return dexshare.load_robot("human_hand")


def _kp(human_hand, q=None):
    frames = sorted(human_hand.config.keypoints, key=lambda f: human_hand.config.keypoints[f])
    return human_hand.frame_positions(human_hand.neutral() if q is None else q, frames)


def _decoded(view):
    """The scene a view built: {path: {"object"|"transform"|property: decoded command}} and the animation."""
    nodes, animation = {}, None
    for packed in view.sink.scene_commands():
        cmd = umsgpack.unpackb(packed)
        if cmd["type"] == "set_animation":
            animation = cmd
            continue
        key = cmd["type"] if cmd["type"] != "set_property" else cmd["property"]
        nodes.setdefault(cmd["path"], {})[key] = cmd
    return nodes, animation


def _matrix(cmd):
    return np.array(cmd["matrix"]).reshape(4, 4).T


def _pose(xyz, rpy=(0.0, 0.0, 0.0)):
    from scipy.spatial.transform import Rotation

    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("xyz", rpy).as_matrix()
    T[:3, 3] = xyz
    return T


ROOT = "/meshcat/dexshare"


# ---------------------------------------------------------------------------------------------- configs, records
def test_public_names_exist():
    for name in dexshare.viz.__all__:
        assert getattr(dexshare.viz, name) is not None, name
    assert dexshare.HandView is HandView and dexshare.viz.render_episode is render_episode


def test_view_config_rejects_bad_values_listing_choices():
    with pytest.raises(InvalidFieldError, match="side_by_side, overlay"):
        ViewConfig(layout="stacked")
    with pytest.raises(InvalidFieldError, match="RGB colour"):
        ViewConfig(human_color=0x1000000)
    with pytest.raises(InvalidFieldError, match=r"\[0, 1\]"):
        ViewConfig(background_top=(0.2, 0.2, 2.0))
    with pytest.raises(InvalidFieldError, match="fps"):
        ViewConfig(fps=0)


def test_scene_object_validation():
    with pytest.raises(InvalidFieldError, match="box, cylinder, sphere"):
        SceneObject("a", "cone", (1.0,))
    with pytest.raises(InvalidFieldError, match=r"\(radius, height\)"):
        SceneObject("a", "cylinder", (0.1,))
    with pytest.raises(InvalidFieldError, match="4x4"):
        SceneObject("a", "box", (0.1, 0.1, 0.1), np.zeros((4, 4)))
    obj = SceneObject("cube", "box", [0.1, 0.2, 0.3])
    assert obj.size == (0.1, 0.2, 0.3) and np.array_equal(obj.T_world_object, np.eye(4))
    assert obj.at(_pose([1, 2, 3])).T_world_object[0, 3] == 1.0


@settings(max_examples=50, deadline=None)
@given(
    st.lists(st.floats(-1e3, 1e3, allow_nan=False), min_size=16, max_size=16),
    st.text(alphabet="abc_./0123456789", min_size=1, max_size=300),
)
def test_fast_transform_packing_is_byte_identical_to_meshcat(values, path):
    from meshcat.commands import SetTransform
    from meshcat.path import Path

    M = np.array(values).reshape(4, 4)
    mpath = Path(("meshcat", *[p for p in path.split("/") if p]))
    assert pack_set_transform(mpath.lower(), M) == umsgpack.packb(SetTransform(M, mpath).lower())


# ---------------------------------------------------------------------------------------------- meshes
@pytest.mark.parametrize("name", ["allegro_right", "allegro_left", "panda_gripper", "human_hand"])
def test_link_meshes_match_yourdfpy_scene(name):
    """Meshes placed with pinocchio FK cover the same box as yourdfpy's own scene of the URDF."""
    robot = dexshare.load_robot(name)
    meshes = link_meshes(robot)
    assert meshes and all(len(m.faces) > 0 and np.all(np.isfinite(m.vertices)) for m in meshes)
    assert all(m.faces.max() < len(m.vertices) for m in meshes)
    urdf = robot.urdf
    by_name = dict(zip(robot.joint_names, robot.neutral(), strict=True))
    urdf.update_cfg([by_name.get(n, 0.0) for n in urdf.actuated_joint_names])
    np.testing.assert_allclose(hand_extent(robot, meshes), urdf.scene.bounds, atol=1e-4)  # cylinder tessellation


# ---------------------------------------------------------------------------------------------- the scene
def test_update_places_links_by_fk_and_wrist_pose(allegro):
    view = HandView(allegro)
    rng = np.random.default_rng(1)
    q_h, q_s = allegro.random_q(rng), allegro.random_q(rng)
    T_h, T_s = _pose([0.1, -0.2, 0.3], (0.1, 0.2, 0.3)), _pose([0.0, 0.05, 0.0], (0.0, -0.4, 0.0))
    result = view.update(q_human=q_h, q_shared=q_s, T_world_wrist=T_h, T_world_wrist_shared=T_s)
    assert result.hidden == ("skeleton",) and result.info["out_of_limits"] == []
    nodes, _ = _decoded(view)
    for column, q, T in (("human", q_h, T_h), ("shared", q_s, T_s)):
        poses = allegro.fk(q, [m.link for m in view.meshes] + [allegro.config.wrist_frame])
        T_root = _matrix(nodes[f"{ROOT}/{column}/robot"]["set_transform"])
        np.testing.assert_allclose(T_root @ poses[allegro.config.wrist_frame], T, atol=1e-12)
        for mesh in view.meshes:
            np.testing.assert_allclose(_matrix(nodes[f"{ROOT}/{column}/robot/{mesh.link}"]["set_transform"]),
                                       poses[mesh.link], atol=1e-12)  # fmt: skip
            assert "set_object" in nodes[f"{ROOT}/{column}/robot/{mesh.link}"]
    # side by side: the human column on the -y side (left as the default camera sees it), the shared on +y
    y_h = _matrix(nodes[f"{ROOT}/human"]["set_transform"])[1, 3]
    y_s = _matrix(nodes[f"{ROOT}/shared"]["set_transform"])[1, 3]
    assert y_h < 0 < y_s and np.isclose(y_s - y_h, view.spacing)


def test_overlay_draws_both_hands_in_one_world(allegro):
    view = HandView(allegro, ViewConfig(layout="overlay", human_opacity=0.5))
    nodes, _ = _decoded(view)
    for column in ("human", "shared"):
        np.testing.assert_array_equal(_matrix(nodes[f"{ROOT}/{column}"]["set_transform"]), np.eye(4))
    material = nodes[f"{ROOT}/human/robot/{view.meshes[0].link}"]["set_object"]["object"]["materials"][0]
    assert material["transparent"] is True and material["opacity"] == 0.5


def test_colours_are_white_and_cyan(allegro):
    view = HandView(allegro)
    nodes, _ = _decoded(view)
    link = view.meshes[0].link
    human = nodes[f"{ROOT}/human/robot/{link}"]["set_object"]["object"]["materials"][0]
    shared = nodes[f"{ROOT}/shared/robot/{link}"]["set_object"]["object"]["materials"][0]
    assert human["color"] == 0xF2F2F2 and shared["color"] == 0x00FFFF


def test_second_identical_update_sends_only_the_skeleton(allegro, human_hand):
    view = HandView(allegro)
    q = allegro.neutral() + 0.1
    kp = _kp(human_hand)
    first = view.update(q_human=q, q_shared=q, keypoints=kp)
    second = view.update(q_human=q, q_shared=q, keypoints=kp)
    assert first.commands >= 2 * (len(view.meshes) - 1)  # every link but the root (fixed at the identity) moved
    assert second.commands == 1  # the skeleton mesh; every transform is unchanged


def test_missing_parts_are_hidden_not_stale(allegro, human_hand):
    view = HandView(allegro)
    view.update(q_human=allegro.neutral(), q_shared=allegro.neutral(), keypoints=_kp(human_hand))
    result = view.update(q_human=None, q_shared=allegro.neutral(), keypoints=None)
    assert set(result.hidden) == {"human", "skeleton"}
    nodes, _ = _decoded(view)
    assert nodes[f"{ROOT}/human/robot"]["visible"]["value"] is False
    assert nodes[f"{ROOT}/human/skeleton_live"]["visible"]["value"] is False
    assert "visible" not in nodes[f"{ROOT}/shared/robot"]  # never hidden
    view.update(q_human=allegro.neutral(), q_shared=allegro.neutral())
    nodes, _ = _decoded(view)
    assert nodes[f"{ROOT}/human/robot"]["visible"]["value"] is True


def test_out_of_limit_q_is_drawn_as_given_and_flagged(allegro):
    view = HandView(allegro)
    q = allegro.upper + 0.3
    result = view.update(q_human=q, q_shared=allegro.neutral())
    assert result.info["out_of_limits"] == ["human"]
    nodes, _ = _decoded(view)
    link = view.meshes[-1].link
    np.testing.assert_allclose(_matrix(nodes[f"{ROOT}/human/robot/{link}"]["set_transform"]),
                               allegro.fk(q, [link])[link], atol=1e-12)  # fmt: skip


def test_bad_inputs_raise_with_the_expected_shape(allegro):
    view = HandView(allegro)
    with pytest.raises(InvalidViewInputError, match=r"\(16,\) joints of allegro_right"):
        view.update(q_human=np.zeros(15))
    with pytest.raises(InvalidViewInputError, match=r"\(21, 3\)"):
        view.update(q_human=allegro.neutral(), keypoints=np.zeros((20, 3)))
    with pytest.raises(InvalidViewInputError, match="None when the hand is not detected"):
        view.update(keypoints=np.full((21, 3), np.nan))
    with pytest.raises(InvalidViewInputError, match="4x4"):
        view.update(q_human=allegro.neutral(), T_world_wrist=np.eye(3))
    with pytest.raises(InvalidViewInputError, match="SceneObject"):
        view.update(objects=[("cube", "box")])
    with pytest.raises(InvalidViewInputError, match="drawn objects"):
        view.remove_object("nothing")


def test_skeleton_follows_keypoints_where_the_retargeter_aims_them(allegro, human_hand):
    from dexshare.retarget.hand import hand_correspondence, keypoints_in_robot

    view = HandView(allegro)
    kp = _kp(human_hand)
    T = _pose([0.2, 0.1, -0.1], (0.3, 0.0, 0.5))
    view.update(q_human=allegro.neutral(), q_shared=allegro.neutral(), keypoints=kp, T_world_wrist=T)
    T_root = T @ np.linalg.inv(allegro.fk(allegro.neutral())[allegro.config.wrist_frame])
    pts = keypoints_in_robot(hand_correspondence(allegro, allegro.config.scaling), kp)
    expected = pts @ T_root[:3, :3].T + T_root[:3, 3]
    tpl = _skeleton_template(view.config)
    vertices, faces, colors = _skeleton_mesh(tpl, expected)
    n = len(tpl["sphere_v"])
    centres = vertices[: 21 * n].reshape(21, n, 3).mean(axis=1)
    np.testing.assert_allclose(centres, expected, atol=1e-9)
    assert faces.max() < len(vertices) and colors.shape == vertices.shape
    nodes, _ = _decoded(view)
    geometry = nodes[f"{ROOT}/human/skeleton_live"]["set_object"]["object"]["geometries"][0]
    sent = np.frombuffer(geometry["data"]["attributes"]["position"]["array"].data, dtype=np.float32)
    np.testing.assert_allclose(sent.reshape(-1, 3), vertices, atol=1e-6)  # interleaved xyz


def test_objects_drawn_and_stale_ones_flagged(allegro):
    view = HandView(allegro)
    cube = SceneObject("cube", "box", (0.05, 0.05, 0.05), _pose([0.1, 0.0, 0.0]))
    can = SceneObject("can", "cylinder", (0.03, 0.1), _pose([0.2, 0.0, 0.0]))
    first = view.update(q_shared=allegro.neutral(), objects={"cube": cube, "can": can})
    assert first.info["stale_objects"] == []
    second = view.update(q_shared=allegro.neutral(), objects=[cube.at(_pose([0.1, 0.1, 0.0]))])
    assert second.info["stale_objects"] == ["can"]
    nodes, _ = _decoded(view)
    np.testing.assert_allclose(_matrix(nodes[f"{ROOT}/shared/objects/cube"]["set_transform"])[:3, 3], [0.1, 0.1, 0])
    can_T = _matrix(nodes[f"{ROOT}/shared/objects/can"]["set_transform"])
    np.testing.assert_allclose(can_T[:3, 1], [0, 0, 1], atol=1e-12)  # meshcat's cylinder axis (y) on the object's z
    view.remove_object("can")
    nodes, _ = _decoded(view)
    assert f"{ROOT}/shared/objects/can" not in nodes


# ---------------------------------------------------------------------------------------------- recordings, pages
def test_record_keys_every_frame(allegro, human_hand):
    view = HandView(allegro)
    episode = synthetic_grasp_episode(allegro, n_frames=12, gamma=0.5)
    frames = list(episode.frames)
    frames[4] = ViewFrame(frames[4].q_human, frames[4].q_shared, None, frames[4].T_world_wrist, None, ())
    rec = view.record(frames, fps=24)
    assert rec.n_frames == 12 and rec.fps == 24 and np.isclose(rec.duration_s, 11 / 24)
    assert rec.info["hidden_frames"] == {"skeleton": [4]}
    _, animation = _decoded(view)
    clips = {a["path"]: a["clip"] for a in animation["animations"]}
    link = view.meshes[3].link
    tracks = {t["name"]: t for t in clips[f"{ROOT}/shared/robot/{link}"]["tracks"]}
    positions = [k["value"] for k in tracks[".position"]["keys"]]
    assert [k["time"] for k in tracks[".position"]["keys"]] == list(range(12))
    for i in (0, 7, 11):
        np.testing.assert_allclose(positions[i], allegro.fk(frames[i].q_shared, [link])[link][:3, 3], atol=1e-12)
    visible = [
        k["value"] for k in {t["name"]: t for t in clips[f"{ROOT}/human/skeleton"]["tracks"]}[".visible"]["keys"]
    ]
    assert visible == [True] * 4 + [False] + [True] * 7
    obj_tracks = {t["name"] for t in clips[f"{ROOT}/shared/objects/demo_cylinder"]["tracks"]}
    assert {".position", ".quaternion", ".visible"} <= obj_tracks
    assert ".scale" in {t["name"] for t in clips[f"{ROOT}/human/skeleton/bone_3"]["tracks"]}


def test_record_rejects_bad_frames(allegro):
    view = HandView(allegro)
    with pytest.raises(InvalidViewInputError, match="at least one"):
        view.record([])
    a = SceneObject("a", "box", (0.1, 0.1, 0.1))
    b = SceneObject("a", "box", (0.2, 0.1, 0.1))
    with pytest.raises(InvalidViewInputError, match="same shape, size and colour"):
        view.record([ViewFrame(objects=(a,)), ViewFrame(objects=(b,))])


def test_html_page_is_self_contained(allegro, tmp_path):
    view = HandView(allegro)
    view.record(list(synthetic_grasp_episode(allegro, n_frames=5).frames))
    path = view.to_html(tmp_path / "sub" / "page.html", caption="a <caption>")
    text = path.read_text()
    assert "MeshCat.Viewer" in text and "&lt;caption&gt;" in text
    assert not re.search(r"<script[^>]+src=", text) and "fetch(" not in text.split("MeshCat.Viewer(")[-1]
    blobs = json.loads(re.search(r"var commands = (\[.*?\]);", text, re.S).group(1))
    assert len(blobs) == len(view.sink.scene_commands())
    import base64

    assert umsgpack.unpackb(base64.b64decode(blobs[-1]))["type"] == "set_animation"  # the animation comes last


def test_render_episode_marks_missing_rows(allegro, human_hand, tmp_path):
    T = 6
    rng = np.random.default_rng(0)
    q_h = np.stack([allegro.random_q(rng) for _ in range(T)])
    q_s = q_h.copy()
    q_s[2] = np.nan
    kp = np.stack([_kp(human_hand)] * T)
    kp[5] = np.nan
    out = render_episode(allegro, q_h, q_s, kp, html=tmp_path / "ep.html", fps=10)
    assert out.path.is_file() and out.html_bytes == out.path.stat().st_size
    assert out.recording.info["hidden_frames"] == {"shared": [2], "skeleton": [5]}
    with pytest.raises(InvalidViewInputError, match=r"\(6, 16\)"):
        render_episode(allegro, q_h, q_s[:5])
    with pytest.raises(InvalidViewInputError, match="infinite"):
        render_episode(allegro, q_h, np.full_like(q_s, np.inf))


def test_offline_scene_delete_drops_a_subtree():
    from meshcat.commands import Delete, SetProperty
    from meshcat.path import Path

    scene = OfflineScene()
    scene.send_transform("/meshcat/a/b", np.eye(4))
    scene.send(SetProperty("visible", False, Path(("meshcat", "a", "c"))))
    scene.send(Delete(Path(("meshcat", "a"))))
    assert scene.scene_commands() == [] and scene.sent == 3


def test_synthetic_episode_validates_and_closes_the_hand(allegro):
    with pytest.raises(InvalidViewInputError, match=">= 2"):
        synthetic_grasp_episode(allegro, n_frames=1)
    with pytest.raises(InvalidViewInputError, match=r"\[0, 1\]"):
        synthetic_grasp_episode(allegro, gamma=1.5)
    ep = synthetic_grasp_episode(allegro, n_frames=20, gamma=0.5)
    assert "synthetic" in ep.description
    assert all(allegro.within_limits(f.q_human) and allegro.within_limits(f.q_shared) for f in ep.frames)
    closing = [float(np.sum(f.q_shared - f.q_human)) for f in ep.frames]
    assert max(closing) > 0.5  # the assisted hand closes ahead of the human-only one


# ---------------------------------------------------------------------------------------------- CLI
def test_cli_viz_demo_synthetic_writes_a_page(tmp_path):
    page = tmp_path / "page.html"
    result = CliRunner().invoke(main, ["viz", "demo", "--synthetic", "--html", str(page), "--frames", "8", "--json"])
    assert result.exit_code == 0, result.output
    row = json.loads(result.output.strip().splitlines()[-1])
    assert row["synthetic"] is True and row["html_bytes"] == page.stat().st_size > 500_000


def test_cli_viz_demo_needs_an_output():
    result = CliRunner().invoke(main, ["viz", "demo"])
    assert result.exit_code != 0 and "--html" in result.output and "--live" in result.output


def test_cli_unknown_robot_lists_choices():
    result = CliRunner().invoke(main, ["viz", "demo", "--html", "x.html", "--robot", "nope"])
    assert result.exit_code != 0 and "allegro_right" in result.output


def test_missing_chromium_is_an_actionable_error(tmp_path, monkeypatch):
    from dexshare.viz import browser

    monkeypatch.setattr(browser, "find_chromium", lambda: None)
    page = tmp_path / "p.html"
    page.write_text("<html></html>")
    with pytest.raises(MissingDependencyError, match="apt-get install chromium"):
        browser.screenshot(page, tmp_path / "p.png")


def test_screenshot_kills_a_hung_chromium_with_its_children_and_retries(tmp_path):
    """A browser that hangs on its first run (as headless Chromium's virtual-time screenshot now and then does)."""
    import stat
    import time
    from pathlib import Path

    from PIL import Image

    from dexshare.errors import BrowserError
    from dexshare.viz import browser

    Image.new("RGB", (4, 4), (0, 200, 200)).save(tmp_path / "real.png")
    fake = tmp_path / "hangs-once"
    fake.write_text(
        "#!/bin/sh\n"
        f'n=$(cat "{tmp_path}/runs" 2>/dev/null || echo 0); echo $((n + 1)) > "{tmp_path}/runs"\n'
        f'if [ "$n" = 0 ]; then sleep 600 & echo $! > "{tmp_path}/child"; sleep 600; fi\n'
        'for a in "$@"; do case "$a" in --screenshot=*) cp "'
        + str(tmp_path)
        + '/real.png" "${a#--screenshot=}";; esac; done\n'
    )
    fake.chmod(fake.stat().st_mode | stat.S_IEXEC)
    page = tmp_path / "p.html"
    page.write_text("<html></html>")
    shot = browser.screenshot(page, tmp_path / "p.png", chromium=str(fake), timeout=4.0, attempts=2)
    assert shot.is_file() and (tmp_path / "runs").read_text().strip() == "2"
    child = int((tmp_path / "child").read_text())

    def alive(pid: int) -> bool:  # a zombie (killed, not yet reaped by its new parent) counts as dead
        try:
            return Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0] != "Z"
        except FileNotFoundError:
            return False

    deadline = time.monotonic() + 5.0
    while alive(child) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not alive(child)  # the hung run's child process was killed with it
    (tmp_path / "runs").unlink()
    with pytest.raises(BrowserError, match="1 attempts"):
        browser.screenshot(page, tmp_path / "p2.png", chromium=str(fake), timeout=1.0, attempts=1)
