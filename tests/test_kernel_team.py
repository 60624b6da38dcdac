"""The kernel team (:mod:`logmppi_gym.agents.fused.team`): the fused driver's blocks on the
caller and a helper thread, which draws the next iteration's noise between iterations. The
results are OpenMP's to the bit, the rows it draws are the driver's, and a seeded episode is
the same with and without it."""

import gc
import itertools
import multiprocessing
import pickle
import threading
import time
import types

import numba
import numpy as np
import pytest

from logmppi_gym.agents import fused
from logmppi_gym.agents.config import MPPIConfig
from logmppi_gym.agents.controller import MPPIController
from logmppi_gym.agents.fused import sync, team
from logmppi_gym.agents.kernels import standard_noise
from logmppi_gym.agents.presets import preset
from logmppi_gym.bench import cases as bench
from logmppi_gym.bench.cases import paper_costmap
from logmppi_gym.envs.cartpole import CartPoleProblem
from logmppi_gym.envs.navigation import NavigationProblem
from logmppi_gym.planning import BlockUpdates

pytestmark = pytest.mark.skipif(not sync.available(), reason="the team needs x86-64 Linux")

HELPER = "logmppi-gym kernel team"
MU = np.array([0.3, -0.2], np.float32)
STD_LN = np.array([0.5, 0.25], np.float32)


def reference(key, nln, rows, samples, block=64):
    out = np.empty((rows, samples), np.float32)
    standard_noise(np.uint64(key), nln, MU, STD_LN, block, out)
    return out


def helpers():
    return [t for t in threading.enumerate() if t.name == HELPER]


# -- the words' protocol, on one thread or two ---------------------------------------------


def test_blocks_are_claimed_once_each_and_only_for_the_current_job():
    words = np.zeros(16, np.int64)
    team.post(words, 1)
    assert [team.claim_block(words, 1, 3) for _ in range(5)] == [0, 1, 2, -1, -1]
    assert team.claim_block(words, 2, 3) == -1  # not posted yet
    team.post(words, 2)
    assert team.claim_block(words, 1, 3) == -1  # a helper late for job 1 gets nothing
    assert team.claim_block(words, 2, 3) == 0
    for _ in range(3):
        team.block_done(words)
    assert words[team.DONE] == 3
    out = np.zeros((4, 100), np.float32)
    team.wait_blocks(words, 2, 3, np.uint64(3), True, MU, STD_LN, 64, out)  # returns: all done
    assert words[team.ROWS] == 0 and words[team.TICKET] == 2 and not out.any()  # drew nothing


@pytest.mark.parametrize(("nln", "rows", "samples"), [
    (True, 7, 300), (False, 7, 300), (False, 8, 300), (True, 100, 5), (False, 100, 5)
])  # fmt: skip
def test_the_helper_draws_the_rows_the_driver_would(nln, rows, samples):
    """Every row, an odd count included (Gaussian noise draws rows in pairs), and blocks of
    fewer samples than a vector's lanes."""
    words = np.zeros(16, np.int64)
    out = np.empty((rows, samples), np.float32)
    for job, key in enumerate(range(20), start=1):
        team.post(words, job)
        team.draw_ahead(words, job, np.uint64(key), nln, MU, STD_LN, 64, out)
        assert (words[team.ROWS], words[team.TICKET]) == (rows, 0)
        np.testing.assert_array_equal(out, reference(key, nln, rows, samples))
        assert team.settle(words, job) == rows


def test_a_ticket_cancelled_before_the_helper_took_it_draws_nothing():
    words = np.zeros(16, np.int64)
    out = np.zeros((4, 100), np.float32)
    team.post(words, 1)
    assert team.settle(words, 1) == 0
    team.draw_ahead(words, 1, np.uint64(3), True, MU, STD_LN, 64, out)  # the helper, late
    assert words[team.ROWS] == 0 and not out.any()
    assert team.settle(words, 0) == 0  # before the first job


@pytest.mark.parametrize("nln", [True, False])
def test_settle_stops_a_drawing_helper_after_whole_rows(nln):
    """Stopped at each try after a little longer, until once it stopped part-way: the rows
    drawn are whole (whole pairs for Gaussian noise), the driver's, and nothing moves after."""
    rows, samples = 1200, 2500
    expected = reference(5, nln, rows, samples)
    words = np.zeros(16, np.int64)
    out = np.zeros((rows, samples), np.float32)
    part_way = False
    for job in range(1, 41):
        out[:] = 0
        team.post(words, job)
        # draw_ahead runs without the GIL, so this thread is a helper of its own.
        thread = threading.Thread(
            target=team.draw_ahead, args=(words, job, np.uint64(5), nln, MU, STD_LN, 64, out)
        )
        thread.start()
        time.sleep(0.0002 * job)
        drawn = int(team.settle(words, job))
        assert 0 <= drawn <= rows
        assert nln or drawn % 2 == 0  # whole pairs
        np.testing.assert_array_equal(out[:drawn], expected[:drawn])
        before = out.copy()
        thread.join(30)
        np.testing.assert_array_equal(out, before)  # stopped: nothing moved afterwards
        assert words[team.ROWS] == drawn
        if 0 < drawn < rows:
            part_way = True
            break
    assert part_way


@pytest.mark.parametrize("nln", [True, False])
@pytest.mark.parametrize("then", ["helper", "cancelled"])
def test_the_caller_draws_while_it_waits_and_hands_the_ticket_back(nln, then):
    """The caller, waiting for the helper's last block, draws the next key's rows until the
    block is done (a row it leaves unfinished is not counted), then gives the ticket back: the
    helper's drawing goes on from there, or, cancelled, the caller's rows still count. Tried
    until once the block ended while the caller was part-way (a busy machine may let the
    caller draw none or all first)."""
    rows, samples = 1200, 2500
    expected = reference(5, nln, rows, samples)
    words = np.zeros(16, np.int64)
    out = np.zeros((rows, samples), np.float32)
    team.post(words, 1)
    team.block_done(words)
    team.wait_blocks(words, 1, 1, np.uint64(5), nln, MU, STD_LN, 64, out)  # compiled, done
    part_way = False
    for job in range(2, 22):
        out[:] = 0
        team.post(words, job)
        waiting = threading.Thread(
            target=team.wait_blocks, args=(words, job, 1, np.uint64(5), nln, MU, STD_LN, 64, out)
        )
        waiting.start()
        deadline = time.monotonic() + 5.0
        while words[team.ROWS] == 0 and waiting.is_alive() and time.monotonic() < deadline:
            time.sleep(0)
        team.block_done(words)  # the helper's block
        waiting.join(30)
        drawn = int(words[team.ROWS])
        assert 0 <= drawn <= rows and (nln or drawn % 2 == 0)
        assert words[team.TICKET] == job  # handed back
        np.testing.assert_array_equal(out[:drawn], expected[:drawn])
        if then == "helper":
            team.draw_ahead(words, job, np.uint64(5), nln, MU, STD_LN, 64, out)
            assert (words[team.ROWS], words[team.TICKET]) == (rows, 0)
            np.testing.assert_array_equal(out, expected)
            assert team.settle(words, job) == rows
        else:
            assert team.settle(words, job) == drawn
            assert words[team.TICKET] == 0
        if 0 < drawn < rows:
            part_way = True
            break
    assert part_way


def test_the_helper_waits_for_the_ticket_the_caller_holds():
    words = np.zeros(16, np.int64)
    out = np.zeros((6, 100), np.float32)
    team.post(words, 1)
    words[team.TICKET] = -1  # the caller is drawing
    helper = threading.Thread(
        target=team.draw_ahead, args=(words, 1, np.uint64(3), True, MU, STD_LN, 64, out)
    )
    helper.start()
    time.sleep(0.01)
    assert helper.is_alive() and words[team.ROWS] == 0
    words[team.ROWS] = 2  # the caller's rows (zeros here: not redrawn)
    words[team.TICKET] = 1
    helper.join(30)
    assert (words[team.ROWS], words[team.TICKET]) == (6, 0)
    assert not out[:2].any()
    np.testing.assert_array_equal(out[2:], reference(3, True, 6, 100)[2:])


def test_wait_job_returns_the_next_job_or_quits():
    words = np.zeros(16, np.int64)
    team.post(words, 3)
    assert team.wait_job(words, 2, 10) == 3
    threading.Timer(0.05, team.post, args=(words, 4)).start()
    assert team.wait_job(words, 3, 10) == 4  # slept on the futex, woken by the post
    team._shut_down(words)
    assert team.wait_job(words, 4, 10) == -1


# -- the team running the driver -----------------------------------------------------------


def _problem(task):
    if task == "cartpole":
        return CartPoleProblem(), np.array([0.1, 0.0, 0.4, 0.0])
    problem = NavigationProblem(1.5)
    obs = bench._nav_obs(paper_costmap())
    problem.update(obs)
    return problem, obs


def _controller(task, scheme, kernel_team, **kw):
    """``scheme``: a preset's scheme, or ``"scheme:sampler"`` with that sampler."""
    problem, obs = _problem(task)
    name = "navigation" if task == "navigation" else "cartpole-swingup"
    scheme, _, sampler = scheme.partition(":")
    if sampler:
        kw["sampler"] = sampler
    # An odd horizon: the cartpole's Gaussian pairs then straddle the last step.
    cfg = {**preset(name, scheme), "num_samples": 700, "horizon": 61, "sg_window": 11, **kw}
    return MPPIController(problem, MPPIConfig(**cfg, kernel_team=kernel_team), seed=4), obs


def _iteration(task, scheme, **kw):
    """One iteration's driver, context and recipe, and a maker of its outputs."""
    controller, obs = _controller(task, scheme, False, **kw)
    x0 = controller.problem.update(obs)
    controller.optimize(x0)
    backend = controller.backend
    recipe = backend.recipe
    lane_task = controller.problem.lane_task(x0, backend.np_dtype)
    samples, rows = controller.config.num_samples, recipe.nominal.shape[0]
    blocks = -(-samples // recipe.block)

    def outputs():
        return BlockUpdates(np.empty(samples, backend.np_dtype), np.empty(blocks),
                            np.empty(blocks), np.empty((blocks, rows)))  # fmt: skip

    return fused.lane_driver(lane_task.module), lane_task.context, recipe, outputs


def _by_openmp(driver, context, p, outputs):
    """The outputs of ``driver``'s OpenMP pass by the recipe ``p``, no rows drawn ahead."""
    out = outputs()
    driver.sampled_cost(context, p, out, np.empty((0, out.cost.size), np.float32), 0)
    return out


def _assert_same(got, expected):
    for name in ("cost", "shifts", "norms", "sums"):
        np.testing.assert_array_equal(getattr(got, name), getattr(expected, name), err_msg=name)


@pytest.mark.parametrize("scheme", ["mppi", "log-mppi", "mppi:coloured"])
@pytest.mark.parametrize("task", ["navigation", "cartpole"])
def test_the_driver_uses_the_rows_drawn_ahead_as_its_own(task, scheme):
    """Bit for bit, for any number of rows drawn ahead; and it does read them."""
    driver, context, recipe, outputs = _iteration(task, scheme)
    rows, samples = recipe.nominal.shape[0], outputs().cost.size
    drawn = np.empty((rows, samples), np.float32)
    standard_noise(recipe.key, recipe.nln, recipe.mu_ln, recipe.std_ln, recipe.block, drawn)

    def run(buffer, count):
        out = outputs()
        driver.sampled_cost(context, recipe, out, buffer, count)
        return out

    own = run(np.empty((0, samples), np.float32), 0)
    # The cartpole's 61 rows are odd: its last Gaussian pair has one row.
    assert rows == (122 if task == "navigation" else 61)
    for count in sorted({0, 2, 60, rows - rows % 2, rows}):
        _assert_same(run(drawn.copy(), count), own)
    wrong = drawn.copy()
    wrong[1] *= 2.0
    assert not np.array_equal(run(wrong, 2).cost, own.cost)


@pytest.mark.parametrize("scheme", ["mppi", "log-mppi", "mppi:coloured"])
@pytest.mark.parametrize("task", ["navigation", "cartpole"])
def test_the_team_gives_openmps_results_to_the_bit(task, scheme):
    """Iterations chained by their keys, the caller away between them (the helper's time to
    draw): each one's costs and block sums are OpenMP's, and the helper drew rows that the next
    iteration read."""
    driver, context, recipe, outputs = _iteration(task, scheme)
    kernel_team = team.KernelTeam(recipe.nominal.shape[0], outputs().cost.size)
    keys = [np.uint64(100 + k) for k in range(13)]
    rows = []
    for key, next_key in itertools.pairwise(keys):
        p = recipe._replace(key=key)
        expected = _by_openmp(driver, context, p, outputs)
        time.sleep(0.01)  # OpenMP's threads spin after the kernel: out of the helper's way
        got = outputs()
        rows.append(kernel_team.run(driver, context, p, got, next_key))
        _assert_same(got, expected)
        time.sleep(0.02)
    assert rows[0] == 0 and max(rows) > 0
    assert kernel_team.rows_ahead == rows[-1]
    kernel_team.close()


def test_the_helper_runs_blocks():
    """At the paper's size, with no rows drawn ahead (each next key a wrong guess), the kernel
    lasts long enough for the helper to take blocks."""
    driver, context, recipe, outputs = _iteration("navigation", "log-mppi", num_samples=2500,
                                                  horizon=250, sg_window=51)  # fmt: skip
    kernel_team = team.KernelTeam(recipe.nominal.shape[0], outputs().cost.size)
    expected = _by_openmp(driver, context, recipe, outputs)
    time.sleep(0.01)
    helped = []
    for _ in range(20):
        got = outputs()
        assert kernel_team.run(driver, context, recipe, got, np.uint64(0)) == 0
        _assert_same(got, expected)
        helped.append(kernel_team.helped)
        if helped[-1]:
            break
    assert 0 < max(helped) <= 4  # of the 4 blocks
    kernel_team.close()


def test_rows_drawn_for_another_key_are_not_used():
    driver, context, recipe, outputs = _iteration("navigation", "log-mppi")
    kernel_team = team.KernelTeam(recipe.nominal.shape[0], outputs().cost.size)
    kernel_team.run(driver, context, recipe._replace(key=np.uint64(1)), outputs(), np.uint64(2))
    time.sleep(0.02)
    p = recipe._replace(key=np.uint64(3))
    expected = _by_openmp(driver, context, p, outputs)
    got = outputs()
    assert kernel_team.run(driver, context, p, got, np.uint64(4)) == 0
    _assert_same(got, expected)
    kernel_team.close()


@pytest.mark.parametrize("scheme", ["mppi", "log-mppi", "mppi:coloured"])
@pytest.mark.parametrize("task", ["navigation", "cartpole"])
def test_seeded_controls_are_the_same_with_and_without_the_team(task, scheme):
    runs, used = [], []
    for kernel_team in (True, False):
        controller, obs = _controller(task, scheme, kernel_team)
        actions, rows = [], []
        for k in range(12):
            if task == "navigation":
                obs["pose"] = np.array([0.1 * k, 0.05 * k, 0.2])
            actions.append(controller.command(obs))
            rows.append(controller.backend.rows_ahead)
            time.sleep(0.02)  # the caller away: the helper's time
        runs.append(np.array(actions))
        used.append(rows)
    np.testing.assert_array_equal(runs[0], runs[1])
    assert max(used[0]) > 0  # the helper did draw rows that the driver used
    assert max(used[1]) == 0 and controller.backend.team is None


def test_the_backends_team_holds_every_row_of_an_iteration():
    controller, obs = _controller("navigation", "log-mppi", True)
    backend = controller.backend
    assert backend.rows_ahead == 0  # before any iteration
    controller.command(obs)
    assert [b.shape for b in backend.team.buffers] == [(122, 700)] * 2  # N m rows, M samples


def test_no_team_with_one_numba_thread():
    before = numba.get_num_threads()
    controller, obs = _controller("navigation", "log-mppi", True)
    try:
        numba.set_num_threads(1)
        for _ in range(3):
            controller.command(obs)
            assert controller.backend.rows_ahead == 0
        assert controller.backend.team.buffers is None  # never ran
    finally:
        numba.set_num_threads(before)


def test_a_caller_threads_teams_share_its_helper_and_it_leaves_with_the_thread():
    driver, context, recipe, outputs = _iteration("navigation", "mppi")
    size = (recipe.nominal.shape[0], outputs().cost.size)
    first, second = team.KernelTeam(*size), team.KernelTeam(*size)
    first.run(driver, context, recipe, outputs(), np.uint64(9))
    ours = team.helper()
    second.run(driver, context, recipe, outputs(), np.uint64(9))
    assert team.helper() is ours  # one helper for the thread's teams
    others = set(helpers())

    def elsewhere(result):
        team.KernelTeam(*size).run(driver, context, recipe, outputs(), np.uint64(9))
        result.append(team.helper())

    result = []
    thread = threading.Thread(target=elsewhere, args=(result,))
    thread.start()
    thread.join(60)
    assert result[0] is not ours  # a thread of its own
    (its_helper,) = set(helpers()) - others
    del result
    gc.collect()
    its_helper.join(30)
    assert not its_helper.is_alive()  # gone with its caller thread
    # Closed, the thread's helper leaves, and the next run makes another.
    ours.close()
    first.run(driver, context, recipe, outputs(), np.uint64(9))
    assert team.helper() is not ours


def test_two_teams_in_turns_get_openmps_results_and_their_own_rows():
    """Two agents stepped in turns on one thread: the helper draws for whichever ran last, and
    each team reads only rows drawn for its own key."""
    driver, context, recipe, outputs = _iteration("navigation", "log-mppi")
    size = (recipe.nominal.shape[0], outputs().cost.size)
    teams = [team.KernelTeam(*size), team.KernelTeam(*size)]
    keys = [[np.uint64(200 + 10 * t + k) for k in range(8)] for t in range(2)]
    rows = [[], []]
    for k in range(7):
        for t, kernel_team in enumerate(teams):
            p = recipe._replace(key=keys[t][k])
            expected = _by_openmp(driver, context, p, outputs)
            time.sleep(0.01)
            got = outputs()
            rows[t].append(kernel_team.run(driver, context, p, got, keys[t][k + 1]))
            _assert_same(got, expected)
            time.sleep(0.01)
    assert max(rows[0]) > 0 and max(rows[1]) > 0
    for kernel_team in teams:
        kernel_team.close()


def test_a_pickled_copy_runs_without_the_originals_rows():
    driver, context, recipe, outputs = _iteration("navigation", "mppi")
    kernel_team = team.KernelTeam(recipe.nominal.shape[0], outputs().cost.size)
    first = outputs()
    kernel_team.run(driver, context, recipe, first, np.uint64(9))
    copy = pickle.loads(pickle.dumps(kernel_team))
    again = outputs()
    # The original's next key, but the rows were drawn into the original's buffer.
    assert copy.run(driver, context, recipe._replace(key=np.uint64(9)), again, np.uint64(10)) == 0
    expected = _by_openmp(driver, context, recipe._replace(key=np.uint64(9)), outputs)
    _assert_same(again, expected)
    kernel_team.close()
    copy.close()


def _child_runs(kernel_team, driver_module, context, recipe, outputs, queue):
    driver = fused.lane_driver(driver_module)
    results = []
    for key in (np.uint64(9), np.uint64(10)):
        out = outputs()
        kernel_team.run(driver, context, recipe._replace(key=key), out, key + np.uint64(1))
        results.append(out.cost.copy())
        time.sleep(0.03)
    queue.put((results, kernel_team.rows_ahead))


def test_a_forked_child_makes_its_own_helper():
    """The child has no helper thread (fork copies only the caller's); it makes one and does
    not wait on its parent's. (numba's OpenMP kernels refuse to run in a child forked from a
    process that used OpenMP, the team's do not.)"""
    driver, context, recipe, outputs = _iteration("navigation", "log-mppi")
    kernel_team = team.KernelTeam(recipe.nominal.shape[0], outputs().cost.size)
    expected = [_by_openmp(driver, context, recipe._replace(key=k), outputs).cost
                for k in (np.uint64(9), np.uint64(10))]  # fmt: skip
    kernel_team.run(driver, context, recipe, outputs(), np.uint64(9))  # drawing as it forks
    module = "logmppi_gym.envs.navigation.kernels"
    mp = multiprocessing.get_context("fork")
    queue = mp.Queue()
    child = mp.Process(
        target=_child_runs, args=(kernel_team, module, context, recipe, outputs, queue)
    )
    child.start()
    results, rows = queue.get(timeout=120)
    child.join(60)
    assert child.exitcode == 0
    for got, want in zip(results, expected, strict=True):
        np.testing.assert_array_equal(got, want)
    assert rows > 0
    kernel_team.close()


def test_a_failed_helper_is_raised_by_the_caller_and_replaced():
    driver, context, recipe, outputs = _iteration("navigation", "mppi")
    failure = ValueError("injected")

    def team_help(*args):
        if threading.current_thread().name == HELPER:
            raise failure
        return driver.team_help(*args)

    broken = types.SimpleNamespace(__name__="broken", team_run=driver.team_run,
                                   team_help=team_help)  # fmt: skip
    kernel_team = team.KernelTeam(recipe.nominal.shape[0], outputs().cost.size)
    failed = team.helper()
    with pytest.raises(RuntimeError, match="helper thread failed") as raised:
        for _ in range(50):  # until the helper has taken a job
            kernel_team.run(broken, context, recipe, outputs(), np.uint64(9))
            time.sleep(0.005)
    assert raised.value.__cause__ is failure
    # Raised once: the next run has a new helper, and works.
    got = outputs()
    kernel_team.run(driver, context, recipe, got, np.uint64(9))
    assert team.helper() is not failed
    _assert_same(got, _by_openmp(driver, context, recipe, outputs))


def test_a_filtered_nln_normal_factor_runs_without_rows_drawn_ahead():
    # The helper draws NLN's products ahead, of no use to a filtered normal factor: the
    # controller runs without the team, and gets what it gets with it switched off.
    runs = []
    for kernel_team in (True, False):
        controller, obs = _controller("navigation", "log-mppi:coloured-nln", kernel_team)
        actions = []
        for k in range(4):
            obs["pose"] = np.array([0.1 * k, 0.05 * k, 0.2])
            actions.append(controller.command(obs))
            assert controller.backend.rows_ahead == 0
        runs.append(np.array(actions))
    np.testing.assert_array_equal(runs[0], runs[1])
