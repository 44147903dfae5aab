"""Meshcat scenes: recorded commands, the self-contained page, rendering in headless Chromium,
and a live server."""

import os
import re
import shutil
import subprocess
import tempfile
import urllib.request
from pathlib import Path

import numpy as np
import pytest
import umsgpack

from ft_ompl.viz.content import load_view
from ft_ompl.viz.meshcat_scene import RecordingWindow, build_scene, serve, write_html

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
# CI (.ci/run) installs chromium and sets this, so there the test fails rather than skips.
REQUIRED = bool(os.environ.get("FT_OMPL_REQUIRE_CHROMIUM"))


def _scene(content, **kw):
    import meshcat

    window = RecordingWindow()
    info = build_scene(meshcat.Visualizer(window=window), content, **kw)
    return [umsgpack.unpackb(c) for c in window.commands()], info


def test_scene_commands_for_a_certified_plan(viz_plans):
    content = load_view(viz_plans["files"]["surface"], failure=(0.5, 1))
    commands, info = _scene(content)
    paths = {c["path"] for c in commands if c["type"] == "set_object"}
    n = content.robot.n
    for expected in ["/meshcat/workspace/robot/j1/joint",
                     "/meshcat/workspace/obstacles/o0", "/meshcat/workspace/markers/start/ball",
                     "/meshcat/workspace/traces/nominal/line", "/meshcat/workspace/traces/recovery/line",
                     "/meshcat/joint_space/surface/window/line", "/meshcat/joint_space/surface/web",
                     "/meshcat/joint_space/surface/theta_s", "/meshcat/joint_space/hyperplanes/q1",
                     "/meshcat/joint_space/hyperplanes/locked", "/meshcat/joint_space/manifolds/start/m0/line"]:
        assert expected in paths, expected
    assert len([p for p in paths if p.startswith("/meshcat/workspace/obstacles/")]) == len(content.scenario.obstacles)
    # Capsules: a cylinder and two spheres per link, in the frame of the link's joint.
    for c, cap in enumerate(content.robot.capsules):
        link = f"/meshcat/workspace/robot/j{cap.a}/link{c}"
        assert {f"{link}/cylinder", f"{link}/start", f"{link}/end"} <= paths
    # The animation comes last: every joint frame of the robot, the cursor, and the locked-joint
    # highlight, hidden (scale ~0) before the failure frame and shown after it.
    anim = commands[-1]
    assert anim["type"] == "set_animation"
    tracks = {a["path"]: a["clip"]["tracks"] for a in anim["animations"]}
    for k in range(1, n + 1):
        assert f"/meshcat/workspace/robot/j{k}" in tracks
    assert "/meshcat/joint_space/cursor" in tracks
    scale = tracks["/meshcat/workspace/robot/j2/locked"][0]
    assert scale["name"] == ".scale"
    keys = [(k["time"], k["value"][0]) for k in scale["keys"]]
    fail = keys[2][0]
    assert keys[0] == (0, 1e-4) and keys[1] == (fail - 1, 1e-4) and keys[2][1] == 1.0
    assert 0 < fail < info.frames
    # At the failure frame the robot is at the failure configuration (the cursor's position is
    # in the joint-space node's frame: radians of the projected joints).
    pos = {k["time"]: k["value"] for k in tracks["/meshcat/joint_space/cursor"][0]["keys"]}
    q = content.failure.configuration[list(content.joints)]
    assert np.array(pos[fail]) == pytest.approx(q, abs=1e-6)
    assert np.array(pos[0]) == pytest.approx(content.path[0][list(content.joints)], abs=1e-6)


def test_scene_of_a_scenario_has_no_animation(viz_plans):
    commands, info = _scene(load_view(viz_plans["files"]["pa10_scenario"]))
    assert all(c["type"] != "set_animation" for c in commands)
    paths = {c["path"] for c in commands}
    assert "/meshcat/workspace/markers/goal/triad" in paths  # pose task: orientation triads
    assert "/meshcat/workspace/ghosts/start/j7/link9/start" in paths  # the PA-10's tool rod, on joint 7
    assert info.frames == 0


def test_urdf_meshes_are_drawn_when_asked(tmp_path):
    f = tmp_path / "panda.toml"
    f.write_text('name = "panda-view"\n[robot]\nmodel = "panda"\n'
                 '[task.start]\nposition = [0.5, 0.2, 0.4]\norientation_rpy_deg = [180, 0, 0]\n'
                 '[task.goal]\nposition = [0.45, -0.3, 0.35]\norientation_rpy_deg = [180, 0, 0]\n')
    content = load_view(f)
    commands, info = _scene(content, meshes="collision")
    meshes = [c for c in commands if c["type"] == "set_object" and "/meshes/" in c["path"]]
    assert info.meshes == "collision" and len(meshes) >= 8
    commands, info = _scene(content, meshes="none")
    assert info.meshes is None and not any("/meshes/" in c["path"] for c in commands)


def test_html_is_self_contained(viz_plans, tmp_path):
    out = tmp_path / "view.html"
    info = write_html(load_view(viz_plans["files"]["surface"]), out)
    page = out.read_text()
    assert 0.8e6 < len(page) < 5e6
    # The page is meshcat's viewer code inlined in one <script>, then our own: nothing is loaded
    # from anywhere (no src, no link, no fetch, no URL) and the scene is inline base64 msgpack.
    scripts = re.findall(r"<script>(.*?)</script>", page, flags=re.S)
    assert len(scripts) == 2 and "MeshCat" in scripts[0] and len(scripts[0]) > 0.8e6
    rest = page.replace(scripts[0], "")
    assert not re.search(r"\bsrc=|<link|fetch\(|https?://|XMLHttpRequest|WebSocket", rest)
    assert "new MeshCat.Viewer" in scripts[1] and "handle_command_bytearray" in scripts[1]
    assert info.title in rest


def _screenshot(page: Path, size=(640, 400)) -> np.ndarray:
    """Screenshot (H, W, 3) of an HTML file in headless Chromium (software WebGL)."""
    from PIL import Image

    with tempfile.TemporaryDirectory(prefix="ft_ompl_chromium_") as d:
        shot = Path(d) / "shot.png"
        subprocess.run(
            [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader", "--disable-quic",
             "--no-first-run", "--disable-background-networking", "--disable-component-update", "--disable-sync",
             f"--user-data-dir={Path(d) / 'profile'}", f"--screenshot={shot}", f"--window-size={size[0]},{size[1]}",
             "--virtual-time-budget=1500", page.resolve().as_uri()],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=120, check=False)
        assert shot.is_file(), "chromium wrote no screenshot"
        return np.asarray(Image.open(shot).convert("RGB")).astype(int)


def _scene_fraction(img: np.ndarray) -> float:
    """Share of pixels that are not background: the background is a vertical gradient, so a
    pixel is background when it is close to its row's median colour."""
    img = img[30:]  # below meshcat's "Open Controls" bar
    median = np.median(img, axis=1, keepdims=True)
    return float((np.abs(img - median).sum(axis=2) > 40).mean())


def _blank_page(path: Path) -> Path:
    """The same page with an empty scene (our background, no grid): what a broken export shows."""
    import base64

    import meshcat

    from ft_ompl.viz.meshcat_scene import _PAGE, _viewer_js

    window = RecordingWindow()
    vis = meshcat.Visualizer(window=window)
    vis["/Background"].set_property("top_color", [0.97, 0.97, 0.98])
    vis["/Background"].set_property("bottom_color", [0.80, 0.83, 0.88])
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
    commands = ",".join(f'"{base64.b64encode(c).decode()}"' for c in window.commands())
    path.write_text(_PAGE.format(title="blank", legend="", viewer_js=_viewer_js(), commands=commands))
    return path


@pytest.mark.skipif(CHROMIUM is None and not REQUIRED,
                    reason="chromium is not installed (Debian: apt-get install chromium; .ci/run installs it)")
def test_html_renders_in_headless_chromium(viz_plans, tmp_path):
    assert CHROMIUM is not None, "FT_OMPL_REQUIRE_CHROMIUM is set but chromium is not on PATH"
    shots = {}
    for name in ("surface", "rrtconnect", "pa10_scenario"):
        page = tmp_path / f"{name}.html"
        write_html(load_view(viz_plans["files"][name]), page, legend=False)  # the export as written, animation playing
        shots[name] = _screenshot(page)
    blank = _screenshot(_blank_page(tmp_path / "blank.html"))
    assert shots["surface"].shape == (400, 640, 3)
    fractions = {name: _scene_fraction(img) for name, img in shots.items()}
    assert _scene_fraction(blank) < 0.002  # the measure sees nothing on an empty scene
    assert min(fractions.values()) > 0.01, fractions  # each page shows its scene
    diff = float((np.abs(shots["surface"] - shots["rrtconnect"]).sum(axis=2) > 40).mean())
    assert diff > 0.01, diff  # two different plans give different pictures
    print(f"scene pixel fractions {fractions}, blank {_scene_fraction(blank):.4f}; "
          f"surface vs rrtconnect differ in {diff:.3f} of the pixels")


def test_live_server_serves_the_scene(viz_plans):
    vis, url, info = serve(load_view(viz_plans["files"]["rrtconnect"]))
    proc = vis.window.server_proc
    try:
        assert url.startswith("http://127.0.0.1:")
        with urllib.request.urlopen(url, timeout=10) as r:
            assert b"MeshCat" in r.read()
        assert info.frames > 0
    finally:
        proc.kill()
        proc.wait(timeout=10)


def test_every_obstacle_kind_is_drawn(tmp_path):
    f = tmp_path / "kinds.toml"
    f.write_text('name = "kinds"\n[robot]\nmodel = "planar"\nlinks = [100, 100, 100]\n'
                 '[task]\nstart = [200, 0]\ngoal = [100, 50]\n'
                 '[[obstacles]]\ncenter = [0, 200]\nradius = 20\n'
                 '[[obstacles]]\ntype = "box"\ncenter = [-150, -100]\nsize = [40, 20]\nyaw_deg = 30\n'
                 '[[obstacles]]\ntype = "capsule"\np0 = [-200, 100]\np1 = [-150, 150]\nradius = 10\n')
    content = load_view(f)
    commands, _ = _scene(content)
    objects = {c["path"]: c["object"] for c in commands if c["type"] == "set_object"}
    transforms = {c["path"]: np.array(c["matrix"]).reshape(4, 4).T for c in commands if c["type"] == "set_transform"}
    disk = objects["/meshcat/workspace/obstacles/o0"]["geometries"][0]
    assert disk["type"] == "CylinderGeometry" and disk["radiusTop"] == 20  # a disk: a flat cylinder
    assert transforms["/meshcat/workspace/obstacles/o0"][:3, 3] == pytest.approx([0, 200, 0])
    box = objects["/meshcat/workspace/obstacles/o1"]["geometries"][0]
    assert box["type"] == "BoxGeometry" and (box["width"], box["height"]) == (40, 20)
    yaw = transforms["/meshcat/workspace/obstacles/o1"][:3, :3]
    assert yaw[:2, 0] == pytest.approx([np.cos(np.radians(30)), np.sin(np.radians(30))])
    # Capsule: its frame's +Y runs from p0 to p1, a cylinder of the segment's length and 2 spheres.
    T = transforms["/meshcat/workspace/obstacles/o2"]
    assert T[:3, 3] == pytest.approx([-200, 100, 0]) and T[:3, 1] == pytest.approx(np.array([1, 1, 0]) / np.sqrt(2))
    cyl = objects["/meshcat/workspace/obstacles/o2/cylinder"]["geometries"][0]
    assert cyl["height"] == pytest.approx(50 * np.sqrt(2)) and cyl["radiusTop"] == 10
    assert {"/meshcat/workspace/obstacles/o2/start", "/meshcat/workspace/obstacles/o2/end"} <= set(objects)


@pytest.mark.parametrize("name", ["pa10_scenario", "scenario"])
def test_capsules_sit_on_the_chain_points(viz_plans, name):
    """Joint frame × link frame puts each capsule's ends on the robot's chain points (model units)."""
    content = load_view(viz_plans["files"][name])
    commands, _ = _scene(content)
    transforms = {c["path"]: np.array(c["matrix"]).reshape(4, 4).T for c in commands if c["type"] == "set_transform"}
    objects = {c["path"]: c["object"] for c in commands if c["type"] == "set_object"}
    robot = content.robot
    seg = robot.capsule_segments_at(content.start_config)
    for c, cap in enumerate(robot.capsules):
        base = f"/meshcat/workspace/ghosts/start/j{cap.a}"
        T = transforms.get(base, np.eye(4)) @ transforms[f"{base}/link{c}"]
        cylinder = objects.get(f"{base}/link{c}/cylinder")  # none for a ball (a zero-length capsule)
        length = cylinder["geometries"][0]["height"] if cylinder else 0.0
        assert (T @ [0, 0, 0, 1])[:3] == pytest.approx(seg[c, 0], abs=1e-9)
        assert (T @ [0, length, 0, 1])[:3] == pytest.approx(seg[c, 1], abs=1e-9)
