"""`evaluate --view`: the walk replayed in MuJoCo's passive viewer, here on a private Xvfb display
(skipped with the reason where Xvfb is missing or GLFW cannot open a window on it), and the one
line where there is no display."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import threading
import time

import pytest

from mjxcpg.cli.main import main

WALKER = "0.7648,0.6980,0.0975,0.2932,0.6865,0.2626,-0.0190,0.2211,-0.2239,0.5038"
HORIZON = 50  # 0.5 s of walk: a 2 s replay loops over it
WALK = ["evaluate", "--params", WALKER, "--backend", "native", "--horizon", str(HORIZON)]


def _one_error_line(capsys) -> str:
    captured = capsys.readouterr()
    lines = [ln for ln in captured.err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("mjxcpg: error: "), captured.err
    assert captured.out == ""  # refused before the walk: no reward line
    return lines[0]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="DISPLAY is X11's and Wayland's")
def test_view_without_a_display_is_one_line_exit_2(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main([*WALK, "--view"]) == 2
    line = _one_error_line(capsys)
    assert "--view needs a display" in line and "DISPLAY" in line


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="DISPLAY is X11's and Wayland's")
def test_view_on_a_display_that_is_not_there_names_it(monkeypatch, capsys):
    monkeypatch.setenv("DISPLAY", ":7357")  # no X server answers there
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main([*WALK, "--view"]) == 2
    line = _one_error_line(capsys)
    assert "--view needs a display" in line and ":7357" in line


def _env(display: str, **extra: str) -> dict[str, str]:
    """This environment with the display set and no offscreen GL forced (the CLI's choice)."""
    drop = {"MUJOCO_GL", "PYOPENGL_PLATFORM", "WAYLAND_DISPLAY", "MJXCPG_VIEW_SECONDS"}
    env = {k: v for k, v in os.environ.items() if k not in drop}
    return {**env, "DISPLAY": display, **extra}


@pytest.fixture(scope="module")
def display():
    """A private Xvfb display (it picks a free number), where GLFW opens a window."""
    if not shutil.which("Xvfb"):
        pytest.skip("Xvfb is not installed (Debian: apt-get install xvfb)")
    read, write = os.pipe()
    xvfb = subprocess.Popen(
        ["Xvfb", "-displayfd", str(write), "-screen", "0", "1024x768x24", "-nolisten", "tcp"],
        pass_fds=(write,),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    os.close(write)
    try:
        with os.fdopen(read) as fd:
            number = fd.readline().strip()
        if not number:
            pytest.skip(f"Xvfb did not start (exit code {xvfb.poll()})")
        name = f":{number}"
        probe = subprocess.run(
            [sys.executable, "-c", "from mjxcpg.media.view import check_display; check_display()"],
            env=_env(name),
            capture_output=True,
            text=True,
            timeout=120,
        )
        if probe.returncode != 0:
            why = (probe.stderr.strip().splitlines() or ["no reason given"])[-1]
            pytest.skip(f"GLFW cannot open a window on Xvfb: {why}")
        yield name
    finally:
        xvfb.terminate()
        xvfb.wait(timeout=10)


# Runs the CLI with the viewer's sync counted: how many frames it was handed, and over how long.
COUNTING = """
import sys, time
import mujoco.viewer
from mjxcpg.cli.main import main

launch, synced = mujoco.viewer.launch_passive, []

def counting(*args, **kwargs):
    handle = launch(*args, **kwargs)
    sync = handle.sync
    def counted(*a, **k):
        synced.append(time.perf_counter())
        return sync(*a, **k)
    handle.sync = counted
    return handle

mujoco.viewer.launch_passive = counting
code = main(sys.argv[1:])
print("synced", len(synced), synced[-1] - synced[0] if synced else 0.0)
sys.exit(code)
"""


def test_view_replays_the_walk_at_real_time_in_a_loop(display):
    seconds = 2.0
    run = subprocess.run(
        [sys.executable, "-c", COUNTING, *WALK, "--view"],
        env=_env(display, MJXCPG_VIEW_SECONDS=str(seconds)),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr
    out = run.stdout.splitlines()
    assert out[0].startswith("reward ") and out[1].startswith("gait: ")  # the verdict first
    assert "replaying the walk in the viewer" in run.stderr
    _, frames, span = out[-1].split()
    frames, span = int(frames), float(span)
    assert frames >= 10  # frames reached the viewer
    assert frames <= seconds / 0.01 + 10  # at most one frame per 10 ms row: real time
    assert span > 1.5 * HORIZON * 0.01  # past the walk's end: the replay looped


def test_ctrl_c_closes_the_viewer_with_exit_code_130(display):
    # The console script, with Ctrl-C's KeyboardInterrupt restored: a shell's background job
    # ignores SIGINT, and its children inherit that. No limit: it runs until Ctrl-C.
    script = (
        "import signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
        "from mjxcpg.cli.main import main; sys.exit(main())"
    )
    proc = subprocess.Popen(
        [sys.executable, "-u", "-c", script, *WALK, "--view"],
        env=_env(display),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    guard = threading.Timer(240, proc.kill)  # whatever happens, the process ends
    guard.start()
    try:
        seen = []
        for line in proc.stderr:
            seen.append(line)
            if line.startswith("replaying the walk"):  # the window is open
                break
        assert seen and seen[-1].startswith("replaying"), "".join(seen)
        time.sleep(1.0)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        guard.cancel()
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, "".join(seen) + err
    assert err.strip().splitlines()[-1] == "mjxcpg: interrupted"
    assert out.startswith("reward ")
