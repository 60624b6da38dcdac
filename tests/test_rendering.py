"""Rendering the same way for every env id: video through Gymnasium's RecordVideo, 'human' mode
on a display (a virtual one, Xvfb, where installed) and off screen, with one warning, without
one."""

import contextlib
import os
import select
import shutil
import subprocess
import sys
import time
import warnings

import gymnasium as gym
import numpy as np
import pytest
from registry import SMALL

import logmppi_gym  # noqa: F401
from logmppi_gym.envs import ENV_IDS


def test_every_env_id_has_small_settings_here():
    assert set(SMALL) == set(ENV_IDS)


@pytest.mark.parametrize("env_id", sorted(ENV_IDS))
def test_rgb_array_frames_are_uint8_images_that_follow_the_state(env_id):
    env = gym.make(env_id, render_mode="rgb_array", **SMALL[env_id])
    assert env.metadata["render_fps"] == 50  # the control rate, dt = 0.02 s
    env.reset(seed=0)
    before = env.render()
    for _ in range(25):
        env.step(env.action_space.high)
    after = env.render()
    assert before.ndim == 3 and before.shape[2] == 3 and before.dtype == np.uint8
    assert after.shape == before.shape and (after != before).any()
    env.close()


@pytest.mark.parametrize("env_id", sorted(ENV_IDS))
def test_every_label_lies_inside_the_frame(env_id):
    import matplotlib.text

    env = gym.make(env_id, render_mode="rgb_array", **SMALL[env_id])
    env.reset(seed=0)
    for _ in range(10):
        env.step(env.action_space.low)  # the longest numbers: negative speeds
    frame = env.render()
    figure = env.unwrapped._viewer.canvas.figure
    renderer = figure.canvas.get_renderer()
    texts = [t for t in figure.findobj(matplotlib.text.Text) if t.get_visible() and t.get_text()]
    assert texts
    for text in texts:
        box = text.get_window_extent(renderer)
        assert box.x0 >= 2 and box.y0 >= 2, text.get_text()
        assert box.x1 <= frame.shape[1] - 2 and box.y1 <= frame.shape[0] - 2, text.get_text()
    env.close()


@pytest.mark.parametrize("env_id", sorted(ENV_IDS))
def test_record_video_writes_a_video(env_id, tmp_path):
    pytest.importorskip("moviepy")
    env = gym.make(env_id, render_mode="rgb_array", **SMALL[env_id])
    env = gym.wrappers.RecordVideo(
        env, str(tmp_path), episode_trigger=lambda episode: True, video_length=15
    )
    env.reset(seed=0)
    for _ in range(20):
        env.step(env.action_space.sample())
    env.close()
    videos = list(tmp_path.glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 1000


@pytest.mark.parametrize("env_id", sorted(ENV_IDS))
def test_human_mode_without_a_display_warns_once_and_draws_off_screen(env_id, monkeypatch):
    from logmppi_gym.envs import rendering

    monkeypatch.setattr(rendering.sys, "platform", "linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(rendering, "_warned_headless", False)
    with pytest.warns(UserWarning, match="without a display"):
        env = gym.make(env_id, render_mode="human", **SMALL[env_id])
    env.reset(seed=0)
    env.step(env.action_space.sample())  # 'human' draws at every step
    assert env.render() is None
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # said once per process, not per env
        gym.make(env_id, render_mode="human", **SMALL[env_id]).close()
    env.close()


HUMAN_SCRIPT = """
import sys
import gymnasium as gym, matplotlib.pyplot as plt
import logmppi_gym
for env_id, kwargs in {cases!r}:
    env = gym.make(env_id, render_mode="human", **kwargs)
    env.reset(seed=0)
    for _ in range(3):
        env.step(env.action_space.sample())
        assert env.render() is None
    assert plt.get_fignums(), "no window was opened"
    env.close()
    print("shown", env_id, flush=True)
"""


@contextlib.contextmanager
def virtual_display():
    """A free display from Xvfb itself (``-displayfd``: the server picks an unused number and
    writes it once it accepts connections), so there is no guessed number and no sleep."""
    read_end, write_end = os.pipe()
    server = subprocess.Popen(
        ["Xvfb", "-displayfd", str(write_end), "-screen", "0", "800x600x24", "-nolisten", "tcp"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        pass_fds=(write_end,),
    )
    os.close(write_end)
    number = b""
    deadline = time.monotonic() + 30.0
    while not number.endswith(b"\n"):
        ready, _, _ = select.select([read_end], [], [], max(deadline - time.monotonic(), 0))
        chunk = os.read(read_end, 16) if ready else b""
        if not chunk:
            server.kill()
            pytest.skip("Xvfb did not start (no display number within 30 s)")
        number += chunk
    os.close(read_end)
    try:
        yield f":{int(number)}"
    finally:
        server.terminate()
        server.wait(timeout=10)


@pytest.fixture(scope="module")
def human_windows():
    """Every env id opens its window in one process on a virtual display (Xvfb), so that the
    interpreter starts once; the ids that showed theirs, and the process's stderr."""
    if shutil.which("Xvfb") is None:
        pytest.skip("Xvfb is not installed (Debian: apt-get install xvfb)")
    with virtual_display() as display:
        env = {**os.environ, "DISPLAY": display, "MPLBACKEND": "TkAgg"}
        cases = [(env_id, SMALL[env_id]) for env_id in sorted(ENV_IDS)]
        result = subprocess.run([sys.executable, "-c", HUMAN_SCRIPT.format(cases=cases)],
                                env=env, capture_output=True, text=True, timeout=300)  # fmt: skip
    shown = {line.split()[1] for line in result.stdout.splitlines() if line.startswith("shown")}
    return shown, result.stderr[-2000:]


@pytest.mark.slow
@pytest.mark.parametrize("env_id", sorted(ENV_IDS))
def test_human_mode_opens_a_window_on_a_display(env_id, human_windows):
    shown, stderr = human_windows
    assert env_id in shown, stderr
