"""A walk replayed in MuJoCo's interactive viewer, at real time, until its window is closed.

The walk is computed first (`Evaluator.trace`); `replay` then shows its qpos rows in the passive
viewer (`mujoco.viewer.launch_passive`), one row per control period of wall time, over and over,
the camera following the torso. The viewer draws through GLFW into a desktop window, so it needs
a display (X11 or Wayland); the offscreen backends of `render.py` (OSMesa, EGL) do not serve it.
`check_display` says why no window can be opened before any work starts: a viewer that fails to
open its window in its own thread would leave `launch_passive` waiting for it for ever.

`replay(..., seconds=...)` stops on its own after that much replay; the CLI reads it from
`MJXCPG_VIEW_SECONDS` (for tests and demos). Otherwise it runs until the window is closed, or
Ctrl-C (KeyboardInterrupt, which closes the window and propagates).
"""

from __future__ import annotations

import os
import sys
import threading
import time
from collections.abc import Callable

import numpy as np

from mjxcpg.media.render import RenderError

SECONDS_ENV = "MJXCPG_VIEW_SECONDS"


class ViewError(RenderError):
    """No window can be opened for the interactive viewer (no display, no GLFW, no GL)."""


def seconds_from_env() -> float | None:
    """The replay limit in `MJXCPG_VIEW_SECONDS`, seconds; None where it is unset or empty."""
    text = os.environ.get(SECONDS_ENV, "").strip()
    if not text:
        return None
    try:
        value = float(text)
    except ValueError:
        raise ViewError(f"{SECONDS_ENV}={text!r} is not a number of seconds") from None
    if not value > 0:
        raise ViewError(f"{SECONDS_ENV}={text!r} must be positive")
    return value


def check_display() -> None:
    """Raise ViewError unless a GLFW window with an OpenGL context can be opened here."""
    if sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        raise ViewError("DISPLAY and WAYLAND_DISPLAY are unset")
    try:
        import glfw
    except Exception as err:  # the package comes with mujoco; its library may not load
        raise ViewError(f"GLFW does not load: {err}") from None
    said: list[str] = []  # GLFW's own words, for the one line (not a warning as well)
    previous = glfw.set_error_callback(lambda _code, text: said.append(text.decode()))
    try:
        window = None
        if glfw.init():
            glfw.window_hint(glfw.VISIBLE, glfw.FALSE)
            window = glfw.create_window(32, 32, "mjxcpg", None, None)
            glfw.default_window_hints()
        if not window:
            where = os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY") or "?"
            why = "; ".join(said) or "GLFW cannot open a window"
            raise ViewError(f"cannot open a window on display {where}: {why}")
        glfw.destroy_window(window)
    finally:
        glfw.set_error_callback(previous)


def _follow_torso(model, cam) -> None:
    import mujoco

    torso = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "torso")
    if torso < 0:
        return  # another model: the viewer's own camera
    cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
    cam.trackbodyid = torso
    cam.distance, cam.azimuth, cam.elevation = 1.6, 130.0, -15.0


def replay(
    model,
    qpos: np.ndarray,
    control_dt: float,
    seconds: float | None = None,
    on_open: Callable[[], None] | None = None,
) -> int:
    """Show a walk's qpos rows (T, nq) in the passive viewer at real time, looping.

    Row i of each pass is shown i·control_dt after the pass began (rows are skipped, never
    shown early, when drawing falls behind). Runs until the window is closed, or for `seconds`
    of replay; `on_open` is called once the window is open. Returns how many frames were handed
    to the viewer.
    """
    import mujoco
    import mujoco.viewer

    qpos = np.atleast_2d(np.asarray(qpos, dtype=float))
    data = mujoco.MjData(model)
    data.qpos[:] = qpos[0]
    mujoco.mj_forward(model, data)
    before = set(threading.enumerate())
    try:
        handle = mujoco.viewer.launch_passive(model, data)
    except RuntimeError as err:  # macOS outside mjpython, a GL failure
        raise ViewError(f"the viewer does not start: {err}") from None
    # The viewer's own thread: joined after closing, or the interpreter's exit can tear GLFW
    # down under it (a crash at exit, seen under Xvfb).
    threads = [t for t in threading.enumerate() if t not in before]
    frames = 0
    try:
        with handle.lock():
            _follow_torso(model, handle.cam)
        if on_open is not None:
            on_open()
        start = time.perf_counter()
        while handle.is_running():
            begun = time.perf_counter()
            shown = -1
            while handle.is_running():
                now = time.perf_counter()
                if seconds is not None and now - start >= seconds:
                    return frames
                i = int((now - begun) / control_dt)
                if i >= len(qpos):
                    break
                if i != shown:
                    with handle.lock():
                        data.qpos[:] = qpos[i]
                        mujoco.mj_forward(model, data)
                    handle.sync()
                    frames, shown = frames + 1, i
                time.sleep(max(0.0, begun + (i + 1) * control_dt - time.perf_counter()))
        return frames
    finally:
        handle.close()
        for t in threads:
            t.join(timeout=10)
