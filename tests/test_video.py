"""Stills and videos with mujoco.Renderer offscreen, the headless GL choice, replay and view.

These tests render for real. Where headless OpenGL is missing they skip, naming the Debian
packages (tests/gl.py; `make test` installs them through scripts/system-deps when it can);
under CI (CI=true) they fail instead of skipping.
"""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import imageio.v3 as iio
import mujoco
import numpy as np
import pytest

from evobots import _gl, cli
from evobots.config import build_config
from evobots.genomes import RealSpace
from evobots.problem import Champion, Environment, EvalResult
from evobots.registry import ENVIRONMENTS
from evobots.report.video import champion_media, iter_frames, open_renderer, render_video
from evobots.runs import RunLoop
from evobots.sim.plan import BodyPlan, Geom, Link
from evobots.sim.replay import Replay
from evobots.sim.terrain import Terrain

from . import gl
from .conftest import ROOT

# A box thrown along +x over a floor: simulated here in MuJoCo from this MJCF, recorded as
# engine-neutral link poses and drawn from BOX_PLAN, as a replay from any engine is.
BOX_XML = """
<mujoco>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1=".2 .3 .4" rgb2=".35 .45 .55"
             width="128" height="128"/>
    <material name="grid" texture="grid" texrepeat="10 10"/>
  </asset>
  <worldbody>
    <light pos="0 -1 3" dir="0 .3 -1" cutoff="70"/>
    <geom type="plane" size="6 6 .1" material="grid"/>
    <body name="box" pos="0 0 .6">
      <freejoint/>
      <geom type="box" size=".1 .1 .1" rgba=".9 .15 .1 1" mass="1"/>
    </body>
  </worldbody>
</mujoco>
"""
W, H = 160, 120
BOX_PLAN = BodyPlan("box", (Link("box", 1.0, (Geom("box", (0.1, 0.1, 0.1),
                                                   rgba=(0.9, 0.15, 0.1, 1.0)),)),))


def box_replay(seconds: float = 0.8, vx: float = 2.0, fps: int = 30,
               track: str | None = "box") -> Replay:
    """Simulate the thrown box and record its pose ``fps`` times a second."""
    model = mujoco.MjModel.from_xml_string(BOX_XML)
    data = mujoco.MjData(model)
    data.qvel[0] = vx
    per_frame = max(1, round(1.0 / (fps * model.opt.timestep)))
    pos, quat = [], []
    for _ in range(max(1, round(seconds * fps))):
        mujoco.mj_kinematics(model, data)
        pos.append(data.xpos[1:].copy())
        quat.append(data.xquat[1:].copy())
        mujoco.mj_step(model, data, nstep=per_frame)
    return Replay(BOX_PLAN, Terrain("flat", floor_size=12.0), np.array(pos), np.array(quat),
                  fps=fps, track_body=track)


def red_centroid(image: np.ndarray) -> np.ndarray | None:
    """Pixel centre (x, y) of the red box, or None when it is out of the picture."""
    rgb = image.astype(int)
    red = (rgb[..., 0] > 100) & (rgb[..., 0] > 2 * rgb[..., 1]) & (rgb[..., 0] > 2 * rgb[..., 2])
    if red.sum() < 10:
        return None
    ys, xs = np.nonzero(red)
    return np.array([xs.mean(), ys.mean()])


# ------------------------------------------------------------------------- media files
def test_champion_media_writes_a_still_and_a_playable_video(tmp_path):
    gl.require()
    replay = box_replay()
    paths = champion_media(replay, tmp_path, quiet=True, width=W, height=H)
    assert paths == [tmp_path / "champion.png", tmp_path / "champion.mp4"]

    still = iio.imread(paths[0])
    assert still.shape == (H, W, 3)
    assert still.mean() > 30, "the still is (nearly) black"
    assert red_centroid(still) is not None, "the box is not in the still"

    frames = iio.imread(paths[1], index=None, plugin="FFMPEG")
    assert frames.shape == (replay.frames, H, W, 3)
    assert frames.reshape(len(frames), -1).mean(axis=1).min() > 30, "a black frame"
    # The floor slides under the tracked box, so consecutive frames change.
    diffs = np.abs(np.diff(frames.astype(np.int16), axis=0)).mean(axis=(1, 2, 3))
    assert (diffs[: len(diffs) // 2] > 0.5).all()


def test_tracking_camera_keeps_the_body_centred_while_a_fixed_one_does_not():
    gl.require()
    moving = box_replay(seconds=1.0, vx=2.5)
    fixed = dataclasses.replace(moving, track_body=None)
    renderer = open_renderer(moving, W, H)
    try:
        tracked = [red_centroid(im) for im in iter_frames(moving, renderer)]
        still = [red_centroid(im) for im in iter_frames(fixed, renderer)]
    finally:
        renderer.close()
    centre = np.array([W / 2, H / 2])
    assert all(c is not None for c in tracked)
    off = max(float(np.linalg.norm(c - centre)) for c in tracked if c is not None)
    assert off < 0.12 * W, f"tracked box strays {off:.0f} px from the centre"
    # The box flies 2.5 m: a fixed camera sees it cross the picture or leave it.
    seen = [c for c in still if c is not None]
    left = len(seen) < len(still)
    assert left or np.linalg.norm(seen[-1] - seen[0]) > 0.3 * W


def test_tracked_videos_mark_the_start_and_the_way_from_it():
    gl.require()
    moving = box_replay(seconds=1.0, vx=1.0)
    fixed = dataclasses.replace(moving, track_body=None)
    renderer = open_renderer(moving, W, H)
    try:
        tracked = list(iter_frames(moving, renderer, [15, 29]))
        plain = list(iter_frames(fixed, renderer, [15, 29]))
    finally:
        renderer.close()

    def yellow(im: np.ndarray) -> int:
        rgb = im.astype(int)
        return int(((rgb[..., 0] > 180) & (rgb[..., 1] > 140) & (rgb[..., 2] < 90)).sum())

    def white(im: np.ndarray) -> int:
        return int((im.min(axis=2) > 215).sum())

    # The box slid ~0.4 m from its start: the disc and the line to it are in the picture.
    assert all(yellow(im) > 20 and white(im) > 5 for im in tracked)
    # Nothing is drawn for a camera that does not follow a body.
    assert all(yellow(im) == 0 and white(im) == 0 for im in plain)


def test_still_frame_and_bad_replays(tmp_path):
    gl.require()
    from evobots.report.video import render_still

    replay = box_replay()
    first = render_still(replay, tmp_path / "a.png", frame=0, width=W, height=H)
    last = render_still(replay, tmp_path / "b.png", frame=-1, width=W, height=H)
    assert first is not None and last is not None
    assert np.abs(iio.imread(first).astype(int) - iio.imread(last)).mean() > 1
    with pytest.raises(ValueError, match="frames"):
        render_still(replay, tmp_path / "c.png", frame=replay.frames, width=W, height=H)
    with pytest.raises(ValueError, match="links"):
        render_video(dataclasses.replace(replay, pos=replay.pos[:, :, :2]), tmp_path / "d.mp4")
    with pytest.raises(ValueError, match="no such link"):
        render_still(dataclasses.replace(replay, track_body="torso"), tmp_path / "e.png")


def test_without_ffmpeg_the_video_is_a_gif(tmp_path, monkeypatch):
    gl.require()
    monkeypatch.setenv("IMAGEIO_FFMPEG_EXE", str(tmp_path / "no-ffmpeg"))
    replay = box_replay(seconds=0.6)
    paths = champion_media(replay, tmp_path, "c", quiet=True, width=W, height=H)
    assert paths == [tmp_path / "c.png", tmp_path / "c.gif"]
    frames = iio.imread(paths[1], index=None)
    assert len(frames) == 9  # 18 frames at 30 fps, GIFs keep every 2nd (15 fps)
    from PIL import Image

    with Image.open(paths[1]) as gif:  # it plays in real time: 9 frames of 1/15 s
        delays = []
        for i in range(gif.n_frames):
            gif.seek(i)
            delays.append(gif.info["duration"])
    assert sum(delays) == 600 and set(delays) <= {60, 70}, delays
    assert np.abs(frames[0].astype(int) - frames[-1]).mean() > 1


# ------------------------------------------------------------------------- headless GL
NO_GL_SCRIPT = textwrap.dedent("""
    import sys
    from pathlib import Path
    sys.path.insert(0, {root!r})
    from tests.test_video import box_replay
    from evobots.report.video import champion_media, render_video
    r = box_replay(seconds=0.2)
    print(champion_media(r, Path({out!r}), quiet=True, width=64, height=48))
    print(render_video(r, Path({out!r}) / "v.mp4"))
""")


def _python(code: str, env: dict[str, str]) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=env, cwd=ROOT, timeout=120)


def _headless_env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items()
           if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "DISPLAY", "WAYLAND_DISPLAY")}
    return {**env, **extra}


@pytest.mark.parametrize("env", [
    # EGL chosen by the user, but no EGL vendor library is found.
    {"MUJOCO_GL": "egl", "__EGL_VENDOR_LIBRARY_FILENAMES": "/nonexistent/vendor.json"},
    # GLFW without a display: GLFW's own warnings must not leak out.
    {"MUJOCO_GL": "glfw"},
])
def test_without_gl_one_line_says_what_to_install_and_nothing_raises(tmp_path, env):
    proc = _python(NO_GL_SCRIPT.format(root=str(ROOT), out=str(tmp_path)), _headless_env(**env))
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split("\n")[:2] == ["[]", "None"]
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 2, proc.stderr  # one per call
    assert all("apt-get install" in line and "MUJOCO_GL" in line for line in lines)
    assert not list(tmp_path.iterdir())


RENDER_SCRIPT = textwrap.dedent("""
    import evobots, os
    import evobots.sim.mujoco  # the backend chooses GL just before it loads mujoco
    import mujoco
    m = mujoco.MjModel.from_xml_string("<mujoco><worldbody><light pos='0 0 2'/>"
        "<geom type='box' size='.2 .2 .2' rgba='1 0 0 1'/></worldbody></mujoco>")
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    with mujoco.Renderer(m, 48, 64) as r:
        r.update_scene(d)
        img = r.render()
    print(os.environ.get("MUJOCO_GL"), evobots._gl.CHOICE.how, int(img[..., 0].max()))
""")


@pytest.mark.parametrize("extra, backend, how", [
    ({}, "egl", "auto"),
    # No Mesa DRI driver for EGL's software device: OSMesa is next.
    ({"LIBGL_DRIVERS_PATH": "/nonexistent"}, "osmesa", "auto"),
    # PyOpenGL's variable alone would leave mujoco on GLFW: MUJOCO_GL must follow it.
    ({"PYOPENGL_PLATFORM": "osmesa"}, "osmesa", "pyopengl"),
])
def test_headless_backend_is_chosen_automatically_and_renders(extra, backend, how):
    gl.require(backend)
    proc = _python(RENDER_SCRIPT, _headless_env(**extra))
    assert proc.returncode == 0, proc.stderr
    chosen, chosen_how, red = proc.stdout.split()
    assert (chosen, chosen_how) == (backend, how)
    assert int(red) > 100


def test_choice_rules(monkeypatch):
    monkeypatch.setattr(_gl, "CHOICE", _gl.CHOICE)  # configure() below must not leak
    def choose(env, egl="ok", osmesa=True, **kw):
        return _gl.choose(env, platform="linux", egl=lambda e: egl, osmesa=lambda e: osmesa,
                          **kw)

    assert choose({"MUJOCO_GL": "OSMesa "}) == _gl.GLChoice("osmesa", "user")
    assert choose({"DISPLAY": ":0"}) == _gl.GLChoice(None, "display")
    assert choose({}, mujoco_loaded=True) == _gl.GLChoice(None, "late")
    assert choose({"PYOPENGL_PLATFORM": "osmesa"}) == _gl.GLChoice("osmesa", "pyopengl")
    # A value mujoco would refuse at import (it raises) gives way to the automatic choice.
    assert choose({"MUJOCO_GL": "eg"}) == _gl.GLChoice("egl", "auto", refused="eg")
    assert choose({"MUJOCO_GL": "eg", "DISPLAY": ":0"}) == _gl.GLChoice(None, "display", "eg")
    assert choose({"MUJOCO_GL": "disable"}) == _gl.GLChoice("disable", "user")
    assert choose({}) == _gl.GLChoice("egl", "auto")
    assert choose({}, egl="partial") == _gl.GLChoice("osmesa", "auto")
    assert choose({}, egl="partial", osmesa=False) == _gl.GLChoice("egl", "guess")
    assert choose({}, egl="missing", osmesa=False) == _gl.GLChoice(None, "none")
    assert _gl.choose({}, platform="darwin") == _gl.GLChoice(None, "display")
    env: dict[str, str] = {"MUJOCO_GL": "egl"}
    assert _gl.configure(env).how == "user" and env == {"MUJOCO_GL": "egl"}


REFUSED_SCRIPT = textwrap.dedent("""
    import sys
    from pathlib import Path
    sys.path.insert(0, {root!r})
    import mujoco  # would raise RuntimeError on MUJOCO_GL=eg without evobots' fix
    from tests.test_video import box_replay
    from evobots.report.video import champion_media
    r = box_replay(seconds=0.2)
    print(champion_media(r, Path({out!r}), quiet=True, width=64, height=48))
    print(champion_media(r, Path({out!r}), "again", quiet=True, width=64, height=48))
""")


def test_a_mujoco_gl_typo_does_not_stop_mujoco_and_is_said_once(tmp_path):
    gl.require()
    # evobots fixes the variable when it is what loads mujoco (its backend, its renderer).
    code = "import evobots.sim.mujoco\n" + REFUSED_SCRIPT.format(root=str(ROOT),
                                                                 out=str(tmp_path))
    proc = _python(code, _headless_env(MUJOCO_GL="eg"))
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.count(".mp4") == 2, proc.stdout
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "MUJOCO_GL=eg is not a MuJoCo backend" in lines[0], proc.stderr


LATE_SCRIPT = textwrap.dedent("""
    import mujoco  # first: it reads MUJOCO_GL (unset) now and takes GLFW
    import os
    import sys
    sys.path.insert(0, {root!r})
    from pathlib import Path
    from evobots import _gl
    from tests.test_video import box_replay
    from evobots.report.video import champion_media
    print(champion_media(box_replay(seconds=0.2), Path({out!r}), quiet=True, width=64,
                         height=48))
    print(_gl.CHOICE.how, os.environ.get("MUJOCO_GL"))
""")


def test_mujoco_imported_before_evobots_still_renders_headless(tmp_path):
    """Importing evobots chooses nothing; its renderer chooses just before the first frame,
    even when the user's code loaded mujoco (on GLFW, with no display) before."""
    gl.require("egl")
    proc = _python(LATE_SCRIPT.format(root=str(ROOT), out=str(tmp_path)), _headless_env())
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.count(".mp4") == 1, proc.stdout + proc.stderr
    assert proc.stdout.splitlines()[-1] == "late-auto egl"


# ------------------------------------------------------------------------- commands
class SlideTask(Environment):
    """A real physics task for the commands: a throw speed (gene) slides the box along x."""

    seconds = 0.5

    @property
    def space(self) -> RealSpace:
        return RealSpace.box(0.5, 3.0, 1)

    def _simulate(self, vx: float, seconds: float, fps: int) -> Replay:
        return box_replay(seconds=seconds, vx=vx, fps=fps)

    def evaluate(self, genomes: np.ndarray, keys: np.ndarray) -> EvalResult:
        fit = []
        for g in genomes:
            r = self._simulate(float(g[0]), self.seconds, 30)
            fit.append(r.pos[-1, 0, 0] - r.pos[0, 0, 0])
        return EvalResult(np.array(fit))

    def replay(self, champion: Champion, seconds: float | None = None, fps: int = 30) -> Replay:
        return self._simulate(float(champion.genome[0]), seconds or self.seconds, fps)

    def write_outputs(self, run_dir: Path, champion: Champion, quiet: bool = False) -> list[Path]:
        return champion_media(self.replay(champion), run_dir, quiet=quiet, width=W, height=H)


@pytest.fixture
def slide_run(tmp_path, monkeypatch):
    gl.require()
    monkeypatch.setitem(ENVIRONMENTS._loaded, "test-slide", SlideTask)
    spec = tmp_path / "slide.toml"
    spec.write_text('environment = "test-slide"\nseed = 3\n[ga]\npopulation = 4\ngenerations = 2\n')
    config, name = build_config(str(spec))
    out = tmp_path / "run"
    result = RunLoop.create(config, out, preset=name).run()
    assert result.outputs[-2:] == [out / "champion.png", out / "champion.mp4"]
    return out


def test_replay_command_writes_the_video(slide_run, tmp_path, capsys):
    video = tmp_path / "r.mp4"
    rc = cli.main(["replay", str(slide_run), "--video", str(video), "--seconds", "0.4",
                   "--width", "96", "--height", "64"])
    assert rc == 0
    assert capsys.readouterr().out.strip() == str(video)
    frames = iio.imread(video, index=None, plugin="FFMPEG")
    assert frames.shape == (12, 64, 96, 3)

    assert cli.main(["replay", str(slide_run), "--width", "64", "--height", "48"]) == 0
    assert (slide_run / "replay.mp4").stat().st_size > 0


def test_a_video_path_that_takes_no_files_is_one_line_before_anything_runs(slide_run, capfd):
    # /proc passes the folder checks but takes no new files: ffmpeg would say so in three
    # lines of its own, after the simulation and the rendering.
    assert cli.main(["replay", str(slide_run), "--video", "/proc/x.mp4"]) == 2
    out, err = capfd.readouterr()
    assert out == "" and err.strip().count("\n") == 0, err
    assert err.startswith("evobots: error: --video /proc/x.mp4: cannot "), err


def test_replay_and_view_errors_are_one_line(slide_run, tmp_path, capsys, monkeypatch):
    assert cli.main(["replay", str(slide_run), "--video", str(tmp_path / "x.avi")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and ".mp4 or .gif" in err

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert cli.main(["view", str(slide_run)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "no display" in err and "evobots replay" in err

    # A display that GLFW cannot open (no X server on :8173): one line, not GLFW's noise and
    # an exit from C inside MuJoCo's viewer.
    monkeypatch.setenv("DISPLAY", ":8173")
    assert cli.main(["view", str(slide_run)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "cannot open a window on display :8173" in err, err
    monkeypatch.delenv("DISPLAY")

    # A bad run dir is named first, display or not.
    assert cli.main(["view", str(tmp_path / "nope")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "no such run directory" in err

    # An output that cannot be written fails at once, before the simulation.
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    for argv in (["replay", str(slide_run), "--video", str(blocker / "r.mp4")],
                 ["replay", str(slide_run), "--video", str(tmp_path / "d.mp4")]):
        (tmp_path / "d.mp4").mkdir(exist_ok=True)
        assert cli.main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and err.startswith("evobots: error: --video"), err

    x = tmp_path / "x"
    assert cli.main(["run", "x-squared", "--out", str(x), "--quiet",
                     "--set", "ga.generations=2"]) == 0
    capsys.readouterr()
    assert cli.main(["replay", str(x)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "nothing to replay" in err
