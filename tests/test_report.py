"""The paper's aggregate metrics and the results figures, on hand-made records."""

import numpy as np
import pytest

from logmppi_gym.evaluation.experiments.paper import TABLE1_PAPER
from logmppi_gym.evaluation.report import (
    navigation_success_figure,
    navigation_table,
    wilson_interval,
)


def record(agent, seed, success, length=70.0, steps=100, speed=1.0, std=0.1):
    return {
        "group": "scenario2",
        "agent": agent,
        "seed": seed,
        "is_success": success,
        "outcome": "success" if success else "timeout",
        "path_length_m": length,
        "steps": steps,
        "mean_speed_mps": speed,
        "speed_std_mps": std,
        "controller_ms_median": 5.0,
        "controller_ms_p95": 6.0,
    }


RECORDS = [
    record("mppi", 0, True, 72.0, 100, 1.0, 0.1),
    record("mppi", 1, True, 70.0, 300, 2.0, 0.0),
    record("mppi", 2, False),
    record("log-mppi", 0, True, 71.0, 100, 1.0, 0.1),
    record("log-mppi", 1, False),
    record("log-mppi", 2, True, 60.0),
]


def row(table, agent):
    return next(line for line in table.splitlines() if f"| {agent} |" in line).split(" | ")


def test_table_counts_rates_and_common_tasks():
    table = navigation_table(RECORDS)
    mppi, log = row(table, "mppi"), row(table, "log-mppi")
    assert mppi[2:5] == ["3", "2", "67 %"] and log[2:5] == ["3", "2", "67 %"]
    # Only task 0 is solved by both: l_av and N_lmin come from it alone.
    assert mppi[5] == "72.00 (0/1)" and log[5] == "71.00 (1/1)"
    assert mppi[7:9] == ["0", "1"]  # collisions, timeouts


def test_speed_is_pooled_over_the_steps_of_common_tasks():
    records = [r for r in RECORDS if r["agent"] == "mppi"]
    records[2] = record("mppi", 2, True, 70.0, 300, 2.0, 0.0)
    table = navigation_table(records)
    # The mean and std of the speed over every step of the three episodes, not of their means.
    steps = np.array([100, 300, 300])
    means = np.array([1.0, 2.0, 2.0])
    stds = np.array([0.1, 0.0, 0.0])
    mean = np.sum(steps * means) / steps.sum()
    std = np.sqrt(np.sum(steps * (stds**2 + (means - mean) ** 2)) / steps.sum())
    assert row(table, "mppi")[6] == f"{mean:.2f} ± {std:.2f}"


@pytest.mark.parametrize(
    ("successes", "trials", "low", "high"),
    [(5, 10, 0.2366, 0.7634), (0, 10, 0.0, 0.2775), (10, 10, 0.7225, 1.0), (0, 0, 0.0, 1.0)],
)
def test_wilson_interval(successes, trials, low, high):
    assert wilson_interval(successes, trials) == pytest.approx((low, high), abs=1e-4)


def test_success_figure_is_written(tmp_path):
    path = tmp_path / "sr.png"
    navigation_success_figure(RECORDS, TABLE1_PAPER, path)
    assert path.stat().st_size > 5000
