"""The three executors give the same records for the same seeds, and Ray reports a failing
episode while the others are written (Ray runs locally when installed, else skipped)."""

import pytest

from logmppi_gym.evaluation import runner
from logmppi_gym.evaluation.records import read_records

NAV = "logmppi_gym/ClutteredNav-v0"
TINY = {"world_size": 10.0, "obstacle_spacing": 3.0, "time_limit": 0.2}
FAST = {"num_samples": 64, "horizon": 25, "sg_window": 11}
# What depends on the machine's timing or the run, not on the seeds.
TIMING = ("wall_s", "controller_ms_median", "controller_ms_mean", "controller_ms_std",
          "controller_ms_p95", "code")  # fmt: skip


def _specs():
    return runner.specs_for(NAV, ["mppi", "log-mppi"], tasks=2, env_kwargs=TINY,
                            agent_kwargs={"mppi": FAST, "log-mppi": FAST})  # fmt: skip


def _without_timing(records):
    rows = [{k: v for k, v in r.items() if k not in TIMING} for r in records]
    return sorted(rows, key=lambda r: (r["agent"], r["seed"]))


BACKENDS = [("serial", 1), ("process", 2), ("ray", 2)]


@pytest.fixture(scope="module")
def serial_records(tmp_path_factory):
    path = tmp_path_factory.mktemp("serial") / "e.jsonl"
    return _without_timing(runner.run_specs(_specs(), path, threads_per_worker=1,
                                            progress=False, backend="serial"))  # fmt: skip


@pytest.fixture(scope="module")
def local_ray():
    """One local Ray for this module's tests (``run_ray`` joins a running one and leaves it
    running), so that Ray and its workers start once."""
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


@pytest.mark.slow
@pytest.mark.parametrize(("backend", "workers"), BACKENDS[1:])
def test_same_seeds_same_records_on_every_backend(backend, workers, serial_records, tmp_path,
                                                  request):  # fmt: skip
    if backend == "ray":
        request.getfixturevalue("local_ray")
    records = runner.run_specs(_specs(), tmp_path / "e.jsonl", workers=workers,
                               threads_per_worker=1, progress=False, backend=backend)  # fmt: skip
    assert _without_timing(records) == serial_records


@pytest.mark.slow
def test_ray_reports_a_failing_episode_and_writes_the_others(tmp_path, local_ray):
    bad = runner.EpisodeSpec(NAV, 0, "mppi", {**TINY, "obstacle_spacing": -1.0}, FAST, "bad")
    specs = [bad, *_specs()[:2]]
    path = tmp_path / "e.jsonl"
    with pytest.raises(runner.EpisodesFailed, match="obstacle_spacing"):
        runner.run_specs(specs, path, workers=2, threads_per_worker=1, progress=False,
                         backend="ray")  # fmt: skip
    assert len(read_records(path)) == 2


def test_an_unknown_backend_names_the_choices(tmp_path):
    with pytest.raises(ValueError, match=r"backend must be one of \('serial', 'process', 'ray'\)"):
        runner.run_specs(_specs(), tmp_path / "e.jsonl", progress=False, backend="dask")


@pytest.mark.slow
def test_sigkill_mid_run_then_the_same_command_gives_an_uninterrupted_runs_records(tmp_path):
    import json
    import signal
    import subprocess
    import sys
    import time

    def command(out):
        return [sys.executable, "-m", "logmppi_gym.cli", "evaluate", "--env", NAV, "--tasks",
                "6", "--quiet", "--env-kwargs", json.dumps(TINY), "--out", str(out)]  # fmt: skip

    killed = tmp_path / "killed"
    proc = subprocess.Popen(command(killed), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    records = killed / "episodes.jsonl"
    deadline = time.monotonic() + 240
    while not (records.exists() and len(read_records(records)) >= 3):
        assert proc.poll() is None, proc.stderr.read().decode()[-2000:]
        assert time.monotonic() < deadline, "no records within 240 s"
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    written = len(read_records(records))
    assert 3 <= written < 12  # stopped mid-run
    subprocess.run(command(killed), check=True, capture_output=True, timeout=300)
    subprocess.run(command(tmp_path / "whole"), check=True, capture_output=True, timeout=300)
    again = read_records(records)
    assert len(again) == 12  # nothing duplicated, nothing lost
    whole = read_records(tmp_path / "whole" / "episodes.jsonl")
    assert _without_timing(again) == _without_timing(whole)


@pytest.mark.slow
def test_the_cartpole_experiment_runs_on_a_process_pool_with_the_serial_records(tmp_path):
    from logmppi_gym.evaluation.experiments import cartpole as ce

    configs = [ce.CartPoleConfig("MPPI M=5", "mppi", 5, None, "b"),
               ce.CartPoleConfig("log-MPPI M=5", "log-mppi", 5, None, "b")]  # fmt: skip

    def records(backend, workers):
        got = ce.run(tmp_path / backend, seeds=[0, 1], configs=configs, progress=False,
                     workers=workers, backend=backend)  # fmt: skip
        rows = [{k: v for k, v in r.items() if k not in TIMING} for r in got]
        return sorted(rows, key=lambda r: (r["config"], r["seed"]))

    serial = records("serial", 1)
    assert [(r["config"], r["seed"]) for r in serial] == [
        ("MPPI M=5", 0), ("MPPI M=5", 1), ("log-MPPI M=5", 0), ("log-MPPI M=5", 1)
    ]  # fmt: skip
    assert records("process", 2) == serial
