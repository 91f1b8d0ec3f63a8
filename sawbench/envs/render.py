"""RGB frames of a training robot (``render_mode="rgb_array"``): MuJoCo's offscreen renderer.

The camera follows the base from 3 m, 15° above the horizon, from the robot's side.
Offscreen OpenGL (EGL or OSMesa) is chosen by MuJoCo when it is first imported: set
``MUJOCO_GL=egl`` (or ``osmesa``) in the environment of a headless process.
"""
from __future__ import annotations

import os

import mujoco

from ..sim.video import RenderingUnavailable


def offscreen_available() -> bool:
    """True when this process's MuJoCo can render offscreen: EGL or OSMesa chosen at its
    import (``MUJOCO_GL``), or GLFW with a display."""
    try:
        from mujoco.rendering.classic import gl_context
    except ImportError:
        return False
    backend = getattr(gl_context, "_MUJOCO_GL", "")
    if backend in ("egl", "osmesa"):
        return True
    return backend in ("", "glfw", "glx", "enable", "enabled", "on", "true", "1") and bool(os.environ.get("DISPLAY"))


class Camera:
    """A tracking camera and an offscreen renderer, created at the first frame."""

    def __init__(self, robot, width: int = 640, height: int = 480):
        self.width, self.height = int(width), int(height)
        self._renderer = None
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        cam.trackbodyid = int(robot.base_id)
        cam.distance, cam.elevation, cam.azimuth = 3.0, -15.0, 90.0
        self.camera = cam

    def frame(self, robot):
        """The current frame of ``robot`` as a ``(height, width, 3)`` uint8 array."""
        if self._renderer is None:
            if not offscreen_available():
                raise RenderingUnavailable("rgb_array rendering needs offscreen OpenGL: set MUJOCO_GL=egl (or "
                                           "MUJOCO_GL=osmesa) in the environment before Python starts")
            m = robot.model
            m.vis.global_.offwidth = max(int(m.vis.global_.offwidth), self.width)
            m.vis.global_.offheight = max(int(m.vis.global_.offheight), self.height)
            try:
                self._renderer = mujoco.Renderer(m, self.height, self.width)
            except Exception as exc:   # no OpenGL context: MuJoCo raises FatalError or a ctypes error
                raise RenderingUnavailable(f"rgb_array rendering needs offscreen OpenGL ({exc}); set MUJOCO_GL=egl "
                                           "or MUJOCO_GL=osmesa in the environment before Python starts") from None
        self._renderer.update_scene(robot.data, camera=self.camera)
        return self._renderer.render()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
