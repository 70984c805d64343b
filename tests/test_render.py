"""The ray caster against analytic cases (a sphere covers exactly the pixels whose rays pass
within its radius; a box seen face-on), mirror equivariance (a mirrored state renders as the
mirrored image, bitwise, and a small perturbation breaks it), the scene's kinematics against
the engine's, and the video writer: MP4 and GIF, grid, panel, one-line errors."""
import numpy as np
import pytest

import taichi_so as ts
from taichi_so import bodies, cli
from taichi_so.enums import SHAPE_BOX, SHAPE_SPHERE
from taichi_so.logs import write_log
from taichi_so.model import build_model
from taichi_so.params import RUN_PARAMS, resolve
from taichi_so.render import cast, look_at, pack_shapes, world_row
from taichi_so.scene import bounds, segment_poses, world_shapes

W, H = 96, 72


def _one_shape(kind, a, b, radius):
    sh = dict(kind=np.array([kind], np.int32), a=np.array([[a]], float), b=np.array([[b]], float),
              rot=np.eye(3)[None, None], radius=np.array([radius]), color=np.array([[1.0, 0.0, 0.0]]))
    return sh


def _rays(cam):
    """The ray directions of every pixel, computed as kernels/raycast.py documents (float64)."""
    j, i = np.meshgrid(np.arange(W), np.arange(H))
    x = (2.0 * j + 1.0 - W) / H * cam[12]
    y = (H - 2.0 * i - 1.0) / H * cam[12]
    d = cam[3:6] + x[..., None] * cam[6:9] + y[..., None] * cam[9:12]
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def _render(sh, cam, ground_z=-100.0):
    return cast(pack_shapes(sh), sh["kind"], sh["color"], bounds(sh), cam[None], (W, H),
                world_row(ground_z=ground_z, checker=1.0, fog=1e9))[0]


def _red(img):
    return (img[..., 0].astype(int) - img[..., 2]) > 60      # sky is blue-grey, the shape red


def test_sphere_covers_the_pixels_whose_rays_pass_within_its_radius(taichi):
    c, r = np.array([0.3, -0.2, 1.1]), 0.4
    cam = look_at([-3.0, 0.5, 1.4], [0.0, 0.0, 1.0])
    img = _render(_one_shape(SHAPE_SPHERE, c, np.zeros(3), r), cam)
    d = _rays(cam)
    oc = c - cam[0:3]
    dist = np.linalg.norm(oc - (d @ oc)[..., None] * d, axis=-1)       # ray-centre distance
    inside, clear = dist < r, np.abs(dist - r) > 1e-6 * r
    assert inside.sum() > 200
    assert np.array_equal(_red(img)[clear], inside[clear])


def test_box_face_on_covers_its_projected_rectangle(taichi):
    half = np.array([0.2, 0.5, 0.3])
    cam = look_at([-4.0, 0.0, 1.0], [0.0, 0.0, 1.0])          # looking along +x at the -x face
    img = _render(_one_shape(SHAPE_BOX, [0.0, 0.0, 1.0], half, 0.0), cam)
    d = _rays(cam)
    t = (-half[0] - cam[0]) / d[..., 0]                         # the plane x = -half_x
    p = cam[0:3] + t[..., None] * d
    inside = (np.abs(p[..., 1]) < half[1]) & (np.abs(p[..., 2] - 1.0) < half[2])
    clear = (np.abs(np.abs(p[..., 1]) - half[1]) > 1e-6) & (np.abs(np.abs(p[..., 2] - 1.0) - half[2]) > 1e-6)
    assert inside.sum() > 200
    assert np.array_equal(_red(img)[clear], inside[clear])


def _hexapod_state(rng):
    body = bodies.get("hexapod")
    model = build_model(body, resolve({}, [("b", body.PARAMS), ("r", RUN_PARAMS)], 1), 1)
    nj = model.nb - 1
    q = rng.uniform(-0.5, 0.5, nj)
    quat = np.array([0.95, 0.1, 0.2, 0.15])
    return model, np.array([0.1, 0.13, 0.5]), quat / np.linalg.norm(quat), q


LIGHT_IN_PLANE = np.array([0.6, 0.0, 0.8])      # camera and light in the mirror plane y = 0


def _view(model, pos, quat, q, cam):
    R, p = segment_poses(model, 0, pos[None], quat[None], q[None])
    sh = world_shapes(model, 0, R, p)
    return cast(pack_shapes(sh), sh["kind"], sh["color"], bounds(sh), cam[None], (W, H),
                world_row(ground_z=0.0, checker=0.25, fog=30.0, light=LIGHT_IN_PLANE))[0]


def test_mirrored_state_renders_as_the_mirrored_image(taichi):
    model, pos, quat, q = _hexapod_state(np.random.default_rng(4))
    mm = model.mirrors["y"]
    # the y-mirror: position and the quaternion's x, z parts change sign; joints map to partners
    qm = np.empty_like(q)
    qm[mm.body_partner[1:] - 1] = mm.joint_sign[1:] * q
    pos_m, quat_m = pos * [1, -1, 1], quat * [1, -1, 1, -1]
    cam = look_at([-2.2, 0.0, 1.3], [0.0, 0.0, 0.3])            # a camera in the mirror plane
    img, img_m = _view(model, pos, quat, q, cam), _view(model, pos_m, quat_m, qm, cam)
    assert not np.array_equal(img, img[:, ::-1])                  # the state itself is not symmetric
    assert np.array_equal(img_m, img[:, ::-1])
    q2 = qm.copy()
    q2[3] += 0.02
    assert not np.array_equal(_view(model, pos_m, quat_m, q2, cam), img[:, ::-1])


@pytest.fixture(scope="module")
def log(tmp_path_factory, taichi):
    """A short hexapod log of 2 envs that differ in one parameter (the grid's labels)."""
    sim = ts.Simulation("hexapod", envs=2, controller="ulr", seed=3, params={"size": [1.0, 1.1], "noise": 0.05})
    out = sim.run(steps=60, record=cli.RECORD)
    path = tmp_path_factory.mktemp("render") / "run.npz"
    write_log(path, sim, out)
    R, p = sim.body_poses()
    s = sim.snapshot()
    return path, sim, R, p, s


def test_scene_kinematics_match_the_engine(log):
    path, sim, R, p, s = log
    for e in range(2):
        R2, p2 = segment_poses(sim.model, e, s["base_pos"][e:e + 1], s["base_quat"][e:e + 1], s["q"][e:e + 1, 1:])
        assert np.abs(R2[0] - R[e]).max() < 1e-12 and np.abs(p2[0] - p[e]).max() < 1e-12


def test_mp4_gif_grid_and_panel(log, tmp_path):
    import imageio_ffmpeg
    from PIL import Image

    path = log[0]
    t = np.load(path)["series/time"]
    n = int(np.floor((t[-1] - t[0]) * 10 + 1e-9)) + 1           # frames every 0.1 s from the first record
    assert n >= 5
    mp4 = tmp_path / "v.mp4"
    assert cli.main(["animate", str(path), "--out", str(mp4), "--panel", "--size", "160x120", "--fps", "10"]) == 0
    frames = list(imageio_ffmpeg.read_frames(str(mp4)))
    meta = frames[0]
    assert meta["size"] == (160, 180)                    # the view and the panel under it
    assert len(frames) - 1 == n
    gif = tmp_path / "g.gif"
    assert cli.main(["animate", str(path), "--out", str(gif), "--grid", "2x1", "--size", "160x60", "--fps", "10",
                     "--camera", "top"]) == 0
    im = Image.open(gif)
    assert im.size == (160, 60) and im.n_frames == n
    assert not list(tmp_path.glob("*.tmp*"))


@pytest.mark.parametrize("args, needle", [
    (["--out", "x.avi"], "unknown video format '.avi'"),
    (["--size", "641x480"], "size: width and height must be even"),
    (["--camera", "side"], "camera: unknown camera 'side'"),
    (["--grid", "4x4"], "grid: 4x4 needs envs 0..15; the log has 2 envs"),
    (["--grid", "2x1", "--panel"], "panel: the brain panel draws one env"),
])
def test_animate_bad_arguments_are_one_line(log, tmp_path, capsys, args, needle):
    assert cli.main(["animate", str(log[0])] + args) == 2
    err = capsys.readouterr().err
    assert needle in err and len(err.strip().splitlines()) == 1


def test_mp4_without_ffmpeg_is_one_line(log, tmp_path, capsys, monkeypatch):
    """MP4 is the default; without imageio-ffmpeg, or without an ffmpeg for it, one line says
    how to get one or to write a GIF."""
    import sys

    import imageio_ffmpeg

    def none():
        raise RuntimeError("No ffmpeg exe could be found.")

    monkeypatch.setattr(imageio_ffmpeg, "get_ffmpeg_exe", none)
    assert cli.main(["animate", str(log[0])]) == 2
    err = capsys.readouterr().err
    assert "install ffmpeg or set IMAGEIO_FFMPEG_EXE" in err and "--out x.gif" in err
    assert len(err.strip().splitlines()) == 1
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)
    assert cli.main(["animate", str(log[0]), "--out", str(tmp_path / "x.mp4")]) == 2
    err = capsys.readouterr().err
    assert "pip install imageio-ffmpeg" in err and "--out x.gif" in err and len(err.strip().splitlines()) == 1


def test_render_speed_benchmark_runs(tmp_path, taichi):
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location(
        "render_speed", Path(__file__).resolve().parents[1] / "benchmarks" / "render_speed.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    (row,) = bench.main(["--seconds", "0.5", "--bodies", "twowheeled", "--out", str(tmp_path)])
    body, frames, sim_s, cast_s, mp4_s, panel_s, gif_s, mb = row
    assert body == "twowheeled" and 12 <= frames <= 15 and 0 < cast_s < mp4_s and mb > 0   # 0.5 s at 30 fps
