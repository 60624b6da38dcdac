"""The fused driver's parallel pass on the caller and one helper thread, which draws the next
iteration's noise while the caller is between iterations.

With two threads, OpenMP's way of running the driver's blocks wastes the second core between
iterations: GNU OpenMP keeps its worker spinning for several milliseconds after each parallel
loop, longer than the env step and the controller's other work, and nothing else can use that
core meanwhile (docs/lab-notes.md, 2026-12-20). A :class:`KernelTeam` runs the blocks on the
caller and a helper thread instead, and lets the helper use the time between
iterations: an iteration's unscaled noise (:func:`~logmppi_gym.agents.fused.sample_kernels.
standard_rows`) depends on the iteration's key alone, so the helper draws the next iteration's
rows in order until the caller comes back, and the driver reads the rows done and draws the
rest itself. The values are the very ones the driver would draw (the same compiled building
block), and a block's sums do not depend on the thread that ran it, so an episode is the same
to the bit with a team or with OpenMP, however many rows the helper drew.

How the two threads meet, through ``int64`` words (:mod:`~logmppi_gym.agents.fused.sync`):

- The caller posts a job (the driver's ``team_run``: the blocks of one iteration) by bumping the
  job number; it and the helper take blocks by compare-exchange on a word that holds the job
  number with the next block, so a helper that comes late finds none, and the caller never
  waits for a helper that got no core: it runs every block itself if it has to.
- After its blocks the helper (the driver's ``team_help``) takes the job's drawing ticket by
  compare-exchange and draws the next key's rows into the other of two buffers, until done or
  told to stop. The caller's next iteration cancels the ticket if the helper never took it,
  else stops it and waits the one piece of a row it is finishing.
- A caller that has run its blocks while the helper is still in its last one takes the ticket
  itself and draws rows until that block is done, then hands the ticket back: the helper's
  drawing goes on from the caller's rows (whole rows only count).
- Between jobs the helper stays awake for a few milliseconds, spinning on the job number, then
  sleeps on a Linux futex. Awake, it takes a job at once; a virtual CPU that has gone to sleep
  wakes slowly.
- The helper returns to Python once per job, to read the job's arguments (its only use of the
  GIL), while the caller runs its own blocks without the GIL.

There is one helper per caller thread (:class:`Helper`), shared by the thread's teams, so that
a process with many agents has one helper thread per caller thread, not one per agent; it draws
for whichever team ran last. It is made on first use in a process (again in a forked child,
which has none) and leaves when its caller thread ends. Linux on x86-64 only
(:func:`~logmppi_gym.agents.fused.sync.available`).
"""

from __future__ import annotations

import os
import threading
import types
import weakref
from typing import Any

import numba
import numpy as np

from logmppi_gym.agents.fused.sample_kernels import scratch_buffers, standard_rows
from logmppi_gym.agents.fused.sync import (
    FUTEX_WAIT,
    FUTEX_WAKE,
    compare_exchange,
    fence,
    fetch_add,
    futex,
    pause,
    word_address,
    yield_cpu,
)
from logmppi_gym.numba_cache import follow_sources
from logmppi_gym.planning import BlockUpdates, Perturbations

# Control words (int64).
JOB = 0  # the job number, increasing; the helper sleeps on it
CLAIM = 1  # (job << CLAIM_SHIFT) + the next block to take
DONE = 2  # blocks of the current job finished
STOP = 3  # nonzero: the drawing helper finishes its row and stops
TICKET = 4  # job j's drawing: j posted, -j taken by the helper, 0 none (done or cancelled)
ROWS = 5  # rows of the next key drawn in the current job
QUIT = 6  # nonzero: the helper leaves
FAILED = 7  # nonzero: the helper's Python loop raised (the caller raises it)
HELPED = 8  # blocks the helper ran in the current job
_WORDS = 16
CLAIM_SHIFT = 24  # up to 2^24 blocks a job
# Spin-wait hints the helper stays awake for after a job: 200000 took 5.5 ms on the AMD EPYC
# host, longer than an env step and the controller's work around the kernel.
LINGER = 200000
# How many fenced reads the caller spins for the helper (to stop drawing: within one row, a few
# microseconds; to finish a block) before it sleeps or yields: a futex wake-up takes tens.
_SPINS = 2000


@numba.njit(cache=True, nogil=True)
def claim_block(words: np.ndarray, job: int, blocks: int) -> int:
    """Take the next block of job ``job`` (of ``blocks``); -1 when none is left or the job is
    not the current one."""
    address = word_address(words, CLAIM)
    while True:
        fence()
        word = words[CLAIM]
        if word >> CLAIM_SHIFT != job:
            return -1
        index = word - (job << CLAIM_SHIFT)
        if index >= blocks:
            return -1
        if compare_exchange(address, word, word + 1):
            return index


@numba.njit(cache=True, nogil=True)
def block_done(words: np.ndarray) -> None:
    """Count one more block of the current job finished."""
    fetch_add(word_address(words, DONE), 1)


@numba.njit(cache=True, nogil=True)
def post(words: np.ndarray, job: int) -> None:
    """Make ``job`` (the last job plus one) the current job, with its blocks and its drawing
    ticket open, and wake a sleeping helper."""
    fence()
    words[DONE] = 0
    words[HELPED] = 0
    words[ROWS] = 0
    words[STOP] = 0
    words[TICKET] = job
    words[CLAIM] = job << CLAIM_SHIFT
    fence()
    words[JOB] = job
    futex(word_address(words, JOB), FUTEX_WAKE, 1)


@numba.njit(cache=True, nogil=True)
def settle(words: np.ndarray, job: int) -> int:
    """End job ``job``'s drawing: cancel the ticket if the helper never took it, else stop the
    helper and wait until it has left its piece of a row. Returns the whole rows drawn (by the
    caller while it waited, and by the helper)."""
    ticket = word_address(words, TICKET)
    if job == 0:
        return 0
    if compare_exchange(ticket, job, 0):
        fence()
        return words[ROWS]
    fence()
    words[STOP] = 1
    spins = 0
    while True:
        fence()
        state = words[TICKET]
        if state == 0:
            break
        if spins < _SPINS:
            spins += 1
            pause()
        else:
            futex(ticket, FUTEX_WAIT, state & 0xFFFFFFFF)
    fence()
    return words[ROWS]


@numba.njit(fastmath=True, error_model="numpy", cache=True, nogil=True)
def _draw_rows(words: np.ndarray, blocks: int, key: np.uint64, nln: bool, mu_ln: np.ndarray,
               std_ln: np.ndarray, block: int, out: np.ndarray) -> None:  # fmt: skip
    """Draw the rows of ``key`` into ``out`` ``(N m, M)`` float32 in order from row ``ROWS`` on,
    counting them in ``ROWS``, until done or stopped: by ``STOP`` (``blocks < 0``: the helper)
    or, for the caller waiting for the helper's blocks, once ``blocks`` blocks are done, at the
    next piece of ``block`` samples (a row left unfinished is not counted)."""
    rows, num_samples = out.shape
    step = 1 if nln else 2
    scratch = scratch_buffers(block)
    fence()
    for q in range(words[ROWS] // step, (rows + step - 1) // step):
        row = q * step
        for first in range(0, num_samples, block):
            fence()
            if blocks < 0:
                if words[STOP] != 0:
                    return
            elif words[DONE] >= blocks or words[FAILED] != 0:
                return
            count = min(block, num_samples - first)
            # Drawn in the scratch, then copied: drawn into the buffer's rows themselves (an
            # eighth faster), a Gaussian pair of fewer than 8 samples came out with other last
            # bits than the driver's own draw.
            standard_rows(key, q, num_samples, first, count, nln, mu_ln, std_ln, scratch)
            out[row, first : first + count] = scratch[0][:count]
            if not nln and row + 1 < rows:
                out[row + 1, first : first + count] = scratch[1][:count]
        fence()
        words[ROWS] = min(row + step, rows)


@numba.njit(fastmath=True, error_model="numpy", cache=True, nogil=True)
def draw_ahead(words: np.ndarray, job: int, key: np.uint64, nln: bool, mu_ln: np.ndarray,
               std_ln: np.ndarray, block: int, out: np.ndarray) -> None:  # fmt: skip
    """The helper's drawing: with job ``job``'s ticket, draw the rows of ``key`` into ``out``
    ``(N m, M)`` float32 in order, after those the caller drew while it waited, until done or
    stopped, counting them in ``ROWS``."""
    ticket = word_address(words, TICKET)
    while True:  # the caller, drawing while it waited, hands the ticket back within a piece
        fence()
        if words[TICKET] != -job:
            break
        pause()
    if not compare_exchange(ticket, job, -job):
        return
    _draw_rows(words, -1, key, nln, mu_ln, std_ln, block, out)
    fence()
    words[TICKET] = 0
    futex(ticket, FUTEX_WAKE, 1)


@numba.njit(fastmath=True, error_model="numpy", cache=True, nogil=True)
def wait_blocks(words: np.ndarray, job: int, blocks: int, key: np.uint64, nln: bool,
                mu_ln: np.ndarray, std_ln: np.ndarray, block: int,
                out: np.ndarray) -> None:  # fmt: skip
    """The caller's wait until ``blocks`` blocks of job ``job`` are finished (or the helper
    failed): it draws the helper's rows of ``key`` into ``out`` meanwhile (:func:`draw_ahead`'s
    arguments), with the job's ticket, which it hands back for the helper; then it spins,
    yielding the core after a while (on a busy machine the helper may be waiting for it)."""
    fence()
    if words[DONE] < blocks and compare_exchange(word_address(words, TICKET), job, -job):
        _draw_rows(words, blocks, key, nln, mu_ln, std_ln, block, out)
        fence()
        words[TICKET] = job
    spins = 0
    while True:
        fence()
        if words[DONE] >= blocks or words[FAILED] != 0:
            return
        if spins < _SPINS:
            spins += 1
            pause()
        else:
            yield_cpu()


@numba.njit(cache=True, nogil=True)
def wait_job(words: np.ndarray, job: int, linger: int) -> int:
    """Wait for a job after ``job``: spin ``linger`` hints, then sleep. Returns the new job's
    number, or -1 when told to quit."""
    address = word_address(words, JOB)
    spins = 0
    while True:
        fence()
        if words[QUIT] != 0:
            return -1
        current = words[JOB]
        if current > job:
            return current
        if spins < linger:
            spins += 1
            pause()
        else:
            futex(address, FUTEX_WAIT, current & 0xFFFFFFFF)


@numba.njit(cache=True, nogil=True)
def _shut_down(words: np.ndarray) -> None:
    """Tell the helper to stop drawing and leave; waits for nothing (a forked child that never
    made a helper may call it on its parent's words)."""
    fence()
    words[STOP] = 1
    words[QUIT] = 1
    fence()
    words[JOB] = words[JOB] + 1
    futex(word_address(words, JOB), FUTEX_WAKE, 1)


def _helper(words: np.ndarray, slot: list, linger: int, errors: list) -> None:
    """The helper thread: each posted job's blocks and drawing (the driver's ``team_help``,
    which waits for the next job), until told to quit."""
    try:
        job = int(wait_job(words, 0, linger))
        while job >= 0:
            entry = slot[0]
            if entry is not None and entry[0] == job:
                _, driver, args = entry
                job = int(driver.team_help(words, job, *args, linger))
            else:  # the caller wrote the next job's arguments and has not posted it yet
                job = int(wait_job(words, job, linger))
    except BaseException as exc:  # reported by the caller's next run
        errors.append(exc)
        words[FAILED] = 1


def _quitting_words() -> np.ndarray:
    """Control words on which the helper's functions return at once (told to quit, no job
    posted), to compile them in the caller."""
    words = np.zeros(_WORDS, np.int64)
    words[QUIT] = 1
    return words


class Helper:
    """The helper thread of one caller thread, shared by all its kernel teams (agents stepped
    in turns keep one helper busy in turn).

    :func:`helper` gives the calling thread's; it is made on first use in each process (again
    in a forked child, which has none) and leaves when its caller thread ends, or with the
    process.
    """

    def __init__(self, linger: int = LINGER) -> None:
        self.words = np.zeros(_WORDS, np.int64)
        self.slot: list = [None]  # (job, driver, team_help's arguments) of the last job
        self.errors: list = []
        self.job = 0
        self.owner: weakref.ref | None = None  # the team whose job it drew for last
        self.linger = int(linger)
        self.pid = os.getpid()
        self._compiled: set[str] = set()
        # Compiled (or loaded) here, on words that make it return at once, before the thread.
        wait_job(_quitting_words(), 0, 0)
        thread = threading.Thread(
            target=_helper,
            name="logmppi-gym kernel team",
            daemon=True,
            args=(self.words, self.slot, self.linger, self.errors),
        )
        thread.start()
        self._finalizer = weakref.finalize(self, _shut_down, self.words)
        # Not at exit: the process ends the daemon thread, which then has nothing to finish.
        self._finalizer.atexit = False

    def compile_for(self, driver: types.ModuleType, args: tuple) -> None:
        """Compile (or load) ``driver``'s helper part in the caller, on words that make it
        return at once: the helper then never compiles, and a process forking meanwhile cannot
        copy numba's lock held. (The context's types are fixed per problem and dtype.)"""
        if driver.__name__ not in self._compiled:
            driver.team_help(_quitting_words(), 1, *args, 0)
            self._compiled.add(driver.__name__)

    def settle(self) -> None:
        """End the last job's drawing and hand the rows drawn to the team that posted it."""
        rows = int(settle(self.words, self.job))
        owner = self.owner() if self.owner is not None else None
        if owner is not None:
            owner._drawn = rows
        self.owner = None

    def close(self) -> None:
        """Stop the drawing and let the thread leave (:func:`helper` then makes a new one)."""
        if self.pid == os.getpid():
            self.settle()
            self._finalizer()


_LOCAL = threading.local()


def _raise_failure(shared: Helper) -> None:
    """Raise the error of a helper whose thread failed, once: the thread's next team run makes
    a new helper."""
    if shared.errors:
        if getattr(_LOCAL, "helper", None) is shared:
            _LOCAL.helper = None
        raise RuntimeError(
            "the kernel team's helper thread failed; MPPIConfig(kernel_team=False) runs the "
            "fused driver on OpenMP's threads instead"
        ) from shared.errors[0]


def helper() -> Helper:
    """The calling thread's helper (made on first use in this process)."""
    current = getattr(_LOCAL, "helper", None)
    if current is None or current.pid != os.getpid() or not current._finalizer.alive:
        if current is not None and current.pid != os.getpid():
            current._finalizer.detach()  # a forked child: the thread is its parent's
        current = _LOCAL.helper = Helper()
    return current


class KernelTeam:
    """Runs the fused driver's blocks on the caller and its thread's :class:`Helper`.

    Args:
        rows: ``N * m``.
        num_samples: ``M``.

    :meth:`run` runs one iteration's driver (a module from
    :func:`~logmppi_gym.agents.fused.lane_driver`) and lets the helper draw the noise of the
    key after it into this team's other buffer, until the helper is needed again (by this team
    or another of the thread's). :attr:`rows_ahead` and :attr:`helped` say what the helper did
    for the last iteration: rows of its noise drawn before it began, and blocks run.
    """

    def __init__(self, rows: int, num_samples: int) -> None:
        self._shape = (int(rows), int(num_samples))
        # Made at the first run: a controller whose problem has no lane task never needs them.
        self.buffers: tuple[np.ndarray, np.ndarray] | None = None
        self.rows_ahead = 0
        self.helped = 0
        self._turn = 0  # iterations run: the buffers take turns
        self._drawn = 0  # rows of _drawn_key's noise in the buffer of the next turn
        self._drawn_key: np.uint64 | None = None

    def run(self, driver: types.ModuleType, context: tuple, p: Perturbations, out: BlockUpdates,
            next_key: np.uint64) -> int:  # fmt: skip
        """One iteration of ``driver`` by the recipe ``p`` into ``out`` (as its
        ``sampled_cost``), then the rows of ``next_key`` drawn ahead. Returns the rows of
        ``p.key``'s noise that were drawn already."""
        shared = helper()
        _raise_failure(shared)
        if self.buffers is None:
            self.buffers = (np.empty(self._shape, np.float32), np.empty(self._shape, np.float32))
        next_key = np.uint64(next_key)
        shared.compile_for(driver, (context, p, out, self.buffers[0], 0, next_key,
                                    self.buffers[1]))  # fmt: skip
        shared.settle()
        ours = self._drawn_key is not None and np.uint64(p.key) == self._drawn_key
        rows = self._drawn if ours else 0
        turn = self._turn + 1
        ahead, following = self.buffers[turn % 2], self.buffers[(turn + 1) % 2]
        job = shared.job + 1
        shared.slot[0] = (job, driver, (context, p, out, ahead, rows, next_key, following))
        shared.job, shared.owner = job, weakref.ref(self)
        self._turn, self._drawn, self._drawn_key = turn, 0, next_key
        driver.team_run(shared.words, job, context, p, out, ahead, rows, next_key, following)
        _raise_failure(shared)
        self.rows_ahead = rows
        self.helped = int(shared.words[HELPED])
        return rows

    def close(self) -> None:
        """Stop the helper drawing into this team's buffers (the thread stays for the caller
        thread's other teams)."""
        team = getattr(_LOCAL, "helper", None)
        if team is not None and team.pid == os.getpid() and team.owner is not None:
            if team.owner() is self:
                team.settle()

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state.update(_drawn=0, _drawn_key=None)
        return state


follow_sources(__name__)
