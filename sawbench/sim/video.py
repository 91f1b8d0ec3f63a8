"""A short video of one simulated trial, rendered offscreen (``sawbench simulate --video``).

The trial is re-run with its own seed (trials are deterministic), and a frame is grabbed
at the video's rate from a camera that follows the robot's base. Offscreen OpenGL comes
from EGL or OSMesa (``MUJOCO_GL=egl`` / ``osmesa``). MuJoCo picks its OpenGL backend
when it is first imported, so when the running process has no offscreen backend the
rendering runs in a fresh Python process with ``MUJOCO_GL`` set, trying EGL, then OSMesa.
MP4 needs ``imageio`` + ``imageio-ffmpeg``, GIF ``Pillow`` (``pip install 'sawbench[video]'``).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

from ..errors import NotAvailable, SawbenchError, SimulationError

OFFSCREEN_BACKENDS = ("egl", "osmesa")


class RenderingUnavailable(SimulationError):
    """No offscreen OpenGL (EGL or OSMesa) could be used on this machine."""


def _active_backend() -> str | None:
    """The offscreen backend this process's MuJoCo was imported with, if any."""
    try:
        from mujoco.rendering.classic import gl_context
    except ImportError:
        return None
    backend = getattr(gl_context, "_MUJOCO_GL", "")
    return backend if backend in OFFSCREEN_BACKENDS and hasattr(gl_context, "GLContext") else None


def default_video_path(campaign_dir: str | Path, trial_id: str, fmt: str = "mp4") -> Path:
    """``<campaign>/videos/<trial_id>.<fmt>``."""
    return Path(campaign_dir) / "videos" / f"{trial_id}.{fmt}"


class _FrameWriter:
    """Streams RGB frames to an MP4 (imageio-ffmpeg) or collects them for a GIF (Pillow)."""

    def __init__(self, path: Path, fps: float):
        self.path, self.fps, self.frames = path, fps, 0
        self._gif: list = []
        self._writer = None
        if path.suffix.lower() == ".gif":
            try:
                import PIL.Image  # noqa: F401
            except ImportError:
                raise NotAvailable("writing a GIF of a trial", "video") from None
        elif path.suffix.lower() == ".mp4":
            try:
                import imageio.v2 as imageio
                import imageio_ffmpeg  # noqa: F401
            except ImportError:
                raise NotAvailable("writing an MP4 of a trial", "video") from None
            self._writer = imageio.get_writer(str(path), fps=fps, codec="libx264", quality=7,
                                              macro_block_size=16, ffmpeg_log_level="error")
        else:
            raise SimulationError(f"video file {path}: expected a .mp4 or .gif name")

    def add(self, frame) -> None:
        self.frames += 1
        if self._writer is not None:
            self._writer.append_data(frame)
        else:
            from PIL import Image
            self._gif.append(Image.fromarray(frame))

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()
        elif self._gif:
            self._gif[0].save(self.path, save_all=True, append_images=self._gif[1:],
                              duration=int(round(1000 / self.fps)), loop=0)


def _render_here(campaign_dir: Path, trial_id: str, out: Path, robot: str | None, controller: str | None,
                 seed: int | None, fps: float, width: int, height: int) -> dict:
    """Render in this process (its MuJoCo must already use an offscreen backend)."""
    import mujoco

    from ..campaign import load_campaign
    from .targets import DEFAULT_ROBOT, controller_specs, task_for
    from .worker import run_task

    campaign = load_campaign(campaign_dir)
    row = campaign.trial(trial_id)
    spec = controller_specs(campaign, controller).get(row.controller)
    if spec is None:
        raise SimulationError(f"trial {trial_id} is run by controller {row.controller!r}; "
                              f"give --controller {row.controller}=SPEC")
    task = task_for(campaign, row, robot or campaign.robot or DEFAULT_ROBOT, spec,
                    campaign.seed if seed is None else seed)
    out.parent.mkdir(parents=True, exist_ok=True)
    writer = _FrameWriter(out, fps)
    state: dict = {"renderer": None, "next_t": 0.0}

    def grab(sim_robot) -> None:
        t = float(sim_robot.data.time)
        if t + 1e-9 < state["next_t"]:
            return
        state["next_t"] += 1.0 / fps
        if state["renderer"] is None:
            m = sim_robot.model
            m.vis.global_.offwidth = max(m.vis.global_.offwidth, width)
            m.vis.global_.offheight = max(m.vis.global_.offheight, height)
            state["renderer"] = mujoco.Renderer(m, height, width)
            cam = mujoco.MjvCamera()
            cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
            cam.trackbodyid = int(sim_robot.base_id)
            cam.distance, cam.elevation, cam.azimuth = 3.5, -15.0, 135.0
            state["camera"] = cam
        renderer = state["renderer"]
        renderer.update_scene(sim_robot.data, camera=state["camera"])
        writer.add(renderer.render())

    try:
        rows = _policy_rows(campaign, trial_id, task.robot)
        if rows > 1:   # the trial as a lock-step batch runs it (sim.policy_rows of its record)
            from dataclasses import replace

            from .lockstep import LockstepEngine
            engine = LockstepEngine(1, rows)
            engine.add(replace(task, policy_rows=rows), observer=grab)
            (result,) = engine.run([])
            if "error" in result:
                raise result["error"]
        else:
            result = run_task(task, observer=grab)
    finally:
        if state["renderer"] is not None:
            state["renderer"].close()  # OSMesa fails if left to the garbage collector
        writer.close()
    return {"path": str(out), "frames": writer.frames, "status": result["status"], "notes": result["notes"]}


def _policy_rows(campaign, trial_id: str, robot_spec: str) -> int:
    """Rows of the policy calls the trial was recorded with (``sim.policy_rows``), else those a
    simulate run would use now (the robot profile's batch)."""
    from ..records import Store
    from .batching import POLICY_ROWS
    from .targets import profile_batch

    with Store.open(campaign.path) as store:
        rec = store.current().get(trial_id)
    if rec is not None and rec.source == "sim" and rec.sim:
        return int(rec.sim.get("policy_rows", 1))
    return POLICY_ROWS if profile_batch(robot_spec) > 1 else 1


def render_trial_video(campaign_dir: str | Path, trial_id: str, out: str | Path | None = None, *,
                       robot: str | None = None, controller: str | None = None, seed: int | None = None,
                       fps: float = 25.0, width: int = 640, height: int = 480) -> dict:
    """Re-run one trial and write a video of it; returns ``{path, frames, status, notes, backend}``.

    ``out`` ends in ``.mp4`` or ``.gif`` (default ``<campaign>/videos/<trial_id>.mp4``).
    Raises :class:`RenderingUnavailable` when neither EGL nor OSMesa works here.
    """
    campaign_dir = Path(campaign_dir)
    out = Path(out) if out is not None else default_video_path(campaign_dir, trial_id)
    backend = _active_backend()
    if backend is not None:
        info = _render_here(campaign_dir, trial_id, out, robot, controller, seed, fps, width, height)
        return {**info, "backend": backend}
    requested = os.environ.get("MUJOCO_GL", "").lower()
    candidates = [requested] if requested in OFFSCREEN_BACKENDS else list(OFFSCREEN_BACKENDS)
    failures = []
    for name in candidates:
        args = [sys.executable, "-m", "sawbench.sim.video", str(campaign_dir), trial_id, str(out),
                "--fps", str(fps), "--width", str(width), "--height", str(height)]
        for flag, value in (("--robot", robot), ("--controller", controller), ("--seed", seed)):
            if value is not None:
                args += [flag, str(value)]
        proc = subprocess.run(args, env={**os.environ, "MUJOCO_GL": name}, capture_output=True, text=True)
        lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
        if proc.returncode == 0 and lines:
            return {**json.loads(lines[-1]), "backend": name}
        if proc.returncode == 3:  # a sawbench error (bad trial id, controller, ...): not a GL problem
            raise SimulationError(proc.stderr.strip().splitlines()[-1] if proc.stderr.strip() else "rendering failed")
        tail = (proc.stderr.strip().splitlines() or ["no output"])[-1]
        failures.append(f"MUJOCO_GL={name}: {tail}")
    raise RenderingUnavailable(
        "cannot render offscreen: no usable OpenGL backend. Install EGL (e.g. Debian's libegl1) or OSMesa "
        "(libosmesa6) and retry, or set MUJOCO_GL=egl|osmesa; tried:\n  " + "\n  ".join(failures))


def main(argv: list[str] | None = None) -> int:
    """Child-process entry: render with the backend given by ``MUJOCO_GL``."""
    parser = argparse.ArgumentParser(prog="python -m sawbench.sim.video")
    parser.add_argument("campaign")
    parser.add_argument("trial_id")
    parser.add_argument("out")
    parser.add_argument("--robot")
    parser.add_argument("--controller")
    parser.add_argument("--seed", type=int)
    parser.add_argument("--fps", type=float, default=25.0)
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    a = parser.parse_args(argv)
    if _active_backend() is None:
        print(f"MUJOCO_GL={os.environ.get('MUJOCO_GL', '')!r} is not an offscreen backend", file=sys.stderr)
        return 1
    try:
        info = _render_here(Path(a.campaign), a.trial_id, Path(a.out), a.robot, a.controller, a.seed,
                            a.fps, a.width, a.height)
    except SawbenchError as exc:
        print(str(exc).replace("\n", " "), file=sys.stderr)
        return 3
    except Exception as exc:
        print(f"{type(exc).__name__}: {exc}".replace("\n", " "), file=sys.stderr)
        return 1
    print(json.dumps(info))
    return 0


if __name__ == "__main__":
    sys.exit(main())
