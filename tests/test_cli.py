"""The ``logmppi-gym`` command through ``main``: evaluate (and its resume), bench, figures, and
one-line errors for bad options."""

import json

import pytest

from logmppi_gym.cli import main
from logmppi_gym.evaluation.experiments.table1 import SCENARIO1_AXES
from logmppi_gym.evaluation.records import read_records

SMALL_NAV = '{"world_size": 10.0, "obstacle_spacing": 3.0, "time_limit": 0.2}'


def test_evaluate_writes_records_and_a_second_run_adds_nothing(tmp_path, capsys):
    argv = ["evaluate", "--env", "logmppi_gym/ClutteredNav-v0", "--tasks", "2", "--quiet",
            "--env-kwargs", SMALL_NAV, "--out", str(tmp_path)]  # fmt: skip
    assert main(argv) == 0
    records = read_records(tmp_path / "episodes.jsonl")
    assert sorted((r["agent"], r["seed"]) for r in records) == [
        ("log-mppi", 0), ("log-mppi", 1), ("mppi", 0), ("mppi", 1)
    ]  # fmt: skip
    assert all(r["steps"] == 10 for r in records)
    assert "l_av" in (tmp_path / "table.md").read_text()
    assert main(argv) == 0
    assert read_records(tmp_path / "episodes.jsonl") == records


def test_reproduce_table1_scenario1_writes_its_sweep_and_takes_overrides(tmp_path, capsys):
    argv = ["reproduce", "table1", "--scenario1", "--tasks", "2", "--variant", "authors",
            "--env-kwargs", SMALL_NAV, "--agent-kwargs", '{"num_samples": 64}', "--quiet",
            "--out", str(tmp_path)]  # fmt: skip
    assert main(argv) == 0
    records = read_records(tmp_path / "episodes.jsonl")
    assert len(records) == 4 and {r["group"] for r in records} == {"scenario1"}
    for r in records:
        assert r["env_kwargs"]["world_size"] == 10.0 and r["env_kwargs"]["obstacle_model"] == "cell"
        assert r["agent_kwargs"]["num_samples"] == 64 and r["agent_kwargs"]["horizon"] == 300
    lam, sig = SCENARIO1_AXES
    cells = {(lam.bin(r["agent_kwargs"]["lambda_"]), sig.bin(r["agent_kwargs"]["noise_sigma"]))
             for r in records}  # fmt: skip
    rows = (tmp_path / "scenario1_bins.md").read_text().splitlines()[-len(cells) :]
    assert [row.split(" | ")[:2] for row in rows] == [
        [f"| {lam.bin_label(a)}", sig.bin_label(b)] for a, b in sorted(cells)
    ]
    assert (tmp_path / "heat_maps.png").stat().st_size > 10_000


def test_reproduce_table1_runs_the_training_worlds_from_the_base_seed(tmp_path, capsys):
    argv = ["reproduce", "table1", "--scenarios", "scenario2", "--tasks", "2", "--base-seed",
            "1000", "--env-kwargs", SMALL_NAV, "--agent-kwargs", '{"num_samples": 64}',
            "--quiet", "--out", str(tmp_path)]  # fmt: skip
    assert main(argv) == 0
    records = read_records(tmp_path / "episodes.jsonl")
    assert sorted((r["agent"], r["seed"]) for r in records) == [
        ("log-mppi", 1000), ("log-mppi", 1001), ("mppi", 1000), ("mppi", 1001)
    ]  # fmt: skip
    assert (tmp_path / "paths_scenario2.png").stat().st_size > 10_000


def test_bench_prints_one_json_line_per_case(capsys):
    argv = ["bench", "--cases", "lidar-step,env-cartpole-1000-steps", "--repeats", "2",
            "--warmup", "1", "--no-peers"]  # fmt: skip
    assert main(argv) == 0
    lines = [json.loads(line) for line in capsys.readouterr().out.splitlines() if line]
    assert [r["case"] for r in lines] == ["lidar-step", "env-cartpole-1000-steps"]
    assert all(r["ms_median"] > 0 and r["repeats"] == 2 for r in lines)
    assert lines[1]["steps_per_s"] > 0


def test_bench_refuses_an_unknown_case():
    with pytest.raises(ValueError, match="case must be one of"):
        main(["bench", "--cases", "no-such-case", "--repeats", "1", "--no-peers"])


@pytest.mark.slow
def test_figures_writes_the_papers_figures(tmp_path, capsys):
    assert main(["figures", "--out", str(tmp_path), "--results", str(tmp_path / "none")]) == 0
    for name in ("fig3.png", "fig4.png", "fig7.png"):
        assert (tmp_path / name).stat().st_size > 10_000
    assert not (tmp_path / "fig5.png").exists()  # no cartpole records there


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["evaluate", "--env", "logmppi_gym/ClutteredNav-v0", "--env-kwargs", "{bad",
          "--out", "x"], "--env-kwargs must be a JSON object"),
        (["evaluate", "--env", "logmppi_gym/ClutteredNav-v0", "--tasks", "0", "--out", "x"],
         "--tasks must be >= 1"),
        (["reproduce", "table1", "--tasks", "0"], "--tasks must be >= 1"),
        (["reproduce", "cartpole", "--seeds", "0"], "--seeds must be >= 1"),
        (["reproduce", "table1", "--variant", "author"], "--variant must be one of"),
        (["reproduce", "table1-ablation", "--variants", "ours,celll"],
         "--variants must be one of .*'celll'"),
        (["reproduce", "barn", "--worlds", "0,300"], "--worlds: worlds must be distinct .*300"),
        (["reproduce", "barn", "--worlds", "val"], "--worlds: worlds must be test, train, all"),
        (["reproduce", "barn", "--trials", "0"], "--trials must be >= 1"),
    ],
)  # fmt: skip
def test_bad_options_are_one_line_errors(argv, message):
    with pytest.raises(SystemExit, match=message):
        main(argv)


def test_stops_replays_stopped_runs_and_writes_a_table_and_pictures(tmp_path, capsys):
    argv = ["evaluate", "--env", "logmppi_gym/ClutteredNav-v0", "--tasks", "1", "--quiet",
            "--env-kwargs", SMALL_NAV, "--out", str(tmp_path)]  # fmt: skip
    assert main(argv) == 0
    records = tmp_path / "episodes.jsonl"
    assert main(["stops", "--records", str(records), "--limit", "1"]) == 0
    text = (tmp_path / "stops" / "stops.md").read_text()
    assert "| logmppi_gym/ClutteredNav-v0 | mppi | 1 |" in text
    pictures = sorted(p.name for p in (tmp_path / "stops").glob("*.png"))
    assert pictures == [
        "stop_logmppi_gym_ClutteredNav-v0_log-mppi_seed0.png",
        "stop_logmppi_gym_ClutteredNav-v0_mppi_seed0.png",
    ]
    with pytest.raises(SystemExit, match="no stopped runs"):
        main(["stops", "--records", str(records), "--groups", "nothing-here"])


@pytest.mark.slow
def test_bench_soak_reports_memory_per_navigation_env(capsys):
    assert main(["bench", "--cases", "soak", "--repeats", "40", "--no-peers"]) == 0
    lines = [json.loads(line) for line in capsys.readouterr().out.splitlines() if line]
    assert [r["env"] for r in lines] == [
        "logmppi_gym/ClutteredNav-v0", "logmppi_gym/ForestNav-v0", "logmppi_gym/IndoorNav-v0",
        "logmppi_gym/PedestrianCorridor-v0",
    ]  # fmt: skip
    assert all(r["steps"] == 40 and r["rss_end_mb"] > 50 for r in lines)


def test_a_resume_over_records_of_other_settings_is_a_one_line_error(tmp_path, monkeypatch):
    from logmppi_gym.agents import presets
    from logmppi_gym.evaluation import runner

    argv = ["evaluate", "--env", "logmppi_gym/ClutteredNav-v0", "--agents", "mppi", "--tasks",
            "1", "--quiet", "--env-kwargs", SMALL_NAV, "--out", str(tmp_path)]  # fmt: skip
    assert main(argv) == 0
    changed = {**presets.PRESETS[("navigation", "mppi")], "nu": 10.0}
    monkeypatch.setitem(presets.PRESETS, ("navigation", "mppi"), changed)
    runner._settings_of.cache_clear()
    with pytest.raises(
        SystemExit, match=r"^error: .* other controller settings .*nu: 1200.0 -> 10.0"
    ):
        main(argv)
    runner._settings_of.cache_clear()
