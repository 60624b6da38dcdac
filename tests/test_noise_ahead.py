"""The helper thread that draws the next iteration's noise between iterations
(:mod:`logmppi_gym.agents.fused.ahead`): the rows it draws are the driver's, bit for bit, and a
seeded episode is the same with and without it."""

import gc
import multiprocessing
import pickle
import threading
import time

import numba
import numpy as np
import pytest

from logmppi_gym.agents import fused
from logmppi_gym.agents.config import MPPIConfig
from logmppi_gym.agents.controller import MPPIController
from logmppi_gym.agents.fused import ahead
from logmppi_gym.agents.kernels import standard_noise
from logmppi_gym.agents.presets import preset
from logmppi_gym.bench import cases as bench
from logmppi_gym.bench.cases import paper_costmap
from logmppi_gym.envs.cartpole import CartPoleProblem
from logmppi_gym.envs.navigation import NavigationProblem
from logmppi_gym.planning import BlockUpdates

pytestmark = pytest.mark.skipif(not ahead.available(), reason="the helper needs x86-64 Linux")

HELPER = "logmppi-gym noise ahead"
MU = np.array([0.3, -0.2], np.float32)
STD_LN = np.array([0.5, 0.25], np.float32)


def reference(key, nln, rows, samples):
    out = np.empty((rows, samples), np.float32)
    standard_noise(np.uint64(key), nln, MU, STD_LN, 64, out)
    return out


def wait_for_rows(noise_ahead, rows, timeout=60.0):
    """Sleep until the helper has drawn ``rows`` rows (it runs at idle priority: sleeping frees
    a core for it even when the tests keep the others busy)."""
    deadline = time.monotonic() + timeout
    while noise_ahead._control[ahead._ROWS] < rows:
        assert time.monotonic() < deadline, "the helper drew nothing for a minute"
        time.sleep(0.001)


def assert_draws_all(noise_ahead, key, nln, rows, samples):
    """Wait for the job of ``key`` to finish; its rows are the driver's."""
    wait_for_rows(noise_ahead, rows)
    buffer, drawn = noise_ahead.collect(np.uint64(key))
    assert drawn == rows
    np.testing.assert_array_equal(buffer, reference(key, nln, rows, samples))


def helpers():
    return [t for t in threading.enumerate() if t.name == HELPER]


@pytest.mark.parametrize(("nln", "rows", "samples"), [
    (True, 7, 300), (False, 7, 300), (False, 8, 300), (True, 100, 5), (False, 100, 5)
])  # fmt: skip
def test_the_helper_draws_the_rows_the_driver_would(nln, rows, samples):
    """Every row, an odd count included (Gaussian noise draws rows in pairs), and blocks of
    fewer samples than a vector's lanes."""
    noise_ahead = ahead.NoiseAhead(nln, MU, STD_LN, 64, rows, samples)
    for key in range(20):
        noise_ahead.start(np.uint64(key))
        assert_draws_all(noise_ahead, key, nln, rows, samples)
    noise_ahead.close()


@pytest.mark.parametrize("nln", [True, False])
def test_collect_stops_the_helper_and_returns_the_rows_drawn_so_far(nln):
    rows, samples = 400, 640
    expected = reference(5, nln, rows, samples)
    noise_ahead = ahead.NoiseAhead(nln, MU, STD_LN, 64, rows, samples)
    seen = set()
    for _ in range(20):
        noise_ahead.start(np.uint64(5))
        time.sleep(0.0005 * len(seen))
        buffer, drawn = noise_ahead.collect(np.uint64(5))
        assert 0 <= drawn <= rows
        assert nln or drawn % 2 == 0  # whole pairs
        np.testing.assert_array_equal(buffer[:drawn], expected[:drawn])
        seen.add(drawn)
    # Stopped: nothing moves in the buffer or the row count afterwards.
    before = (buffer.copy(), noise_ahead._control[ahead._ROWS])
    time.sleep(0.01)
    np.testing.assert_array_equal(buffer, before[0])
    assert noise_ahead._control[ahead._ROWS] == before[1]
    noise_ahead.close()


def test_collect_gives_nothing_for_another_key_or_without_a_job():
    noise_ahead = ahead.NoiseAhead(True, MU, STD_LN, 64, 4, 100)
    buffer, drawn = noise_ahead.collect(np.uint64(1))
    assert (buffer.shape, drawn) == ((0, 100), 0)
    noise_ahead.start(np.uint64(1))
    wait_for_rows(noise_ahead, 4)
    buffer, drawn = noise_ahead.collect(np.uint64(2))
    assert (buffer.shape, drawn) == ((0, 100), 0)
    assert noise_ahead.collect(np.uint64(1))[1] == 0  # collected once: the job is over
    noise_ahead.close()


def test_a_new_job_replaces_one_still_running():
    noise_ahead = ahead.NoiseAhead(True, MU, STD_LN, 64, 300, 640)
    noise_ahead.start(np.uint64(1))
    noise_ahead.start(np.uint64(2))
    assert_draws_all(noise_ahead, 2, True, 300, 640)
    noise_ahead.close()


def test_the_helper_leaves_on_close_and_when_collected():
    others = set(helpers())
    noise_ahead = ahead.NoiseAhead(True, MU, STD_LN, 64, 300, 640)
    noise_ahead.start(np.uint64(1))
    (thread,) = set(helpers()) - others
    noise_ahead.close()
    thread.join(30)
    assert not thread.is_alive()
    # Made again on the next job, and gone with the object.
    noise_ahead.start(np.uint64(3))
    wait_for_rows(noise_ahead, 300)
    assert noise_ahead.collect(np.uint64(3))[1] == 300
    noise_ahead.start(np.uint64(4))
    (thread,) = set(helpers()) - others
    del noise_ahead
    gc.collect()
    thread.join(30)
    assert not thread.is_alive()


def test_a_pickled_copy_makes_its_own_helper():
    noise_ahead = ahead.NoiseAhead(False, MU, STD_LN, 64, 6, 200)
    noise_ahead.start(np.uint64(8))
    copy = pickle.loads(pickle.dumps(noise_ahead))
    assert copy.collect(np.uint64(8))[1] == 0  # the job was the original's
    copy.start(np.uint64(8))
    assert_draws_all(copy, 8, False, 6, 200)
    noise_ahead.close()
    copy.close()


def _child_draws(noise_ahead, expected, queue):
    noise_ahead.start(np.uint64(21))
    wait_for_rows(noise_ahead, 6)
    buffer, drawn = noise_ahead.collect(np.uint64(21))
    queue.put((drawn, np.array_equal(buffer, expected)))


def test_a_forked_child_makes_its_own_helper():
    """The child has no helper thread (fork copies only the caller's); it makes one and does
    not wait on its parent's. (numba's parallel kernels refuse to run in a child forked from a
    process that used OpenMP: the reference is drawn here.)"""
    expected = reference(21, True, 6, 200)
    noise_ahead = ahead.NoiseAhead(True, MU, STD_LN, 64, 6, 200)
    noise_ahead.start(np.uint64(20))  # a job posted, maybe running, when the child forks
    context = multiprocessing.get_context("fork")
    queue = context.Queue()
    child = context.Process(target=_child_draws, args=(noise_ahead, expected, queue))
    child.start()
    result = queue.get(timeout=120)
    child.join(60)
    assert child.exitcode == 0
    assert result == (6, True)
    noise_ahead.close()


def _problem(task):
    if task == "cartpole":
        return CartPoleProblem(), np.array([0.1, 0.0, 0.4, 0.0])
    problem = NavigationProblem(1.5)
    obs = bench._nav_obs(paper_costmap())
    problem.update(obs)
    return problem, obs


def _controller(task, scheme, draw_ahead, **kw):
    problem, obs = _problem(task)
    name = "navigation" if task == "navigation" else "cartpole-swingup"
    # An odd horizon: the cartpole's Gaussian pairs then straddle the last step.
    cfg = {**preset(name, scheme), "num_samples": 700, "horizon": 61, "sg_window": 11, **kw}
    return MPPIController(problem, MPPIConfig(**cfg, draw_ahead=draw_ahead), seed=4), obs


@pytest.mark.parametrize("scheme", ["mppi", "log-mppi"])
@pytest.mark.parametrize("task", ["navigation", "cartpole"])
def test_the_driver_uses_the_rows_drawn_ahead_as_its_own(task, scheme):
    """Bit for bit, for any number of rows drawn ahead; and it does read them."""
    controller, obs = _controller(task, scheme, False)
    x0 = controller.problem.update(obs)
    controller.optimize(x0)
    backend = controller.backend
    recipe = backend.recipe
    task_ = controller.problem.lane_task(x0, backend.np_dtype)
    driver = fused.lane_driver(task_.module)
    rows, samples = recipe.nominal.shape[0], controller.config.num_samples
    drawn = np.empty((rows, samples), np.float32)
    standard_noise(recipe.key, recipe.nln, recipe.mu_ln, recipe.std_ln, backend.block, drawn)
    blocks = -(-samples // recipe.block)

    def run(buffer, count):
        out = BlockUpdates(np.empty(samples, backend.np_dtype), np.empty(blocks),
                           np.empty(blocks), np.empty((blocks, rows)))  # fmt: skip
        driver.sampled_cost(task_.context, recipe, out, buffer, count)
        return out

    own = run(np.empty((0, samples), np.float32), 0)
    # The cartpole's 61 rows are odd: its last Gaussian pair has one row.
    assert rows == (122 if task == "navigation" else 61)
    for count in sorted({0, 2, 60, rows - rows % 2, rows}):
        got = run(drawn.copy(), count)
        for name in ("cost", "shifts", "norms", "sums"):
            np.testing.assert_array_equal(getattr(got, name), getattr(own, name), err_msg=name)
    wrong = drawn.copy()
    wrong[1] *= 2.0
    assert not np.array_equal(run(wrong, 2).cost, own.cost)


@pytest.mark.parametrize("scheme", ["mppi", "log-mppi"])
@pytest.mark.parametrize("task", ["navigation", "cartpole"])
def test_seeded_controls_are_the_same_with_and_without_the_helper(task, scheme):
    runs, used = [], []
    for draw_ahead in (True, False):
        controller, obs = _controller(task, scheme, draw_ahead)
        actions, rows = [], []
        for k in range(12):
            if task == "navigation":
                obs["pose"] = np.array([0.1 * k, 0.05 * k, 0.2])
            actions.append(controller.command(obs))
            rows.append(controller.backend.rows_ahead)
            # The caller away, longer than OpenMP's threads spin after the kernel (about 9 ms
            # by default): the helper's time.
            time.sleep(0.02)
        runs.append(np.array(actions))
        used.append(rows)
    np.testing.assert_array_equal(runs[0], runs[1])
    assert max(used[0]) > 0  # the helper did draw rows that the driver used
    assert max(used[1]) == 0 and controller.backend.ahead is None


def test_no_helper_with_one_numba_thread():
    before = numba.get_num_threads()
    controller, obs = _controller("navigation", "log-mppi", True)
    try:
        numba.set_num_threads(1)
        for _ in range(3):
            controller.command(obs)
            time.sleep(0.002)
            assert controller.backend.rows_ahead == 0
        assert not controller.backend.ahead._busy
    finally:
        numba.set_num_threads(before)


@pytest.mark.parametrize(("drawn_at", "starts_expected"), [(None, 0), (3, 2)])
def test_the_backend_gives_the_helper_up_after_iterations_in_a_row_without_a_row(
    monkeypatch, drawn_at, starts_expected
):
    """Counted from the first iteration (which has no job to collect), or from the last one
    with rows drawn ahead (the third here)."""
    controller, obs = _controller("navigation", "log-mppi", True)
    backend = controller.backend
    assert backend.rows_ahead == 0  # before any iteration
    noise_ahead = backend.ahead
    calls, starts = [], []
    zeros = np.zeros((2, 700), np.float32)

    def collect(key):
        calls.append(key)
        return (zeros, 2) if len(calls) == drawn_at else (zeros[:0], 0)

    monkeypatch.setattr(noise_ahead, "collect", collect)
    original = noise_ahead.start
    monkeypatch.setattr(noise_ahead, "start", lambda key: (starts.append(key), original(key)))
    for _ in range(ahead.GIVE_UP_AFTER + 5):
        controller.command(obs)
    assert len(starts) == ahead.GIVE_UP_AFTER + starts_expected
    assert backend.ahead is None and backend.rows_ahead == 0
