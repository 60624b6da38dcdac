"""The evaluation harness: episode records, resuming, the runner's and the cartpole
experiment's records, and the swing-up metrics."""

import json

import numpy as np
import pytest
from worker_episodes import failing_episode, killed_episode, record

from logmppi_gym.evaluation import runner
from logmppi_gym.evaluation.experiments import cartpole as cartpole_experiment
from logmppi_gym.evaluation.metrics import SwingUpTolerance, swing_up_metrics
from logmppi_gym.evaluation.records import RecordWriter, read_records
from logmppi_gym.evaluation.report import cartpole_table

NAV = "logmppi_gym/ClutteredNav-v0"
CARTPOLE = "logmppi_gym/CartPoleSwingUp-v0"
FAST = {"num_samples": 64, "horizon": 25, "sg_window": 11}


def test_a_torn_last_line_loses_no_record_written_after_it(tmp_path):
    path = tmp_path / "episodes.jsonl"
    with RecordWriter(path) as w:
        w.write({"seed": 0})
        w.write({"seed": 1})
    with path.open("a") as f:
        f.write('{"seed": 2, "outc')  # killed while writing
    with RecordWriter(path) as w:
        w.write({"seed": 2})
    with pytest.warns(UserWarning, match=r"episodes.jsonl:3: not a JSON record"):
        records = read_records(path)
    assert [r["seed"] for r in records] == [0, 1, 2]


def _fake_episode(calls, fail_on=None):
    def episode(spec):
        if spec.seed == fail_on:
            raise RuntimeError("killed")
        calls.append((spec.group, spec.agent, spec.seed))
        return record(spec)

    return episode


@pytest.mark.parametrize(("backend", "workers"), [("serial", 1), ("process", 2)])
def test_a_failing_episode_is_retried_once_and_the_others_go_on(tmp_path, backend, workers):
    path = tmp_path / "episodes.jsonl"
    specs = runner.specs_for(NAV, ["mppi"], tasks=5, env_kwargs={"scratch": str(tmp_path)})
    with pytest.raises(runner.EpisodesFailed, match=r"1 episode\(s\) failed twice.*seed 0") as e:
        runner.run_specs(specs, path, workers=workers, threads_per_worker=1, progress=False,
                         episode_fn=failing_episode, backend=backend)  # fmt: skip
    assert [s.seed for s, _ in e.value.failures] == [0]
    # Seed 1 succeeded at its retry; 2-4 ran although seed 0 had failed.
    assert sorted(r["seed"] for r in read_records(path)) == [1, 2, 3, 4]


def test_a_crashed_worker_loses_only_the_episodes_in_flight(tmp_path):
    path = tmp_path / "episodes.jsonl"
    specs = runner.specs_for(NAV, ["mppi"], tasks=6, env_kwargs={"scratch": str(tmp_path)})
    records = runner.run_specs(specs, path, workers=2, threads_per_worker=1, progress=False,
                               episode_fn=killed_episode)  # fmt: skip
    assert sorted(r["seed"] for r in records) == list(range(6))
    assert len(read_records(path)) == 6  # nothing twice


def test_other_settings_are_other_episodes(tmp_path):
    path = tmp_path / "episodes.jsonl"
    calls = []
    dense = runner.specs_for(NAV, ["mppi"], tasks=2, env_kwargs={"obstacle_spacing": 1.5})
    sparse = runner.specs_for(NAV, ["mppi"], tasks=2, env_kwargs={"obstacle_spacing": 3.0})
    runner.run_specs(dense, path, progress=False, episode_fn=_fake_episode(calls))
    records = runner.run_specs(sparse, path, progress=False, episode_fn=_fake_episode(calls))
    assert len(calls) == 4  # the sparse worlds ran: same seeds, other kwargs
    assert all(r["env_kwargs"] == {"obstacle_spacing": 3.0} for r in records)
    assert len(read_records(path)) == 4


def test_the_same_episode_twice_is_an_error(tmp_path):
    with pytest.raises(ValueError, match=r"agents must be distinct, got \['mppi', 'mppi'\]"):
        runner.specs_for(NAV, ["mppi", "mppi"], tasks=1)
    spec = runner.EpisodeSpec(NAV, 0, "mppi")
    with pytest.raises(ValueError, match="the same episode is listed twice"):
        runner.run_specs([spec, spec], tmp_path / "x.jsonl", progress=False)


def test_run_specs_resumes_where_it_stopped(tmp_path):
    path = tmp_path / "episodes.jsonl"
    specs = runner.specs_for(NAV, ["mppi", "log-mppi"], tasks=3, group="g")
    calls = []
    with pytest.raises(runner.EpisodesFailed, match="killed"):
        runner.run_specs(specs, path, progress=False, episode_fn=_fake_episode(calls, fail_on=1))
    # Both of seed 1's episodes failed twice; every other episode was written.
    assert calls == [(s.group, s.agent, s.seed) for s in specs if s.seed != 1]
    assert len(read_records(path)) == 4
    calls.clear()
    records = runner.run_specs(specs, path, progress=False, episode_fn=_fake_episode(calls))
    assert calls == [("g", "mppi", 1), ("g", "log-mppi", 1)]
    assert sorted((r["agent"], r["seed"]) for r in records) == sorted(
        (s.agent, s.seed) for s in specs
    )
    calls.clear()
    runner.run_specs(specs, path, progress=False, episode_fn=_fake_episode(calls))
    assert calls == []  # nothing left to run


@pytest.mark.parametrize("bad", [{"workers": 0}, {"tasks": 0}])
def test_runner_rejects_bad_counts(bad, tmp_path):
    with pytest.raises(ValueError, match=next(iter(bad))):
        if "tasks" in bad:
            runner.specs_for(NAV, ["mppi"], **bad)
        else:
            runner.run_specs([], tmp_path / "x.jsonl", progress=False, **bad)


def test_run_episode_records_a_short_navigation_episode():
    spec = runner.EpisodeSpec(NAV, 4, "mppi", {"time_limit": 0.4}, FAST, "short")
    record = runner.run_episode(spec)
    assert record["outcome"] == "timeout" and not record["is_success"]
    assert record["steps"] == 20  # 0.4 s at dt = 0.02 s
    assert 0 < record["path_length_m"] < 0.4 * 1.5 + 1e-6
    assert record["controller_ms_median"] > 0
    assert len(record["path"]) == 2  # every 10th pose
    json.dumps(record)  # a JSON line as it is


def test_the_recorded_speed_is_the_magnitude_of_a_robot_driving_backwards(monkeypatch):
    import logmppi_gym.agents

    class Backwards:
        def act(self, obs):
            return np.array([-1.0, 0.0], np.float32)

    monkeypatch.setattr(logmppi_gym.agents, "make_agent", lambda *args, **kwargs: Backwards())
    spec = runner.EpisodeSpec(NAV, 0, "backwards", {"time_limit": 0.2})
    record = runner.run_episode(spec)
    assert record["steps"] == 10
    assert record["mean_speed_mps"] == pytest.approx(1.0) and record["speed_std_mps"] == 0.0
    assert record["path_length_m"] == pytest.approx(0.2)


def test_run_episode_records_an_env_without_navigation_info():
    spec = runner.EpisodeSpec(CARTPOLE, 0, "mppi", {"max_episode_steps": 15}, FAST)
    record = runner.run_episode(spec)
    assert record["outcome"] == "timeout" and record["steps"] == 15
    assert record["path_length_m"] is None and record["mean_speed_mps"] is None
    assert record["return"] < 0  # the cartpole's reward is minus its cost
    assert record["path"] == []


def test_cartpole_experiment_runs_and_resumes(tmp_path):
    config = cartpole_experiment.CartPoleConfig("MPPI M=5", "mppi", 5, None, "b")
    first = cartpole_experiment.run(tmp_path, seeds=[0], configs=[config], progress=False)
    again = cartpole_experiment.run(tmp_path, seeds=[0], configs=[config], progress=False)
    assert first == again and len(first) == 1
    record = first[0]
    assert len(record["x"]) == len(record["force"]) + 1 == 601  # 12 s at 50 Hz and the start
    assert record["sigma_u"] == pytest.approx(cartpole_experiment.SIGMA_U, abs=5e-4)
    assert record["num_samples"] == 5
    assert record["code"] == runner.code_version()
    # Another tolerance: the metrics differ, so the episode is run again.
    loose = cartpole_experiment.SwingUpTolerance(x=0.5, theta=0.5)
    other = cartpole_experiment.run(tmp_path, seeds=[0], configs=[config], tol=loose,
                                    progress=False)  # fmt: skip
    assert other[0]["tolerance"] == {"x": 0.5, "theta": 0.5}
    assert len(read_records(tmp_path / "episodes.jsonl")) == 2
    with pytest.raises(ValueError, match="two records of configuration 'MPPI M=5', seed 0"):
        cartpole_table(read_records(tmp_path / "episodes.jsonl"))
    assert cartpole_experiment.select(read_records(tmp_path / "episodes.jsonl"), [config]) == first
    # Other settings under the same name are another episode, not the old record.
    bigger = cartpole_experiment.CartPoleConfig("MPPI M=5", "mppi", 6, None, "b")
    third = cartpole_experiment.run(tmp_path, seeds=[0], configs=[bigger], progress=False)
    assert third[0]["num_samples"] == 6
    with pytest.raises(ValueError, match="configuration names must be distinct"):
        cartpole_experiment.run(tmp_path, seeds=[0], configs=[config, bigger], progress=False)


def test_swing_up_metrics_on_a_made_up_episode():
    dt = 0.1
    theta = np.concatenate([np.linspace(0.0, np.pi + 0.3, 31), np.full(20, np.pi)])
    x = np.concatenate([np.full(40, 0.2), np.zeros(11)])
    m = swing_up_metrics(x, theta, dt, SwingUpTolerance(x=0.05, theta=0.05))
    assert m["converged"] and m["convergence_time_s"] == pytest.approx(4.0)
    assert m["overshoot_rad"] == pytest.approx(0.3)
    assert m["final_abs_x_m"] == 0.0
    never = swing_up_metrics(np.zeros(5), np.zeros(5), dt)
    assert not never["converged"] and never["convergence_time_s"] is None
    assert never["overshoot_rad"] is None


def test_a_serial_run_leaves_the_callers_thread_counts_alone(tmp_path):
    import numba
    import torch

    before = torch.get_num_threads(), numba.get_num_threads()
    specs = runner.specs_for(NAV, ["mppi"], tasks=1)
    # Ask for a count other than the current one, so that not restoring it would show.
    other = 1 if before[0] != 1 else 2
    runner.run_specs(specs, tmp_path / "e.jsonl", threads_per_worker=other, progress=False,
                     episode_fn=_fake_episode([]))  # fmt: skip
    assert (torch.get_num_threads(), numba.get_num_threads()) == before


def test_a_preset_changed_since_the_records_stops_the_resume(tmp_path, monkeypatch):
    from logmppi_gym.agents import presets

    spec = runner.EpisodeSpec(CARTPOLE, 0, "mppi", {}, FAST, "g")
    path = tmp_path / "e.jsonl"
    (record,) = runner.run_specs([spec], path, progress=False)
    assert record["settings"]["num_samples"] == 64 and record["settings"]["lambda_"] == 0.07
    assert runner.run_specs([spec], path, progress=False) == [record]  # resumes: nothing new
    changed = {**presets.PRESETS[("cartpole-swingup", "mppi")], "lambda_": 0.5}
    monkeypatch.setitem(presets.PRESETS, ("cartpole-swingup", "mppi"), changed)
    runner._settings_of.cache_clear()
    with pytest.raises(ValueError, match=r"other controller settings .*lambda_: 0.07 -> 0.5"):
        runner.run_specs([spec], path, progress=False)
    # Records made before settings were recorded are not checked.
    path.write_text(json.dumps({k: v for k, v in record.items() if k != "settings"}) + "\n")
    assert len(runner.run_specs([spec], path, progress=False)) == 1
    runner._settings_of.cache_clear()


def test_the_cartpole_experiment_records_its_settings_and_checks_them(tmp_path, monkeypatch):
    from logmppi_gym.agents import presets

    config = cartpole_experiment.CartPoleConfig("MPPI M=5", "mppi", 5, None, "b")
    (first,) = cartpole_experiment.run(tmp_path, seeds=[0], configs=[config], progress=False)
    assert first["settings"]["num_samples"] == 5
    changed = {**presets.PRESETS[("cartpole-swingup", "mppi")], "nu": 2.0}
    monkeypatch.setitem(presets.PRESETS, ("cartpole-swingup", "mppi"), changed)
    cartpole_experiment._settings_of.cache_clear()
    with pytest.raises(ValueError, match=r"nu: 1000.0 -> 2.0"):
        cartpole_experiment.run(tmp_path, seeds=[0], configs=[config], progress=False)
    cartpole_experiment._settings_of.cache_clear()
