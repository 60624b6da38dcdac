"""Every results table on hand-made records whose outcomes are known: each column's counts and
means worked out by hand, the intervals, and the rows' order.

The expected cells are written out as numbers (a mean of 1, 3 and 5 is 3.0, their population
std 1.63), never computed with the report's own helpers.
"""

from __future__ import annotations

import warnings

import pytest

from logmppi_gym.evaluation.records import RecordWriter, canonical_json, pending, read_records
from logmppi_gym.evaluation.report import (
    cartpole_table,
    compare_table,
    corridor_table,
    episode_table,
    navigation_table,
    route_table,
    sensitivity_table,
)
from logmppi_gym.evaluation.stops import stops_table, summary_table


def parse(table: str) -> list[dict[str, str]]:
    """A Markdown table's rows as ``{header: cell}``, in order."""
    lines = table.strip().splitlines()
    assert set(lines[1]) <= {"|", "-"}, lines[1]

    def cells(line: str) -> list[str]:
        return [c.strip() for c in line.strip().strip("|").split("|")]

    head = cells(lines[0])
    return [dict(zip(head, cells(line), strict=True)) for line in lines[2:]]


# -- episode_table: any env's runner records -------------------------------------------------


def episode(group, agent, outcome, ret, steps, ms):
    return {"group": group, "agent": agent, "outcome": outcome, "return": ret, "steps": steps,
            "controller_ms_median": ms}  # fmt: skip


def test_episode_table_counts_outcomes_and_keeps_first_seen_order():
    records = [
        episode("g1", "mppi", "success", 0.0, 100, 1.0),
        episode("g1", "log-mppi", "timeout", None, 600, 5.0),
        episode("g1", "mppi", "collision", 3.0, 200, 9.0),
        episode("g2", "log-mppi", "success", 1.0, 10, 2.0),
        episode("g1", "mppi", "success", 6.0, 300, 2.0),
        episode("g2", "mppi", "success", 1.0, 10, 2.0),
    ]
    rows = parse(episode_table(records))
    assert [(r["group"], r["agent"]) for r in rows] == [
        ("g1", "mppi"), ("g1", "log-mppi"), ("g2", "log-mppi"), ("g2", "mppi")
    ]  # fmt: skip
    mppi = rows[0]
    assert mppi["episodes"] == "3"
    assert mppi["outcomes"] == "collision 1, success 2"
    assert mppi["return"] == "3.00 ± 2.45"  # 0, 3, 6: std sqrt(6)
    assert mppi["steps"] == "200 ± 82"  # 100, 200, 300: std sqrt(20000 / 3)
    assert mppi["controller ms"] == "2.00"  # median of 1, 9, 2
    assert rows[1]["return"] == "-"  # no return recorded
    assert rows[1]["outcomes"] == "timeout 1"


# -- compare_table: agents on the same seeded tasks -------------------------------------------


def task(agent, seed, outcome, length=10.0, ret=0.0, ms=1.0, steps=100, speed=1.0, std=0.0):
    return {"agent": agent, "seed": seed, "outcome": outcome, "is_success": outcome == "success",
            "return": ret, "controller_ms_median": ms, "path_length_m": length, "steps": steps,
            "mean_speed_mps": speed, "speed_std_mps": std}  # fmt: skip


COMPARE = [
    task("sac", 0, "success", length=12.0, ret=4.0, ms=0.5, steps=100, speed=1.0),
    task("mppi", 0, "success", length=10.0, ret=1.0, ms=3.0, steps=100, speed=2.0),
    task("mppi", 1, "success", length=11.0, ret=3.0, ms=5.0),
    task("mppi", 2, "collision", ret=-50.0, ms=4.0),
    task("mppi", 3, "timeout", ret=2.0, ms=9.0),
    task("sac", 1, "stalled", ret=2.0, ms=0.5),
    task("sac", 2, "success", length=30.0, ret=2.0, ms=0.7),
    task("sac", 3, "success", length=30.0, ret=0.0, ms=0.5),
]


def test_compare_table_rates_intervals_and_common_tasks():
    table = compare_table(COMPARE)
    rows = parse(table)
    assert [r["agent"] for r in rows] == ["sac", "mppi"]  # first seen first
    sac, mppi = rows
    # Wilson intervals: 2/4 -> [15.0, 85.0] %, 3/4 -> [30.1, 95.4] %.
    assert mppi["success [95 %]"] == "50 % [15, 85]"
    assert sac["success [95 %]"] == "75 % [30, 95]"
    assert (mppi["tasks"], mppi["collisions"], mppi["stopped"]) == ("4", "1", "1")
    assert (sac["tasks"], sac["collisions"], sac["stopped"]) == ("4", "0", "1")  # a stall
    assert mppi["return"] == "-11.00 ± 22.53"  # 1, 3, -50, 2: std sqrt(507.5)
    assert mppi["ms per action"] == "4.50"  # median of 3, 5, 4, 9
    # Only task 0 is solved by both: the path length and speed come from it alone.
    l_av = "l_av [m] (1 tasks all solved)"
    assert (mppi[l_av], sac[l_av]) == ("10.00", "12.00")
    assert (mppi["v_av [m/s]"], sac["v_av [m/s]"]) == ("2.00 ± 0.00", "1.00 ± 0.00")


def test_compare_table_of_an_env_without_paths_has_no_path_columns():
    records = [{k: v for k, v in r.items() if k != "path_length_m"} for r in COMPARE]
    rows = parse(compare_table(records))
    assert list(rows[0]) == ["agent", "tasks", "success [95 %]", "collisions", "stopped",
                             "return", "ms per action"]  # fmt: skip


# -- navigation_table: Table I ---------------------------------------------------------------


def nav(group, agent, seed, outcome, length=70.0, ms=5.0, p95=6.0):
    return {**task(agent, seed, outcome, length=length, ms=ms), "group": group,
            "controller_ms_p95": p95}  # fmt: skip


def test_navigation_table_per_scenario_in_order_with_its_counts():
    records = [
        nav("scenario2", "mppi", 0, "success", 80.0, ms=2.0, p95=3.0),
        nav("scenario1", "mppi", 0, "success", 75.0),
        nav("scenario2", "mppi", 1, "collision", ms=4.0, p95=9.0),
        nav("scenario2", "mppi", 2, "stalled", ms=3.0, p95=4.0),
        nav("scenario2", "log-mppi", 0, "success", 78.0),
        nav("scenario2", "log-mppi", 1, "success", 90.0),
        nav("scenario2", "log-mppi", 2, "timeout"),
        nav("scenario1", "log-mppi", 0, "success", 70.0),
    ]
    rows = parse(navigation_table(records))
    assert [(r["scenario"], r["agent"]) for r in rows] == [
        ("scenario2", "mppi"), ("scenario2", "log-mppi"), ("scenario1", "mppi"),
        ("scenario1", "log-mppi"),
    ]  # fmt: skip
    mppi, log = rows[0], rows[1]
    assert (mppi["N_T"], mppi["S_T"], mppi["S_R"]) == ("3", "1", "33 %")
    assert (log["N_T"], log["S_T"], log["S_R"]) == ("3", "2", "67 %")
    assert (mppi["collisions"], mppi["stopped (timeout or stall)"]) == ("1", "1")
    assert (log["collisions"], log["stopped (timeout or stall)"]) == ("0", "1")
    column = "l_av [m] (N_lmin / common)"
    # Task 0 alone is solved by both: log-MPPI's 78 m is the shorter.
    assert (mppi[column], log[column]) == ("80.00 (0/1)", "78.00 (1/1)")
    assert mppi["controller ms, median (p95)"] == "3.0 (4.0)"  # medians of 2, 4, 3 and 3, 9, 4
    assert rows[2][column] == "75.00 (0/1)" and rows[3][column] == "70.00 (1/1)"


# -- route_table: Tables II and III ----------------------------------------------------------


def trial(agent, outcome, goals, length, steps, speed, ms_std=1.0):
    return {"group": "forest1", "agent": agent, "outcome": outcome,
            "is_success": outcome == "success", "goals_reached": goals, "path_length_m": length,
            "steps": steps, "mean_speed_mps": speed, "speed_std_mps": 0.0,
            "controller_ms_mean": 2.0, "controller_ms_std": ms_std,
            "route_goals": [[20, 20, 0.8], [-18, 2, 0], [20, -21, 1.6], [20, 20, 0]]}  # fmt: skip


def test_route_table_counts_crashes_goals_and_pools_over_steps():
    records = [
        trial("log-mppi", "success", 4, 160.0, 100, 1.0),
        trial("mppi", "success", 4, 150.0, 100, 1.0),
        trial("a-custom", "timeout", 0, 0.0, 100, 0.0),
        trial("mppi", "collision", 1, 30.0, 100, 2.0),
        trial("mppi", "timeout", 2, 60.0, 200, 3.0),
    ]
    rows = parse(route_table(records))
    # MPPI first, then the others by name, whatever order the workers wrote them in.
    assert [r["agent"] for r in rows] == ["mppi", "a-custom", "log-mppi"]
    mppi = rows[0]
    assert (mppi["trials"], mppi["completed"]) == ("3", "1")
    assert mppi["N_crash (collided / stopped)"] == "2 (1 / 1)"
    assert mppi["goals reached"] == "2.3 / 4"  # (4 + 1 + 2) / 3 of the route's 4
    assert mppi["l_av [m]"] == "150.00 ± 0.00"  # the completed trial only
    assert mppi["driven [m]"] == "80.0 ± 51.0"  # 150, 30, 60: std sqrt(2600)
    # Speeds 1, 2, 3 m/s over 100, 100, 200 steps: mean 900 / 400, std sqrt(0.6875).
    assert mppi["v_av [m/s]"] == "2.25 ± 0.83"
    # Every trial 2 +- 1 ms: pooled, 2 +- 1.
    assert mppi["t_mppi [ms]"] == "2.00 ± 1.00"
    assert rows[1]["l_av [m]"] == "-" and rows[1]["N_crash (collided / stopped)"] == "1 (0 / 1)"


# -- corridor_table ----------------------------------------------------------------------------


def walk(agent, outcome, time, length, gap, close):
    return {"group": "8 pedestrians", "agent": agent, "outcome": outcome,
            "is_success": outcome == "success", "sim_time_s": time, "path_length_m": length,
            "pedestrian_min_gap_m": gap, "pedestrian_close_s": close}  # fmt: skip


def test_corridor_table_counts_and_means_over_the_right_episodes():
    records = [
        walk("log-mppi", "success", 40.0, 18.0, 0.2, 0.0),
        walk("mppi", "success", 20.0, 18.0, 0.5, 0.0),
        walk("mppi", "success", 30.0, 20.0, 0.1, 2.0),
        walk("mppi", "collision", 5.0, 4.0, 0.0, 4.0),
        walk("mppi", "timeout", 60.0, 9.0, 1.0, 2.0),
    ]
    rows = parse(corridor_table(records))
    assert [r["agent"] for r in rows] == ["mppi", "log-mppi"]
    mppi = rows[0]
    assert mppi["episodes"] == "4"
    assert mppi["success (95 % interval)"] == "50 % (15-85 %)"
    assert (mppi["collisions"], mppi["timeouts"]) == ("1", "1")
    assert mppi["time to goal [s], median"] == "25.0"  # of the successes: 20, 30
    assert mppi["path [m]"] == "19.00 ± 1.00"  # of the successes: 18, 20
    assert mppi["closest gap [m]"] == "0.40 ± 0.39"  # of all four: 0.5, 0.1, 0, 1
    assert mppi["time within 0.5 m [s]"] == "2.0 ± 1.4"  # 0, 2, 4, 2
    assert rows[1]["success (95 % interval)"].startswith("100 % (21-100 %)")


# -- cartpole_table and sensitivity_table --------------------------------------------------------


def swing(config, seed, t, x, overshoot, cost, ms):
    return {"config": config, "seed": seed, "sigma_u": 0.283, "converged": t is not None,
            "convergence_time_s": t, "final_abs_x_m": x, "overshoot_rad": overshoot,
            "mean_cost": cost, "controller_ms_median": ms}  # fmt: skip


def test_cartpole_table_per_configuration():
    records = [
        swing("mppi", 0, 3.0, 0.01, 0.1, 100.0, 1.0),
        swing("log-mppi", 0, 2.0, 0.0, 0.0, 50.0, 1.0),
        swing("mppi", 1, 5.0, 0.03, 0.2, 200.0, 3.0),
        swing("mppi", 2, None, 0.05, None, 300.0, 2.0),
    ]
    rows = parse(cartpole_table(records))
    assert [r["configuration"] for r in rows] == ["mppi", "log-mppi"]
    mppi = rows[0]
    assert (mppi["Sigma_u"], mppi["episodes"], mppi["converged"]) == ("0.283", "3", "2/3")
    assert mppi["convergence time [s], median [IQR]"] == "4.00 [3.50, 4.50]"  # of 3 and 5
    assert mppi["final abs x [cm]"] == "3.0 ± 1.6"  # 1, 3, 5 cm
    assert mppi["overshoot past pi [rad]"] == "0.150 ± 0.050"  # the two that got there
    assert mppi["mean cost q"] == "200 ± 82"
    assert mppi["controller ms"] == "2.0"


def test_cartpole_table_refuses_one_episode_counted_twice():
    twice = [swing("mppi", 0, 3.0, 0.0, 0.0, 1.0, 1.0)] * 2
    with pytest.raises(ValueError, match="two records of configuration 'mppi', seed 0"):
        cartpole_table(twice)


def model_run(scheme, cart_mass, seed, t):
    return {"config": f"{scheme} m_c={cart_mass}", "scheme": scheme, "seed": seed,
            "params": {"cart_mass": cart_mass, "pole_mass": 1.0, "max_force": 10.0},
            "converged": t is not None, "convergence_time_s": t}  # fmt: skip


def test_sensitivity_table_pairs_seeds_both_schemes_converged_on():
    records = [
        model_run("mppi", 1.0, 0, 4.0),
        model_run("mppi", 1.0, 1, 6.0),
        model_run("mppi", 1.0, 2, None),
        model_run("log-mppi", 1.0, 0, 3.0),
        model_run("log-mppi", 1.0, 1, None),
        model_run("log-mppi", 1.0, 2, 2.0),
        model_run("mppi", 0.5, 0, None),
        model_run("log-mppi", 0.5, 0, None),
    ]
    rows = parse(sensitivity_table(records))
    assert [r["m_c [kg]"] for r in rows] == ["0.5", "1"]  # models in order
    light, heavy = rows
    assert heavy["MPPI converged"] == "2/3" and heavy["MPPI t_conv [s], median"] == "5.00"
    assert heavy["log-MPPI converged"] == "2/3" and heavy["log-MPPI t_conv [s], median"] == "2.50"
    # Seed 0 alone converged under both: 4 - 3 s.
    gain = "MPPI - log-MPPI [s], median over seeds both converged"
    assert heavy[gain] == "+1.00" and heavy["log-MPPI faster"] == "1/1"
    assert light["MPPI converged"] == "0/1" and light["MPPI t_conv [s], median"] == "-"
    assert light[gain] == "-" and light["log-MPPI faster"] == "0/0"


# -- the stops diagnostics' tables -------------------------------------------------------------


def stop(group, agent, seed, from_start, ess, colliding, best_collides, speed, free):
    return {"group": group, "agent": agent, "seed": seed, "from_start_m": from_start,
            "to_goal_m": 40.0, "ess": ess, "colliding_share": colliding,
            "best_collides": best_collides, "best_mean_speed_mps": speed,
            "moving_free_share": free, "moving_free_extra_cost": 1234.5,
            "obstacle_toward_goal_m": 0.75}  # fmt: skip


STOPS = [
    stop("s2", "mppi", 3, 10.0, 2.0, 0.5, True, 0.01, 0.0),
    stop("s2", "log-mppi", 1, 4.0, 7.0, 0.9, False, 0.2, 0.25),
    stop("s2", "mppi", 5, 30.0, 4.0, 0.7, False, 0.049, 0.125),
    stop("s2", "mppi", 8, 20.0, 9.0, 0.6, True, 0.05, 0.0),
]


def test_stops_table_one_row_per_stop_in_order():
    rows = parse(stops_table(STOPS))
    assert [(r["agent"], r["seed"]) for r in rows] == [
        ("mppi", "3"), ("log-mppi", "1"), ("mppi", "5"), ("mppi", "8")
    ]  # fmt: skip
    first = rows[0]
    assert first["rollouts colliding"] == "50 %"
    assert first["best rollout collides"] == "yes" and rows[1]["best rollout collides"] == "no"
    assert first["best rollout's mean speed [m/s]"] == "0.010"
    assert rows[2]["moving and free rollouts"] == "12.5 %"
    assert first["their cheapest, over the best"] == "1.23e+03"
    assert first["free run toward goal [m]"] == "0.75"


def test_stops_summary_medians_and_counts_per_agent():
    rows = parse(summary_table(STOPS))
    assert [r["agent"] for r in rows] == ["mppi", "log-mppi"]
    mppi = rows[0]
    assert mppi["stops"] == "3"
    assert mppi["from start [m], median"] == "20.0"  # of 10, 30, 20
    assert mppi["ESS, median"] == "4.0"  # of 2, 4, 9
    assert mppi["rollouts colliding, median"] == "60 %"
    assert mppi["best rollout collides"] == "2/3"
    assert mppi["best rollout stands still"] == "2/3"  # 0.01 and 0.049 under 0.05 m/s; 0.05 not
    assert mppi["no moving rollout is free"] == "2/3"
    assert rows[1]["best rollout stands still"] == "0/1"


# -- records -------------------------------------------------------------------------------------


def test_pending_keeps_the_order_of_the_keys_and_skips_the_done():
    done = [{"seed": 2}, {"seed": 0}, {"seed": 7}]
    assert list(pending([0, 1, 2, 3], done, lambda r: r["seed"])) == [1, 3]
    assert list(pending([0, 1], [], lambda r: r["seed"])) == [0, 1]


def test_canonical_json_is_the_same_for_equal_settings_in_any_order():
    assert canonical_json({"b": (1, 2), "a": 1}) == canonical_json({"a": 1, "b": [1, 2]})
    assert canonical_json({"a": 1}) != canonical_json({"a": 2})


def test_records_after_a_blank_line_are_read(tmp_path):
    path = tmp_path / "episodes.jsonl"
    path.write_text('{"seed": 0}\n\n{"seed": 1}\n')
    assert [r["seed"] for r in read_records(path)] == [0, 1]


def test_a_writer_that_resumes_a_complete_file_adds_no_blank_line(tmp_path):
    path = tmp_path / "episodes.jsonl"
    for seed in (0, 1):
        with RecordWriter(path) as writer:
            writer.write({"seed": seed})
    assert path.read_text() == '{"seed": 0}\n{"seed": 1}\n'


def test_a_torn_one_byte_line_is_ended_before_the_next_record(tmp_path):
    path = tmp_path / "episodes.jsonl"
    path.write_text("{")
    with RecordWriter(path) as writer:
        writer.write({"seed": 4})
    assert path.read_text() == '{\n{"seed": 4}\n'
    with pytest.warns(UserWarning, match="not a JSON record"):
        assert read_records(path) == [{"seed": 4}]


def test_a_writer_makes_the_folders_of_its_path(tmp_path):
    path = tmp_path / "a" / "b" / "episodes.jsonl"
    with RecordWriter(path) as writer:
        writer.write({"seed": 0})
    assert read_records(path) == [{"seed": 0}]


def test_a_torn_line_is_reported_where_read_records_was_called(tmp_path):
    path = tmp_path / "episodes.jsonl"
    path.write_text('{"seed": 0}\n{"se')
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        read_records(path)
    assert [w.filename for w in caught] == [__file__]
    assert f"{path}:2" in str(caught[0].message)
