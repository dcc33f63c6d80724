"""Videos of Tigrillo, rendered offscreen: a gait played open loop, a controller replayed.

Two kinds of clip, each an MP4 (``imageio-ffmpeg``) or a GIF (``imageio``'s pillow writer):

- :func:`gait_clip`: a gait file (``data/gaits/<name>.json`` or a path) played open loop: its
  CPG hip targets at 50 Hz (held for each 20 ms loop step, as the gait search scored them)
  on the body variant it was found on, from the home pose (:func:`tigrillo_lib.gaits.play`).
- :func:`controller_clip`: a saved controller (:func:`tigrillo_lib.experiments.save_controller`)
  replayed closed loop by :func:`tigrillo_lib.experiments.run_controller`, with disturbances
  (a push, a flip, ...; times from the start of the free run). The clip shows the free run
  (not the warm-up) and returns the replay's trace, which is the trace of the same replay
  without rendering, to the bit (rendering only reads the physics after each loop step;
  tested).

Frames: a clip of ``seconds`` at ``fps`` has ``floor(seconds * fps)`` frames (``seconds``
counted in whole 20 ms loop steps); frame ``i`` shows the body after loop step
``round((i + 1) * 50 / fps)``, so the last frame is the end of the clip. ``fps`` is at most 50
(the loop's rate). Cameras are the model's (:data:`tigrillo_lib.body.CAMERAS`: ``side``
tracks the centre of mass, ``back`` tracks the torso from behind, ``overview`` is fixed and
looks at the torso) and ``free``, a three-quarter view that follows the centre of mass.
Files are written atomically (:func:`tigrillo_lib.infra.io.atomic_path`).

Command line (``--help`` lists every option)::

    python -m tigrillo_lib.video --gait walking -o figures/walk.gif --seconds 6 --fps 12
    python -m tigrillo_lib.video --controller ctrl.npz --push 2 --flip 4 -o replay.mp4
    python -m tigrillo_lib.video --still robot.png

Rendering needs an OpenGL backend: ``MUJOCO_GL=egl`` (set by default here) renders without
a display.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import json
import math
import os
import sys
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from tigrillo_lib import experiments, gaits, loop  # noqa: E402
from tigrillo_lib.body import tigrillo as body  # noqa: E402
from tigrillo_lib.infra.io import atomic_path  # noqa: E402

#: Output formats, by file extension.
FORMATS = (".gif", ".mp4")
#: The free camera: a three-quarter view from the front left that follows the centre of mass.
FREE_CAMERA = "free"
FREE_VIEW = {"distance_m": 0.75, "azimuth_deg": 125.0, "elevation_deg": -18.0}
CAMERAS = (*body.CAMERAS, FREE_CAMERA)
#: Frames per second: at most one frame per 20 ms loop step.
MAX_FPS = 1.0 / loop.LOOP_DT_S
#: The offscreen buffer of the scene (``<visual><global offwidth offheight>``) bounds a frame.
MAX_WIDTH, MAX_HEIGHT = 1280, 960
#: Colours of a GIF frame (GIF holds at most 256; fewer keep the file small).
GIF_COLORS = 128
#: The shadow map of clip frames: the scene's 4096 px costs twice the time of a small frame
#: in a software renderer, and its sharpness does not show at clip sizes.
CLIP_SHADOW_PX = 1024


@dataclass(frozen=True)
class Clip:
    """How a clip is rendered; every field is checked (``ValueError`` naming it).

    ``seconds`` is rounded to whole 20 ms loop steps; see the module doc for the frames."""

    seconds: float = 6.0
    fps: float = 15.0
    width: int = 320
    height: int = 240
    camera: str = "side"
    #: Write the time (and an active disturbance) in the frame's top-left corner.
    label: bool = True

    def __post_init__(self):
        if not _number(self.seconds) or self.seconds <= 0:
            raise ValueError(f"seconds = {self.seconds!r}; allowed: a finite number > 0")
        if not _number(self.fps) or not 0 < self.fps <= MAX_FPS:
            raise ValueError(f"fps = {self.fps!r}; allowed: a number in (0, {MAX_FPS:g}] "
                             "(one frame per 20 ms loop step at most)")
        for name, v, hi in (("width", self.width, MAX_WIDTH), ("height", self.height, MAX_HEIGHT)):
            if isinstance(v, bool) or not isinstance(v, int | np.integer) or not 16 <= v <= hi:
                raise ValueError(f"{name} = {v!r}; allowed: a whole number of pixels in "
                                 f"[16, {hi}] (the scene's offscreen buffer)")
        if self.camera not in CAMERAS:
            raise ValueError(f"camera = {self.camera!r}; allowed: {list(CAMERAS)}")
        if self.frame_steps().size == 0:
            raise ValueError(f"seconds = {self.seconds!r} at fps = {self.fps!r} makes no frame; "
                             f"allowed: seconds >= 1 / fps = {1 / self.fps:.3g} s")

    @property
    def n_steps(self) -> int:
        """The clip's loop steps (``seconds`` in 20 ms steps)."""
        return loop.steps(self.seconds)

    def frame_steps(self) -> np.ndarray:
        """For each frame, the loop steps done when it is rendered (1 ... ``n_steps``)."""
        n = math.floor(self.n_steps * self.fps / MAX_FPS + 1e-9)
        return np.round(np.arange(1, n + 1) * MAX_FPS / self.fps).astype(int)


def _number(v: Any) -> bool:
    return isinstance(v, int | float | np.number) and not isinstance(v, bool) and math.isfinite(v)


def check_output(path: str | os.PathLike, clip: Clip | None = None) -> Path:
    """``path`` as a :class:`Path` if its extension is one of :data:`FORMATS` (an MP4 also
    needs even frame sizes: the H.264 encoder's 4:2:0 pixels)."""
    path = Path(path)
    ext = path.suffix.lower()
    if ext not in FORMATS:
        raise ValueError(f"output = {str(path)!r} has extension {ext!r}; allowed: {list(FORMATS)}")
    if ext == ".mp4" and clip is not None:
        for name in ("width", "height"):
            if getattr(clip, name) % 2:
                raise ValueError(f"{name} = {getattr(clip, name)!r}; allowed for .mp4: an even "
                                 "number of pixels")
    return path


# ---------------------------------------------------------------------------------------------
# Frames and files.


class _Camera:
    """Renders frames of one model's data from a named camera or the free view.

    ``shadow_px``: the shadow map's size for this renderer (a copy of the model's visual
    settings; the model itself is not touched), or None for the scene's 4096."""

    def __init__(self, model: mujoco.MjModel, clip: Clip, shadow_px: int | None = None):
        self.clip = clip
        if shadow_px is not None:
            model = copy.copy(model)
            model.vis.quality.shadowsize = shadow_px
        self.renderer = mujoco.Renderer(model, height=clip.height, width=clip.width)
        self.camera: str | mujoco.MjvCamera = clip.camera
        self._torso = int(model.body(body.TORSO).id)
        if clip.camera == FREE_CAMERA:
            cam = mujoco.MjvCamera()
            cam.type = mujoco.mjtCamera.mjCAMERA_FREE
            cam.distance = FREE_VIEW["distance_m"]
            cam.azimuth = FREE_VIEW["azimuth_deg"]
            cam.elevation = FREE_VIEW["elevation_deg"]
            self.camera = cam

    def frame(self, data: mujoco.MjData, text: str = "") -> np.ndarray:
        """An ``[height, width, 3]`` uint8 frame of ``data`` as it is (read only)."""
        if isinstance(self.camera, mujoco.MjvCamera):
            self.camera.lookat[:] = data.subtree_com[self._torso]
        self.renderer.update_scene(data, camera=self.camera)
        img = self.renderer.render()
        return _labelled(img, text) if self.clip.label and text else img

    def close(self) -> None:
        self.renderer.close()


def _labelled(img: np.ndarray, text: str) -> np.ndarray:
    """``img`` with ``text`` in white on a dark strip at its top left."""
    from PIL import Image, ImageDraw, ImageFont

    im = Image.fromarray(img)
    draw = ImageDraw.Draw(im)
    size = max(8, im.height // 18)
    try:
        font = ImageFont.load_default(size=size)
    except TypeError:  # Pillow without FreeType sizes
        font = ImageFont.load_default()
    box = draw.textbbox((4, 2), text, font=font)
    draw.rectangle((0, 0, box[2] + 4, box[3] + 3), fill=(0, 0, 0))
    draw.text((4, 2), text, fill=(255, 255, 255), font=font)
    return np.asarray(im)


@contextlib.contextmanager
def _writer(path: Path, clip: Clip) -> Iterator[Callable[[np.ndarray], None]]:
    """``write(frame)`` appending frames to ``path`` (.gif or .mp4), written atomically."""
    fps, width, height = clip.fps, clip.width, clip.height
    ext = path.suffix.lower()
    with atomic_path(path) as tmp:
        if ext == ".mp4":
            import imageio_ffmpeg

            # the temporary file's name ends .tmp: the container is named for ffmpeg
            w = imageio_ffmpeg.write_frames(str(tmp), (width, height), fps=fps, codec="libx264",
                                            pix_fmt_out="yuv420p", quality=7,
                                            macro_block_size=1, output_params=["-f", "mp4"])
            w.send(None)  # start ffmpeg
            try:
                yield lambda frame: w.send(np.ascontiguousarray(frame))
            finally:
                w.close()
        else:
            import imageio.v3 as iio

            with iio.imopen(tmp, "w", extension=".gif", plugin="pillow") as f:
                def write(frame: np.ndarray) -> None:
                    # one palette per frame of GIF_COLORS colours, without dithering noise
                    f.write(frame, is_batch=False, bits=int(math.log2(GIF_COLORS)),
                            duration=1000.0 / fps, loop=0, optimize=True)

                yield write


def _progress(total: int, desc: str, on: bool):
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=desc, unit="frame", disable=not on, leave=False)


# ---------------------------------------------------------------------------------------------
# A still of the model (the model card's picture).


def still(out: str | os.PathLike, *, camera: str = FREE_CAMERA, width: int = 480,
          height: int = 320, settle_s: float = 2.0) -> Path:
    """A PNG of the default body after ``settle_s`` from keyframe ``home`` with the hips held
    at 0 (how ``tigrillo_lib/body/ugent_tigrillo/tigrillo.png`` was made)."""
    out = Path(out)
    if out.suffix.lower() != ".png":
        raise ValueError(f"still = {str(out)!r} has extension {out.suffix!r}; allowed: ['.png']")
    if not _number(settle_s) or settle_s < 0:
        raise ValueError(f"settle_s = {settle_s!r}; allowed: a finite number >= 0 s")
    clip = Clip(seconds=1.0, fps=MAX_FPS, width=width, height=height, camera=camera,
                label=False)  # (checks the view)
    physics = body.physics_from_variant()
    physics.step(int(round(settle_s / physics.timestep())))
    cam = _Camera(physics.model.ptr, clip)
    try:
        img = cam.frame(physics.data.ptr)
    finally:
        cam.close()
    import imageio.v3 as iio

    with atomic_path(out) as tmp:
        iio.imwrite(tmp, img, extension=".png", optimize=True)
    return out


# ---------------------------------------------------------------------------------------------
# A gait played open loop.


def gait_clip(gait: str | os.PathLike, out: str | os.PathLike, clip: Clip | None = None, *,
              progress: bool = False, **clip_fields: Any) -> Path:
    """Render ``gait`` (a name in ``data/gaits`` or a gait file's path) played open loop.

    The body is the gait file's body variant from keyframe ``home``; the hips follow the
    CPG's targets at 50 Hz, each held for its 20 ms loop step, exactly as the search scored
    the gait (:func:`tigrillo_lib.gaits.play`). ``clip`` or ``clip_fields`` (fields of
    :class:`Clip`: ``seconds``, ``fps``, ``width``, ``height``, ``camera``, ``label``) say how
    it is rendered. Returns the path written.
    """
    clip = _clip(clip, clip_fields)
    out = check_output(out, clip)
    g = gaits.load_gait(experiments.gait_file(str(gait), where="gait"))
    rollout = gaits.RolloutConfig(duration_s=clip.n_steps * loop.LOOP_DT_S, settle_s=0.0,
                                  nthread=0)
    run = gaits.play(g.params, g.body_variant, rollout, g.cpg_config)
    model = body.model_from_variant(dict(g.body_variant))
    data = mujoco.MjData(model)
    per_step = int(round(loop.LOOP_DT_S / model.opt.timestep))
    cam = _Camera(model, clip, CLIP_SHADOW_PX)
    steps_ = clip.frame_steps()
    try:
        with _writer(out, clip) as write, _progress(steps_.size, f"{g.name}: frames",
                                                        progress) as bar:
            for s in steps_:
                i = s * per_step - 1  # run.qpos[i] is after physics step i + 1
                data.qpos[:] = run.qpos[i]
                mujoco.mj_forward(model, data)
                write(cam.frame(data, f"{g.name}, open loop  t = {run.t_s[i]:.1f} s"))
                bar.update(1)
    finally:
        cam.close()
    return out


# ---------------------------------------------------------------------------------------------
# A saved controller replayed closed loop.


def controller_clip(controller: str | os.PathLike, out: str | os.PathLike,
                    seconds: float = 6.0,
                    disturbances: Sequence[loop.Disturbance | dict] = (), *,
                    seed: int | None = None, warmup_s: float = 4.0, sensors_cut: bool = False,
                    progress: bool = False, **clip_fields: Any) -> tuple[Path, loop.Trace]:
    """Render a saved controller replayed closed loop for ``seconds`` of free run.

    ``controller``, ``seed``, ``warmup_s``, ``disturbances`` (times from the start of the
    free run) and ``sensors_cut`` are :func:`tigrillo_lib.experiments.run_controller`'s;
    ``clip_fields`` are :class:`Clip`'s besides ``seconds`` (``fps``, ``width``, ``height``,
    ``camera``, ``label``). Returns the path written and the replay's trace (that of
    ``run_controller`` with the same arguments). A replay that stops early (a physics error,
    a diverged readout) raises ``RuntimeError`` naming why, and writes nothing.
    """
    clip = _clip(None, {"seconds": seconds, **clip_fields})
    out = check_output(out, clip)
    dist = [d if isinstance(d, loop.Disturbance) else loop.disturbance_from_dict(d)
            for d in disturbances]
    n_warm = loop.steps(warmup_s) if _number(warmup_s) else 0  # run_controller checks it
    wanted = {int(n_warm + s) for s in clip.frame_steps()}
    cams: dict[int, _Camera] = {}
    frames = []
    with contextlib.ExitStack() as stack, _progress(len(wanted), "frames", progress) as bar:
        write = stack.enter_context(_writer(out, clip))

        def on_step(cl: loop.ClosedLoop, n: int, label: str) -> None:
            if n not in wanted:
                return
            ph = cl.physics[0]
            cam = cams.get(id(cl))
            if cam is None:
                cam = cams[id(cl)] = _Camera(ph.model.ptr, clip, CLIP_SHADOW_PX)
            t = (n - n_warm) * loop.LOOP_DT_S
            write(cam.frame(ph.data.ptr, f"t = {t:.1f} s  {label}".rstrip()))
            frames.append(n)
            bar.update(1)

        try:
            trace = experiments.run_controller(controller, clip.n_steps * loop.LOOP_DT_S,
                                               seed, dist, sensors_cut=sensors_cut,
                                               warmup_s=warmup_s, progress=progress,
                                               on_step=on_step)
            if trace.status != "ok":
                raise RuntimeError(f"the replay of {controller} stopped: {trace.status} at "
                                   f"t = {trace.stopped_at_s} s ({trace.reason}); no clip "
                                   "written")
        finally:
            for cam in cams.values():
                cam.close()
    if len(frames) != len(wanted):  # a bug: every frame's step ran
        raise RuntimeError(f"rendered {len(frames)} of {len(wanted)} frames")
    return out, trace


def _clip(clip: Clip | None, fields: dict[str, Any]) -> Clip:
    if clip is not None and fields:
        raise ValueError(f"give a Clip or its fields, not both (got fields {sorted(fields)})")
    if clip is not None:
        return clip
    unknown = sorted(set(fields) - set(Clip.__dataclass_fields__))
    if unknown:
        raise ValueError(f"unknown clip field(s) {unknown}; allowed: "
                         f"{sorted(Clip.__dataclass_fields__)}")
    return Clip(**fields)


# ---------------------------------------------------------------------------------------------
# The command line.


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m tigrillo_lib.video",
        description="Render a Tigrillo clip offscreen (EGL) to MP4 or GIF: a gait file played "
                    "open loop (--gait), or a saved controller replayed closed loop "
                    "(--controller, with disturbances).",
        epilog="Examples:\n"
               "  python -m tigrillo_lib.video --gait walking -o walk.gif --seconds 6 --fps 12\n"
               "  python -m tigrillo_lib.video --controller ctrl.npz --push 2 --flip 4 "
               "-o replay.mp4\n"
               "Disturbance times count from the start of the free run (after --warmup).",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--gait", help="a gait name in data/gaits (walking, bounding, ...) or the "
                                    "path of a gait file (*.json), played open loop")
    src.add_argument("--controller", help="a saved controller (the .npz or its stem, as "
                                          "experiments.save_controller wrote it), replayed "
                                          "closed loop")
    src.add_argument("--still", metavar="PNG", help="only a picture of the standing robot "
                                                    "(the model card's; --camera, --width, "
                                                    "--height apply; default camera free, "
                                                    "480 x 320)")
    p.add_argument("-o", "--output",
                   help="the clip to write (with --gait or --controller); its extension picks "
                        f"the format: {', '.join(FORMATS)}")
    d = Clip()
    p.add_argument("--seconds", type=float, default=d.seconds,
                   help=f"length of the clip, s (default {d.seconds:g}; a replay: of its free run)")
    p.add_argument("--fps", type=float, default=d.fps,
                   help=f"frames per second, at most {MAX_FPS:g} (default {d.fps:g})")
    p.add_argument("--width", type=int, default=None, help=f"pixels (default {d.width})")
    p.add_argument("--height", type=int, default=None, help=f"pixels (default {d.height})")
    p.add_argument("--camera", default=None,
                   help=f"one of {', '.join(CAMERAS)} (default {d.camera}: tracks the robot "
                        "from its side)")
    p.add_argument("--no-label", action="store_true", help="no time/disturbance label")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    r = p.add_argument_group("replays (--controller only)")
    r.add_argument("--seed", type=int, default=None,
                   help="the reservoir seed to replay (default: the first it was trained with)")
    r.add_argument("--warmup", type=float, default=None,
                   help="seconds of CPG-driven warm-up before the free run (default 4)")
    r.add_argument("--push", type=float, action="append", default=[], metavar="START_S",
                   help="a push on the torso from START_S (repeatable); see --push-force, "
                        "--push-duration")
    r.add_argument("--push-force", type=float, nargs=3, default=(0.0, 20.0, 0.0),
                   metavar=("FX", "FY", "FZ"), help="world-frame force of each push, N "
                                                    "(default 0 20 0: sideways)")
    r.add_argument("--push-duration", type=float, default=0.2, help="s (default 0.2)")
    r.add_argument("--flip", type=float, action="append", default=[], metavar="START_S",
                   help="onto its back from START_S, then righted (repeatable)")
    r.add_argument("--flip-duration", type=float, default=3.0, help="s (default 3)")
    r.add_argument("--disturbance", action="append", default=[], metavar="JSON",
                   help='any disturbance as JSON, e.g. \'{"kind": "lift", "start_s": 2}\' '
                        f"(kinds: {', '.join(sorted(loop.DISTURBANCES))}; repeatable)")
    r.add_argument("--sensors-cut", action="store_true", help="the sensor input held at 0")
    return p


def _disturbances(args: argparse.Namespace) -> list[loop.Disturbance]:
    out: list[loop.Disturbance] = [
        loop.Push(start_s=t, duration_s=args.push_duration, force_N=tuple(args.push_force))
        for t in args.push]
    out += [loop.Flip(start_s=t, duration_s=args.flip_duration) for t in args.flip]
    for text in args.disturbance:
        try:
            spec = json.loads(text)
        except json.JSONDecodeError as e:
            raise ValueError(f"--disturbance = {text!r} is not JSON ({e}); allowed: an object "
                             'such as {"kind": "push", "start_s": 2}') from None
        if not isinstance(spec, dict):
            raise ValueError(f"--disturbance = {text!r}; allowed: a JSON object with 'kind'")
        out.append(loop.disturbance_from_dict(spec))
    return out


def main(argv: Sequence[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    view = {k: getattr(args, k) for k in ("width", "height", "camera")
            if getattr(args, k) is not None}
    fields = {"seconds": args.seconds, "fps": args.fps, **view, "label": not args.no_label}
    try:
        if args.still is not None:
            out = still(args.still, **view)
        elif args.output is None:
            raise ValueError("-o/--output is missing; allowed: a path ending "
                             f"{' or '.join(FORMATS)}")
        elif args.gait is not None:
            replay_only = [f"--{k.replace('_', '-')}" for k in ("push", "flip", "disturbance",
                                                               "sensors_cut")
                           if getattr(args, k)]
            replay_only += [f"--{k}" for k in ("seed", "warmup") if getattr(args, k) is not None]
            if replay_only:
                raise ValueError(f"{', '.join(replay_only)} given with --gait; allowed: "
                                 "these only with --controller (a replay)")
            out = gait_clip(args.gait, args.output, progress=not args.quiet, **fields)
        else:
            seconds = fields.pop("seconds")
            out, _ = controller_clip(args.controller, args.output, seconds, _disturbances(args),
                                     seed=args.seed,
                                     **({} if args.warmup is None else {"warmup_s": args.warmup}),
                                     sensors_cut=args.sensors_cut, progress=not args.quiet,
                                     **fields)
    except (ValueError, FileNotFoundError, RuntimeError) as e:
        parser.error(str(e))
    print(f"wrote {out} ({out.stat().st_size / 1e3:.0f} kB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
