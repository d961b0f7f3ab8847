"""Rendering: GL backend handling, MuJoCo views, the numpy overlay, captions and videos.

Tests that need OpenGL skip cleanly when no backend works, except where ``CI`` is set:
there a missing backend fails them (CI renders through Mesa's EGL on the CPU). A
``make_renderer`` that breaks in any other way is an error everywhere, not a skip
(``gl_available`` only reports ``RenderBackendError`` as "no GL"). Frame budgets are kept
small: CPU rendering is slow.
"""

from __future__ import annotations

import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from coverage_env.maps import OccupancyMap, load_map
from coverage_env.render import (OverlayRenderer, RenderBackendError, SceneRenderer, VideoWriter,
                                 caption, caption_bar, colormap, format_caption, gl_available, hstack,
                                 make_renderer, robot_color, write_video)
from coverage_env.sim import MultiRobotSim
from coverage_env.sim.robot import PALETTE

from conftest import IN_CI

# where CI is set the GL tests always run, so a missing backend fails them
needs_gl = pytest.mark.skipif(not IN_CI and not gl_available(),
                              reason="no OpenGL backend (EGL/OSMesa) works here")


@pytest.fixture(scope="module")
def office_sim() -> MultiRobotSim:
    return MultiRobotSim(load_map("office"), poses=[(3.0, 3.0, 0.0), (10.0, 11.0, 1.5),
                                                    (7.1, 8.0, -1.0), (12.5, 1.5, 3.0)])


# ----------------------------------------------------------------------------- backend
def test_default_backend_is_egl_unless_user_chose() -> None:
    code = "import coverage_env.sim, os; print(os.environ.get('MUJOCO_GL'))"
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         cwd=Path(__file__).resolve().parents[1], check=True).stdout.strip()
    import ctypes.util

    expected = "egl" if ctypes.util.find_library("EGL") or not ctypes.util.find_library("OSMesa") \
        else "osmesa"
    assert out == expected
    env["MUJOCO_GL"] = "glfw"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         cwd=Path(__file__).resolve().parents[1], check=True).stdout.strip()
    assert out == "glfw"                                   # the user's choice is kept


def test_osmesa_chosen_when_egl_missing() -> None:
    # Load the selector module alone (importing mujoco with a faked libOSMesa would fail).
    gl_py = Path(__file__).resolve().parents[1] / "coverage_env" / "sim" / "_gl.py"
    code = ("import ctypes.util as u; u.find_library = lambda n: None if n == 'EGL' else 'lib' + n;"
            "import importlib.util as iu, os;"
            f"s = iu.spec_from_file_location('_gl', {str(gl_py)!r}); iu.module_from_spec(s);"
            "s.loader.exec_module(iu.module_from_spec(s));"
            "print(os.environ.get('MUJOCO_GL'), os.environ.get('PYOPENGL_PLATFORM'))")
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         cwd=Path(__file__).resolve().parents[1], check=True).stdout.strip()
    assert out == "osmesa osmesa"
    # no GL library at all, head-less: rendering disabled, and importing mujoco still works
    env.pop("DISPLAY", None)
    env.pop("WAYLAND_DISPLAY", None)
    code2 = ("import ctypes.util as u; u.find_library = lambda n: None;"
             "import coverage_env.sim, mujoco, os; print(os.environ.get('MUJOCO_GL'))")
    out = subprocess.run([sys.executable, "-c", code2], env=env, capture_output=True, text=True,
                         cwd=Path(__file__).resolve().parents[1], check=True).stdout.strip()
    assert out == "disable"


def test_backend_failure_gives_clear_error(monkeypatch) -> None:
    import mujoco

    def broken(*a, **k):
        raise RuntimeError("simulated: cannot create GL context")

    monkeypatch.setattr(mujoco, "Renderer", broken)
    monkeypatch.setitem(sys.modules, "OpenGL", sys.modules.get("OpenGL", object()))
    m = mujoco.MjModel.from_xml_string("<mujoco/>")
    with pytest.raises(RenderBackendError) as e:
        make_renderer(m, 8, 8, probe_on_error=False)
    msg = str(e.value)
    assert "simulated: cannot create GL context" in msg
    assert "MUJOCO_GL=egl" in msg and "MUJOCO_GL=osmesa" in msg and "MUJOCO_GL=glfw" in msg
    assert "libEGL" in msg


def test_a_gl_backend_works_where_ci_is_set() -> None:
    """CI must render: no backend is a failure there (elsewhere a skip, said once here)."""
    if not IN_CI and not gl_available():
        pytest.skip("no OpenGL backend (EGL/OSMesa) works here")
    import mujoco

    m = mujoco.MjModel.from_xml_string(
        "<mujoco><visual><headlight ambient='1 1 1'/></visual><worldbody><camera name='c' "
        "pos='0 0 3'/><geom type='box' size='.5 .5 .5' rgba='1 1 1 1'/></worldbody></mujoco>")
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    r = make_renderer(m, 16, 16, probe_on_error=IN_CI)   # raises RenderBackendError
    try:
        r.update_scene(d, camera="c")
        img = r.render()
    finally:
        r.close()
    assert img.shape == (16, 16, 3)
    assert img[8, 8].min() > 200 and img[0, 0].max() < 100   # the white box, on black
    assert gl_available()


def test_gl_available_does_not_hide_a_broken_make_renderer(monkeypatch) -> None:
    """Only "no backend" reads as no GL; any other failure of make_renderer propagates."""
    from coverage_env.render import backend

    def broken(*a, **k):
        raise TypeError("simulated bug in make_renderer")

    monkeypatch.setattr(backend, "make_renderer", broken)
    monkeypatch.setattr(backend, "_AVAILABLE", None)
    with pytest.raises(TypeError, match="simulated bug"):
        backend.gl_available()

    def no_backend(*a, **k):
        raise RenderBackendError("simulated: no backend")

    monkeypatch.setattr(backend, "make_renderer", no_backend)
    monkeypatch.setattr(backend, "_AVAILABLE", None)
    assert backend.gl_available() is False


# ----------------------------------------------------------------------------- MuJoCo views
def _topdown_pixel(sim: MultiRobotSim, xy, size: int) -> tuple[int, int]:
    m = sim.model
    cam = sim.scene.topdown_camera
    span = m.cam_fovy[cam]                      # orthographic: visible height in metres
    cx, cy = m.cam_pos[cam][:2]
    col = size / 2 + (xy[0] - cx) / span * size
    row = size / 2 - (xy[1] - cy) / span * size
    return int(row), int(col)


@needs_gl
def test_topdown_shows_walls_floor_and_markers(office_sim) -> None:
    size = 240
    with SceneRenderer(office_sim.model, size, size) as r:
        img = r.topdown(office_sim.data)
        assert img.shape == (size, size, 3) and img.dtype == np.uint8
        # robot markers sit where the robots are, in the robots' colours
        for k, (x, y, yaw) in enumerate(office_sim.poses()):
            rad = office_sim.model.geom(f"robot_{k}/marker_disc").size[0]
            back = (x - 0.6 * rad * np.cos(yaw), y - 0.6 * rad * np.sin(yaw))  # disc, not tick
            row, col = _topdown_pixel(office_sim, back, size)
            px = img[row, col].astype(int)
            rgb = np.array(PALETTE[k][:3]) * 255
            channel = int(np.argmax(rgb))
            assert px[channel] == px.max() and px.max() - px.min() > 40, (k, px)
        # a wall cell and a floor cell, away from robots
        floor = img[_topdown_pixel(office_sim, (4.0, 10.0), size)].astype(int)
        wall = img[_topdown_pixel(office_sim, (0.05, 8.0), size)].astype(int)
        assert floor.mean() > wall.mean() + 40
        # rendering again without any change gives the same frame
        assert np.array_equal(img, r.topdown(office_sim.data))


@needs_gl
def test_chase_views_follow_each_robot(office_sim) -> None:
    with SceneRenderer(office_sim.model, 96, 128) as r:
        a = r.chase(office_sim.data, 0)
        b = r.chase(office_sim.data, 1)
        assert a.shape == (96, 128, 3)
        assert np.abs(a.astype(int) - b.astype(int)).mean() > 2   # different viewpoints
        # the robot is in the lower-middle of its own chase view: dark chassis pixels
        centre = a[48:80, 48:80].astype(int).mean(axis=2)
        assert centre.min() < 90
        with pytest.raises(ValueError):
            r.chase(office_sim.data, 9)


@needs_gl
def test_topdown_frames_change_as_robots_move() -> None:
    sim = MultiRobotSim(load_map("lshape"), poses=[(2.0, 1.2, 0.0)])
    with SceneRenderer(sim.model, 120, 120) as r:
        a = r.topdown(sim.data).copy()
        for _ in range(20):
            sim.step([[0.5, 0.0]])
        b = r.topdown(sim.data)
    assert (np.abs(a.astype(int) - b.astype(int)).sum(axis=2) > 30).sum() > 10


# ----------------------------------------------------------------------------- overlay
@pytest.fixture(scope="module")
def room() -> OccupancyMap:
    f = np.ones((100, 50), bool)          # 10 m x 5 m at 0.1 m
    f[0, :] = f[-1, :] = f[:, 0] = f[:, -1] = False
    f[40:60, 20:30] = False               # a block in the middle
    return OccupancyMap(f, 0.1, (0.0, 0.0, 0.0), name="room")


def test_overlay_base_layout(room) -> None:
    ov = OverlayRenderer(room, size=200)
    img = ov.draw()
    assert img.shape == (200, 200, 3) and img.dtype == np.uint8
    # 10 m wide -> 20 px per metre; 5 m tall -> letterboxed, 50 px white margin top and bottom
    assert ov.scale == pytest.approx(20.0)
    assert (img[:45] == 255).all() and (img[-45:] == 255).all()
    col, row = ov.world_to_pixel([5.0, 2.5])
    assert (col, row) == pytest.approx((100.0, 100.0))
    assert img[100, 100].mean() < 100            # the block (obstacle) is dark
    assert img[100, 40].mean() > 200             # free floor is light
    assert img[51, 100].mean() < 100             # top wall row (y 4.90-5.00 m) -> pixel row 51
    assert img[52, 100].mean() > 200             # just below it: free


def test_overlay_field_owner_robots_tracks(room) -> None:
    grid = room.resample(0.5)                    # planning grid 20 x 10
    ov = OverlayRenderer(room, size=200, grid=grid)
    field = np.tile(np.linspace(0.0, 1.0, grid.shape[0])[:, None], (1, grid.shape[1]))
    owner = np.where(np.arange(grid.shape[0])[:, None] < 10, 0, 1) * np.ones(grid.shape, int)
    owner[~grid.free] = -1
    img = ov.draw(field=field, field_range=(0.0, 1.0))
    left, right = img[130, 3].astype(int), img[130, 196].astype(int)   # grid columns 0 and 19
    assert np.array_equal(left, colormap([0.0], 0.0, 1.0)[0])  # low end of the colour map
    assert np.array_equal(right, colormap([1.0], 0.0, 1.0)[0])  # high end
    mid = img[130, 100].astype(int)                           # x = 5.0 m: grid column 10
    assert np.array_equal(mid, colormap([10 / 19], 0.0, 1.0)[0])
    # boundaries between owners: a dark column at x = 5 m (pixel col 100)
    img = ov.draw(owner=owner)
    dark = img[60:140, 98:102].mean(axis=2) < 60
    assert dark.any(axis=1).sum() > 40           # along the boundary (except the block)
    tint0, tint1 = img[130, 20].astype(int), img[130, 180].astype(int)
    assert np.abs(tint0 - tint1).max() > 30      # regions tinted by owner colour
    # robots and trajectories in robot colours
    poses = np.array([[2.0, 1.0, 0.0], [8.0, 3.5, np.pi / 2]])
    track = [np.column_stack([np.linspace(1, 2, 20), np.full(20, 1.0)]),
             np.column_stack([np.full(20, 8.0), np.linspace(2, 3.5, 20)])]
    img = ov.draw(poses=poses, trajectories=track, radii=[1.0, 0.5])
    for k, (x, y, yaw) in enumerate(poses):
        c, r = ov.world_to_pixel([x - 0.1 * np.cos(yaw), y - 0.1 * np.sin(yaw)]).astype(int)
        assert np.array_equal(img[r, c], robot_color(k))      # the disc, behind the heading tick
        c, r = ov.world_to_pixel([x + 0.25 * np.cos(yaw), y + 0.25 * np.sin(yaw)]).astype(int)
        assert np.array_equal(img[r, c], (0, 0, 0))           # the heading tick points ahead
    c, r = ov.world_to_pixel([1.3, 1.0]).astype(int)            # on robot 0's track
    assert np.array_equal(img[r, c], robot_color(0))
    c, r = ov.world_to_pixel([2.0 + 1.0, 1.0]).astype(int)      # on its footprint circle
    assert np.abs(img[r - 1:r + 2, c - 1:c + 2].astype(int) - robot_color(0)).sum(axis=2).min() == 0


def test_overlay_rotated_map_and_nan_field() -> None:
    f = np.ones((40, 20), bool)
    m = OccupancyMap(f, 0.1, (5.0, 5.0, np.pi / 2))
    ov = OverlayRenderer(m, size=80)
    # the world point at local (1, 0.5) is drawn where local (1, 0.5) is, whatever the yaw
    w = m.local_to_world([1.0, 0.5])
    assert ov.world_to_pixel(w) == pytest.approx((20.0, 80 - 20 - 10.0))
    field = np.full(m.shape, np.nan)
    assert np.array_equal(ov.draw(field=field), ov.base())
    with pytest.raises(ValueError):
        ov.draw(field=np.zeros((3, 3)))
    with pytest.raises(ValueError):
        OverlayRenderer(m, grid=OccupancyMap(f, 0.1, (0.0, 0.0, 0.0)))


def test_captions(room) -> None:
    text = format_caption(step=12, H=0.5312, explored=0.4)
    assert text == "step 12  H 0.5312  explored 40.0%"
    assert format_caption(explored=1.0, robots=4) == "explored 100.0%  robots 4"
    img = np.full((40, 160, 3), 200, np.uint8)
    out = caption(img, text)
    assert (img == 200).all()                    # copy by default
    band = out[:16, :120]
    assert (band < 100).any() and (band > 230).any()     # dark box with white text
    assert (out[20:] == 200).all()
    ov = OverlayRenderer(room, size=120)
    assert not np.array_equal(ov.draw(caption="step 1"), ov.draw(caption="step 2"))


def test_hstack() -> None:
    a = np.zeros((10, 4, 3), np.uint8)
    b = np.ones((6, 5, 3), np.uint8)
    out = hstack([a, b], gap=3)
    assert out.shape == (10, 12, 3) and (out[:, 4:7] == 255).all() and (out[6:, 7:] == 255).all()


# ----------------------------------------------------------------------------- video
def _frames(n: int = 5, h: int = 50, w: int = 70) -> list[np.ndarray]:
    out = []
    for k in range(n):
        f = np.zeros((h, w, 3), np.uint8)
        f[:, : (k + 1) * 10] = (200, 30, 30)
        out.append(f)
    return out


def test_mp4_writer_round_trip(tmp_path: Path) -> None:
    import imageio.v3 as iio3

    path = write_video(tmp_path / "v.mp4", _frames(), fps=5)
    assert path.suffix == ".mp4" and path.stat().st_size > 0
    frames = iio3.imread(str(path))
    assert len(frames) == 5
    assert frames[0].shape == (64, 80, 3)         # padded up to macro blocks of 16
    assert frames[4][:50, :50, 0].mean() > 150 and frames[0][:50, 30:60].mean() < 40


def test_gif_fallback_when_ffmpeg_fails(tmp_path: Path, monkeypatch) -> None:
    import imageio.v2 as iio

    def no_ffmpeg(*a, **k):
        raise RuntimeError("simulated: no ffmpeg")

    monkeypatch.setattr(iio, "get_writer", no_ffmpeg)
    with pytest.warns(RuntimeWarning, match="GIF"):
        vw = VideoWriter(tmp_path / "v.mp4", fps=5)
    for f in _frames(3):
        vw.append(f)
    path = vw.close()
    monkeypatch.undo()
    assert path == tmp_path / "v.gif" and vw.fallback_reason and "no ffmpeg" in vw.fallback_reason
    frames = iio.mimread(str(path))
    assert len(frames) == 3 and frames[0].shape[:2] == (50, 70)


def test_video_rejects_bad_frames(tmp_path: Path) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with VideoWriter(tmp_path / "x.gif") as vw:
            vw.append(_frames(1)[0])
            with pytest.raises(ValueError):
                vw.append(np.zeros((10, 10, 3), np.uint8))      # size changed
            with pytest.raises(ValueError):
                vw.append(np.zeros((50, 70), np.uint8))         # not RGB


@needs_gl
def test_record_short_episode(tmp_path: Path) -> None:
    """End to end: MuJoCo top-down + overlay side by side, captioned, to MP4."""
    sim = MultiRobotSim(load_map("lshape"), n_robots=3, seed=2)
    ov = OverlayRenderer(sim.map, size=96)
    tracks = [[] for _ in range(3)]
    with SceneRenderer(sim.model, 96, 96) as r, VideoWriter(tmp_path / "ep.mp4", fps=10) as vw:
        for k in range(6):
            sim.step(np.tile([0.4, 0.5], (3, 1)))
            for i, p in enumerate(sim.poses()):
                tracks[i].append(p[:2])
            frame = hstack([r.topdown(sim.data),
                            ov.draw(poses=sim.poses(), trajectories=[np.array(t) for t in tracks])])
            vw.append(caption(frame, format_caption(step=k, explored=k / 10)))
    assert vw.path.exists() and vw.frames == 6


@needs_gl
def test_demo_records_and_explores(tmp_path: Path) -> None:
    """The demo's frames are the MuJoCo view beside the overlay (64 + 2 + 64 px wide)."""
    import imageio.v2 as iio

    from coverage_env.render.demo import record

    path, explored = record("lshape", n_robots=2, steps=4, size=64, out=tmp_path / "d.gif")
    assert path.exists() and 0.01 < explored < 1.0
    frames = iio.mimread(str(path))
    assert len(frames) == 4 and frames[0].shape[:2] == (64, 130)
    left = frames[-1][:, :64, :3].astype(int)
    assert left.std() > 10                                   # a rendered scene, not a blank


def test_demo_without_mujoco_only_when_asked(tmp_path: Path, monkeypatch) -> None:
    """``mujoco_view=False`` gives the overlay alone; without a GL backend the default is
    an error naming the backends, never a video that silently lacks the MuJoCo half."""
    import imageio.v2 as iio

    from coverage_env.render import demo, mujoco_view

    path, _ = demo.record("lshape", n_robots=2, steps=2, size=64, out=tmp_path / "o.gif",
                          mujoco_view=False)
    assert iio.mimread(str(path))[0].shape[:2] == (64, 64)

    def no_backend(*a, **k):
        raise RenderBackendError("simulated: no OpenGL backend")

    monkeypatch.setattr(mujoco_view, "make_renderer", no_backend)
    with pytest.raises(RenderBackendError, match="simulated"):
        demo.record("lshape", n_robots=2, steps=2, size=64, out=tmp_path / "x.gif")
    assert not (tmp_path / "x.gif").exists() and not (tmp_path / "x.mp4").exists()


def test_overlay_tints_each_cell_and_draws_contrasting_boundaries():
    """Over a field, each robot's cell takes its colour (so whose is whose reads at a glance);
    boundaries are black over light pixels and white over dark ones."""
    m = load_map("lshape")
    g = m.resample(0.1)
    ov = OverlayRenderer(m, 200, grid=g)
    left = (np.arange(g.shape[0]) < g.shape[0] // 2)[:, None] * np.ones(g.shape, bool)
    owner = np.where(g.free, np.where(left, 0, 1), -1)
    for value, want in ((0.0, 0), (1.0, 255)):      # explored (light) and unexplored (dark)
        field = np.full(g.shape, value)
        plain = ov.draw(field=field, field_range=(0, 1), cmap="entropy")
        tinted = ov.draw(field=field, field_range=(0, 1), cmap="entropy", owner=owner)
        changed = np.any(plain != tinted, axis=2)
        assert changed.mean() > 0.3                  # the cells are tinted
        a, b = tinted[15, 30].astype(int), tinted[15, 170].astype(int)
        assert np.abs(a - b).sum() > 60              # two robots, two colours
        col = tinted[15, 90:111]                     # the boundary crosses this row
        assert (col == want).all(axis=1).any()


def test_exploration_overlay_draws_the_belief_not_the_true_walls():
    import coverage_env

    env = coverage_env.parallel_env("office_exploration", render_size=160)
    env.reset(seed=0)
    img = env.overlay()
    dark = (img == np.array([58, 60, 68], np.uint8)).all(axis=2)
    believed = env._occ32 > env.scenario.occupied_threshold   # the first scan's wall hits
    truth = (env._overlay.draw() == np.array([58, 60, 68], np.uint8)).all(axis=2)
    assert 0 < believed.sum() < 100
    assert 0 < dark.sum() < truth.sum() / 20        # the few walls seen, not the building


def test_caption_bar_covers_nothing_of_the_picture():
    img = np.random.default_rng(0).integers(0, 255, (120, 400, 3), dtype=np.uint8)
    out = caption_bar(img, "step 3  H 1.5\nsecond line")
    bar = out.shape[0] - img.shape[0]
    assert bar >= 2 * 14 and np.array_equal(out[bar:], img)
    assert (out[:bar] > 200).any()                  # white text on the bar
