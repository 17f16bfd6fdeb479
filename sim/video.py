"""Offscreen video of a trial: :func:`record_video` runs :func:`sim.trial.run_trial` and
writes what a camera following the robot sees as an H.264 mp4 (yuv420p, plays anywhere).

Frames: frame ``k`` shows the control tick nearest to ``k / fps`` s of simulated time
(the trial observes the robot every 10 ms tick), so the video plays in real time and has
about ``fps * duration + 1`` frames; a trial that ends early (success, divergence) ends
the video there.

Camera: a free camera looking at the robot's centre of mass from its left side, a
little ahead and above (``CAMERA``), low-pass filtered (``CAMERA_SMOOTHING`` s) so the
gait's bobbing does not shake the picture. The ground gets a ruler of faint lines every
10 cm in x (darker every 50 cm, x = 0 is the obstacle's near face), the horizon fades
into haze, the light's shadow map follows the robot, and static geoms (ground, fixed
obstacles) cast no shadow (under a light from straight above they would only shadow
themselves, as acne). Only the renderer's copy of the
scene and visual settings of the trial's own model (``model.vis``) are touched; the
physics is the same as without video.

OpenGL: MuJoCo picks its backend from ``MUJOCO_GL`` when it is first imported. Where
no display is set (``DISPLAY``, ``WAYLAND_DISPLAY``) and ``MUJOCO_GL`` is not, this
module sets it to ``egl`` (headless, GPU or Mesa; ``osmesa`` if only that library is
installed), and if MuJoCo was imported before with another backend it still tries EGL,
then OSMesa (software). If none works :class:`VideoError` says so and how to fix it.
"""

from __future__ import annotations

import math
import os
import sys
import warnings
from fractions import Fraction
from pathlib import Path

_USER_GL = os.environ.get("MUJOCO_GL", "").strip().lower()


def _has_display() -> bool:
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _headless_default() -> str | None:
    """``egl`` (or ``osmesa``) where its library is installed: a backend whose library is
    missing would make ``import mujoco`` itself fail."""
    import ctypes.util
    for backend, library in (("egl", "EGL"), ("osmesa", "OSMesa")):
        if ctypes.util.find_library(library):
            return backend
    return None


if not _USER_GL and not _has_display():    # before MuJoCo is imported (where it is not yet)
    _default = _headless_default()
    if _default:
        os.environ.setdefault("MUJOCO_GL", _default)

import numpy as np  # noqa: E402

from climbcap.errors import ClimbcapError  # noqa: E402

__all__ = ["VideoError", "record_video", "check_video_path", "make_renderer", "CAMERA", "CAMERA_SMOOTHING"]

CAMERA = {"azimuth": 78.0, "elevation": -27.0, "distance": 1.65, "lead": 0.06}
"""Camera pose, MuJoCo's free-camera convention (deg, m): azimuth 90 would look straight
along +y (the robot walking left to right); 78 also looks a little ahead, toward the
obstacle. ``lead``: how far ahead (+x) of the robot's centre of mass it looks."""
CAMERA_SMOOTHING = 0.4
"""Time constant of the camera's low-pass filter on the robot's centre, s."""
_SKY = (0.80, 0.86, 0.92)
_HAZE = (2.5, 7.0)                      # fog from .. to, m from the camera
_SHADOW_CLIP = 1.2                      # half-size of the directional light's shadow map, m
_SHADOW_SIZE = 2048                     # shadow map, texels (~1 mm each); software GL pays for more
_RULER = 0.1                            # ruler pitch, m
_FIX = ("set MUJOCO_GL=egl (headless GPU rendering) or MUJOCO_GL=osmesa (software rendering, "
        "needs libOSMesa) in the environment, or run where a display is available")


class VideoError(ClimbcapError):
    """A video cannot be written: bad output path or parameters, no working OpenGL
    backend, or no video encoder. The message names the path or the cause and the fix."""


# ------------------------------------------------------------------ checks
def check_video_path(path) -> Path:
    """``path`` as a Path if an mp4 can be written there; :class:`VideoError` otherwise
    (not .mp4, a directory, a missing or unwritable directory)."""
    p = Path(path)
    if p.suffix.lower() != ".mp4":
        raise VideoError(f"{p}: a video must be an .mp4 file (H.264), e.g. trial.mp4")
    if p.is_dir():
        raise VideoError(f"{p}: is a directory; give a file name ending in .mp4")
    parent = p.parent
    if not parent.exists():
        raise VideoError(f"{p}: directory {parent} does not exist")
    if not parent.is_dir():
        raise VideoError(f"{p}: {parent} is not a directory")
    if not os.access(parent, os.W_OK | os.X_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise VideoError(f"{p}: not writable")
    return p


def _check_size(name: str, value) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 16 or value % 2:
        raise VideoError(f"video {name} must be an even integer >= 16 (H.264 yuv420p), got {value!r}")
    return int(value)


def _check_fps(fps) -> Fraction:
    numeric = isinstance(fps, (int, float, Fraction, np.integer, np.floating)) and not isinstance(fps, bool)
    if not (numeric and math.isfinite(float(fps)) and 0 < float(fps) <= 1000):
        raise VideoError(f"video fps must be a number in (0, 1000], got {fps!r}")
    if isinstance(fps, Fraction):
        value = fps
    elif isinstance(fps, (int, np.integer)):
        value = Fraction(int(fps))
    else:
        value = Fraction(float(fps))
    return value.limit_denominator(1001)


def _encoder():
    try:
        import av
    except ImportError:
        raise VideoError("video export needs PyAV: pip install av") from None
    for name in ("libx264", "h264"):
        try:
            av.codec.Codec(name, "w")
            return av, name
        except Exception:   # noqa: BLE001 - codec missing from this FFmpeg build
            continue
    raise VideoError("this PyAV build has no H.264 encoder (libx264); reinstall with pip install av")


# ------------------------------------------------------------------ OpenGL
def _short(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= 160 else text[:157] + "..."


def _context_class(backend: str):
    if backend == "egl":
        from mujoco.egl import GLContext
    elif backend == "osmesa":
        from mujoco.osmesa import GLContext
    elif backend == "cgl":
        from mujoco.cgl import GLContext
    elif backend == "wgl":
        from mujoco.wgl import GLContext
    else:
        from mujoco.glfw import GLContext
    return GLContext


def make_renderer(model, width: int, height: int):
    """A ``mujoco.Renderer``, trying ``MUJOCO_GL``'s backend and then the headless ones.

    MuJoCo reads ``MUJOCO_GL`` once, at import; when it was imported with a backend that
    does not work here (e.g. GLFW without a display), the renderer is built with another
    backend's context class (swapped in for the constructor only)."""
    import mujoco
    if _USER_GL:
        backends = [_USER_GL]
    else:
        backends = (["glfw"] if _has_display() else []) + ["egl", "osmesa"]
    renderer_module = sys.modules.get(mujoco.Renderer.__module__)
    gl_module = getattr(renderer_module, "gl_context", None)
    failures = []
    for backend in dict.fromkeys(backends):
        if backend in ("disable", "disabled", "off", "false", "0"):
            failures.append(f"{backend}: OpenGL disabled")
            continue
        if backend == "glfw" and not _has_display():
            failures.append("glfw: no display (DISPLAY and WAYLAND_DISPLAY are not set)")
            continue
        try:
            cls = _context_class(backend)
        except Exception as exc:  # noqa: BLE001 - missing libraries show up as many types
            failures.append(f"{backend}: {_short(exc)}")
            continue
        saved = getattr(gl_module, "GLContext", None)
        try:
            if gl_module is not None:
                gl_module.GLContext = cls
            with warnings.catch_warnings():      # GLFW warns on stderr before it fails
                warnings.simplefilter("ignore")
                renderer = mujoco.Renderer(model, height=height, width=width)
        except Exception as exc:  # noqa: BLE001
            failures.append(f"{backend}: {_short(exc)}")
            continue
        finally:
            if gl_module is not None:
                gl_module.GLContext = saved
        return renderer
    raise VideoError(f"cannot render video, no OpenGL backend works here ({'; '.join(failures)}); {_FIX}")


# ------------------------------------------------------------------ recording
class _Recorder:
    """The trial's observer: renders the frames, encodes them, drives the progress bar."""

    def __init__(self, config, tmp: Path, fps: Fraction, width: int, height: int, progress: bool):
        self.config, self.tmp, self.fps = config, tmp, fps
        self.width, self.height, self.progress = width, height, progress
        self.renderer = self.container = self.stream = self.bar = None
        self.frames = 0

    # first call: the model exists, nothing has moved yet
    def _start(self, model, data):
        import mujoco
        from tqdm import tqdm
        vis = model.vis
        vis.global_.offwidth = max(vis.global_.offwidth, self.width)
        vis.global_.offheight = max(vis.global_.offheight, self.height)
        extent = float(model.stat.extent) or 1.0
        vis.map.shadowclip = _SHADOW_CLIP / extent
        vis.quality.shadowsize = _SHADOW_SIZE
        vis.map.fogstart, vis.map.fogend = _HAZE[0] / extent, _HAZE[1] / extent
        vis.rgba.fog[:3] = _SKY
        self.renderer = make_renderer(model, self.width, self.height)
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.camera.azimuth, self.camera.elevation = CAMERA["azimuth"], CAMERA["elevation"]
        self.camera.distance = CAMERA["distance"]
        self.root = model.body("segment_1").id
        self.centre = data.subtree_com[self.root].copy()
        self.last_time = data.time
        self.t0 = data.time
        # static geoms (ground, fixed obstacles) only shadow themselves under a light from
        # straight above: that is shadow acne, so they cast none
        self.static = set(np.flatnonzero(model.geom_bodyid == 0).tolist())
        from .trial import control_ticks
        steps, ticks = control_ticks(self.config, float(model.opt.timestep))
        self.tick = steps * float(model.opt.timestep)
        self.bar = tqdm(total=ticks, unit="tick", desc="simulating", disable=not self.progress,
                        dynamic_ncols=True, leave=False)

        av, codec = _encoder()
        self.container = av.open(str(self.tmp), mode="w", format="mp4")
        self.container.metadata["comment"] = self._comment()
        self.stream = self.container.add_stream(codec, rate=self.fps)
        self.stream.width, self.stream.height = self.width, self.height
        self.stream.pix_fmt = "yuv420p"
        self.stream.options = {"crf": "20", "preset": "fast"}
        self._av = av

    def _comment(self) -> str:
        c = self.config
        obstacle = "flat ground" if c.obstacle is None else getattr(c.obstacle, "to_spec", lambda: str(c.obstacle))()
        return (f"climbcap: {c.controller} controller, design {c.design.name}, {obstacle}, "
                f"{c.cycles:g} cycles, seed {c.seed}")

    def __call__(self, model, data):
        if self.renderer is None:
            self._start(model, data)
        else:
            self.bar.update(1)
        # low-pass the robot's centre for the camera
        dt = data.time - self.last_time
        self.last_time = data.time
        alpha = 1.0 - math.exp(-dt / CAMERA_SMOOTHING) if dt > 0 else 0.0
        self.centre += alpha * (data.subtree_com[self.root] - self.centre)
        # every frame whose time is nearer to this tick than to the next one (ticks are
        # evenly spaced: the last spacing, or the nominal one before the first tick)
        tick = dt if dt > 0 else self.tick
        t = data.time - self.t0
        while self.frames / self.fps < t + tick / 2 - 1e-9:
            self._frame(data)
            self.frames += 1

    def _frame(self, data):
        import mujoco
        cam = self.camera
        cam.lookat[:] = self.centre + np.array([CAMERA["lead"], 0.0, 0.0])
        r = self.renderer
        r.update_scene(data, cam)
        scene = r.scene
        scene.flags[mujoco.mjtRndFlag.mjRND_FOG] = True
        scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = True
        for i in range(scene.ngeom):
            g = scene.geoms[i]
            if g.objtype == mujoco.mjtObj.mjOBJ_GEOM and g.objid in self.static and hasattr(g, "castshadow"):
                g.castshadow = 0
        for i in range(scene.nlight):        # directional shadows are cast around the light's
            light = scene.lights[i]         # position: keep it above the robot
            if _directional(light):
                light.pos[0], light.pos[1] = cam.lookat[0], cam.lookat[1]
        _ruler(scene, cam.lookat[0])
        image = r.render()
        frame = self._av.VideoFrame.from_ndarray(image, format="rgb24")
        for packet in self.stream.encode(frame):
            self.container.mux(packet)

    def finish(self):
        for packet in self.stream.encode():
            self.container.mux(packet)
        self.container.close()
        self.container = None

    def close(self):
        if self.bar is not None:
            self.bar.close()
        if self.container is not None:
            try:
                self.container.close()
            except Exception:  # noqa: BLE001 - cleaning up after another error
                pass
        if self.renderer is not None:
            self.renderer.close()


def _directional(light) -> bool:
    import mujoco
    if hasattr(light, "type"):
        return light.type == mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
    return bool(getattr(light, "directional", False))


def _ruler(scene, x_centre: float, half_span: float = 3.0) -> None:
    """Faint lines across the ground every ``_RULER`` m in x (darker every 5th)."""
    import mujoco
    first = int(math.floor((x_centre - half_span) / _RULER))
    last = int(math.ceil((x_centre + half_span) / _RULER))
    eye = np.eye(3).ravel()
    for k in range(first, last + 1):
        if scene.ngeom >= scene.maxgeom:
            return
        major = k % 5 == 0
        g = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_BOX,
                            np.array([0.003 if major else 0.0015, 2.0, 0.0004]),
                            np.array([k * _RULER, 0.0, 0.0004]), eye,
                            np.array([0.42, 0.42, 0.39, 1.0] if major else [0.54, 0.54, 0.50, 1.0],
                                     dtype=np.float32))
        if hasattr(g, "castshadow"):
            g.castshadow = 0
        scene.ngeom += 1


def record_video(config, path, *, fps=30, width=640, height=480, progress=True, observer=None):
    """Run the trial ``config`` (a :class:`sim.trial.TrialConfig`) and write it to ``path``
    (.mp4, H.264 yuv420p, ``width`` x ``height`` pixels, ``fps`` frames per simulated
    second); returns the :class:`sim.trial.TrialResult`.

    ``progress``: a tqdm bar over the control ticks on stderr. ``observer(model, data)``,
    if given, is called after each frame check, like :func:`run_trial`'s. The path, size and fps are
    checked before the trial runs; the OpenGL backend and the encoder when the model
    exists, before the first tick. The file appears only when complete (it is written
    next to ``path`` under a hidden name first). Raises :class:`VideoError`.
    """
    from .trial import run_trial
    path = check_video_path(path)
    width, height = _check_size("width", width), _check_size("height", height)
    rate = _check_fps(fps)
    _encoder()
    tmp = path.with_name(f".{path.name}.part")
    recorder = _Recorder(config, tmp, rate, width, height, progress)
    if observer is None:
        observe = recorder
    else:
        def observe(model, data):
            recorder(model, data)
            observer(model, data)
    done = False
    try:
        result = run_trial(config, observer=observe)
        recorder.finish()
        os.replace(tmp, path)
        done = True
    finally:
        recorder.close()
        if not done:
            try:
                tmp.unlink()
            except FileNotFoundError:
                pass
    return result
