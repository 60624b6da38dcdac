"""The Table I ablation's cells and table, the cartpole sensitivity grid and table, and the
diagnosis of a stopped run, on hand-made records and tiny worlds."""

import math

import numpy as np
import pytest

from logmppi_gym.envs.navigation.costmap import Costmap
from logmppi_gym.evaluation.experiments import ablation
from logmppi_gym.evaluation.experiments import cartpole as ce
from logmppi_gym.evaluation.report import sensitivity_table, wilson_interval
from logmppi_gym.evaluation.runner import EpisodeSpec, run_episode
from logmppi_gym.evaluation.stops import _free_run, diagnose, replay


def test_every_cell_meets_the_same_worlds_and_ends_stalls_early():
    specs = ablation.specs(3)
    cells = {(s.group, s.agent) for s in specs}
    assert len(cells) == len(ablation.SCENARIOS) * len(ablation.VARIANTS) * 2
    for cell in cells:
        assert sorted(s.seed for s in specs if (s.group, s.agent) == cell) == [0, 1, 2]
    assert all(s.env_kwargs["stall_timeout"] == 10.0 for s in specs)
    # Task-major: the first task of every cell comes before any second task.
    assert {s.seed for s in specs[: len(cells)]} == {0}


def test_all_five_variant_is_every_change_together():
    together = ("ours", "authors", "authors+start-2m")
    parts = [ablation.VARIANTS[n] for n in ablation.VARIANTS if n not in together]
    authors = ablation.VARIANTS["authors+start-2m"]
    for v in parts:
        for key, value in v.env_kwargs.items():
            if key == "costmap_config":
                continue  # the 12 m window replaces the horizon's lookahead
            assert authors.env_kwargs[key] == value
        assert v.agent_kwargs.items() <= authors.agent_kwargs.items()
    assert authors.env_kwargs["costmap_config"] == {"window": 12.0}
    code_only = ablation.VARIANTS["authors"]
    assert code_only.env_kwargs == {k: v for k, v in authors.env_kwargs.items()
                                    if k != "start_clear_radius"}  # fmt: skip
    assert code_only.agent_kwargs == authors.agent_kwargs


def test_a_bad_variant_names_the_choices():
    with pytest.raises(ValueError, match=r"variant must be one of .*'authors'"):
        ablation.specs(1, variants=["author"])


def _rec(group, agent, seed, outcome, speed=1.2, length=72.0):
    return {"group": group, "agent": agent, "seed": seed, "outcome": outcome,
            "is_success": outcome == "success", "path_length_m": length, "steps": 100,
            "mean_speed_mps": speed, "speed_std_mps": 0.0}  # fmt: skip


def test_ablation_table_rates_intervals_and_paired_difference():
    g = "scenario2/cell"
    records = [_rec(g, "mppi", 0, "success", 1.0, 70.0), _rec(g, "mppi", 1, "stalled"),
               _rec(g, "mppi", 2, "collision"), _rec(g, "log-mppi", 0, "success", 1.4, 74.0),
               _rec(g, "log-mppi", 1, "success", 1.4, 74.0),
               _rec(g, "log-mppi", 2, "timeout")]  # fmt: skip
    line = ablation.table(records).splitlines()[2].split(" | ")
    lo, hi = wilson_interval(1, 3)
    assert line[2] == f"33 % [{100 * lo:.0f}, {100 * hi:.0f}] (1/3)"
    assert line[3].startswith("67 % [") and line[3].endswith("(2/3)")
    assert line[4] == "1.00 ± 0.00" and line[5] == "70.00"
    assert line[6] == "1.40 ± 0.00" and line[7] == "74.00"
    assert line[8] == "1, 1 / 0, 1"
    assert line[9] == "+1 of 3 |"


def test_sensitivity_grid_builds_each_model():
    configs = ce.sensitivity_configs()
    n = len(ce.SENSITIVITY_POLE_MASS) * len(ce.SENSITIVITY_CART_MASS)
    assert len(configs) == 2 * n * len(ce.SENSITIVITY_MAX_FORCE)
    params = configs[0].cartpole_params()
    assert (params.cart_mass, params.pole_mass, params.max_force) == (0.5, 0.1, 5.0)
    assert params.pole_length == 1.0  # the rest stays ours
    with pytest.raises(ValueError, match=r"unknown field.*pole_weight"):
        ce.CartPoleConfig("x", "mppi", 10, params=(("pole_weight", 1.0),)).cartpole_params()


def test_sensitivity_table_pairs_seeds():
    def r(scheme, seed, t):
        return {"config": f"{scheme} m", "scheme": scheme, "seed": seed, "converged": t is not None,
                "convergence_time_s": t,
                "params": {"cart_mass": 1.0, "pole_mass": 0.1, "max_force": 10.0}}  # fmt: skip

    records = [r("mppi", 0, 6.0), r("mppi", 1, 5.0), r("mppi", 2, None),
               r("log-mppi", 0, 5.5), r("log-mppi", 1, 5.2), r("log-mppi", 2, 4.0)]  # fmt: skip
    line = sensitivity_table(records).splitlines()[2].split(" | ")
    assert line[3:7] == ["2/3", "5.50", "3/3", "5.20"]
    # Seeds 0 and 1: MPPI - log-MPPI = +0.5 and -0.2, median +0.15; log-MPPI faster on one.
    assert line[7] == "+0.15" and line[8] == "1/2 |"


def test_free_run_toward_the_goal_on_a_hand_made_map():
    data = np.zeros((40, 40), np.uint8)
    data[20, 30] = 254  # x = 1.5 m at 0.05 m cells
    cm = Costmap(data, np.array([0.0, 0.0]), 0.05)
    start = np.array([0.3, 1.025])
    assert _free_run(cm, start, np.array([5.0, 1.025])) == pytest.approx(1.2, abs=0.03)
    assert _free_run(cm, start, np.array([0.3, 5.0])) == math.inf  # leaves the window


def test_a_stopped_run_replays_to_its_record():
    spec = EpisodeSpec("logmppi_gym/ClutteredNav-v0", 0, "mppi",
                       {"world_size": 10.0, "obstacle_spacing": 3.0, "time_limit": 1.0,
                        "stall_timeout": 0.5, "stall_distance": 0.05},
                       {"num_samples": 128, "horizon": 60}, "tiny")  # fmt: skip
    record = run_episode(spec)
    env, agent, _ = replay(record)  # it checks the recorded path every 10 steps on the way
    assert env.unwrapped.path_length == pytest.approx(record["path_length_m"], rel=1e-12)
    assert env.unwrapped.steps == record["steps"]
    assert agent.plan.sample_costs.shape == (128,)
    row = diagnose(record)
    assert row["samples"] == 128 and 0.0 <= row["colliding_share"] <= 1.0
    assert row["from_start_m"] == pytest.approx(math.hypot(*env.unwrapped.pose[:2]), abs=1e-9)
