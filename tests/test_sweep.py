"""Sweeps: the grid syntax and its errors, the points and tasks, the table and heat maps, and
the command end to end at a tiny size (run twice: the second run adds nothing)."""

import numpy as np
import pytest

from logmppi_gym.cli import main
from logmppi_gym.evaluation import sweep
from logmppi_gym.evaluation.records import read_records


def test_axis_values_log_and_lin():
    assert sweep.Axis.parse("lambda_=0.01:10:log:4").values() == [0.01, 0.1, 1.0, 10.0]
    assert sweep.Axis.parse("nu=1:3:lin:3").values() == [1.0, 2.0, 3.0]


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("lambda_=0.01:10:log", "NAME=LOW:HIGH:log|lin:COUNT"),
        ("lambda_=0:10:log:4", "log axis needs LOW > 0"),
        ("lambda_=10:1:lin:4", "LOW < HIGH"),
        ("lambda_=a:1:lin:4", "must be numbers"),
        ("lambda_=1:2:lin:0", "COUNT >= 1"),
    ],
)
def test_bad_axes_say_what_is_allowed(text, match):
    with pytest.raises(ValueError, match=match):
        sweep.Axis.parse(text)


def test_grid_and_random_points_and_their_tasks():
    axes = [sweep.Axis.parse("lambda_=0.1:1:log:2"), sweep.Axis.parse("noise_sigma=1:2:lin:3")]
    assert len(sweep.points(axes)) == 6
    specs = sweep.specs("e", ["mppi", "log-mppi"], axes, tasks=2)
    assert len(specs) == 24 and {s.seed for s in specs} == {0, 1}
    assert {s.seed for s in specs[:12]} == {0}  # every point's first task first
    rnd = sweep.specs("e", ["mppi"], axes, tasks=1, random=5)
    assert [s.seed for s in rnd] == [0, 1, 2, 3, 4]  # one task of its own per random point
    for s in rnd:
        assert 0.1 <= s.agent_kwargs["lambda_"] <= 1 and 1 <= s.agent_kwargs["noise_sigma"] <= 2
    with pytest.raises(ValueError, match="the two axes must differ"):
        sweep.points([axes[0], axes[0]])


def test_an_integer_setting_is_swept_in_whole_numbers_or_refused():
    axes = [sweep.Axis.parse(a) for a in ("num_samples=250:1000:lin:4", "horizon=50:100:lin:2")]
    pts = sweep.points(axes)
    assert pts[0] == (250, 50) and all(isinstance(v, int) for p in pts for v in p)
    spec = sweep.specs("e", ["mppi"], axes, tasks=1)[0]
    assert spec.agent_kwargs == {"num_samples": 250, "horizon": 50}
    fractional = [sweep.Axis.parse("num_samples=100:1000:log:3"), axes[1]]  # 316.228 between
    with pytest.raises(ValueError, match=r"num_samples is an integer setting.*316\.228"):
        sweep.points(fractional)


def _rec(agent, lam, sig, ok, length=70.0):
    return {"agent": agent, "agent_kwargs": {"lambda_": lam, "noise_sigma": sig},
            "is_success": ok, "path_length_m": length}  # fmt: skip


def test_table_and_heat_maps(tmp_path):
    axes = [sweep.Axis.parse("lambda_=0.1:1:log:2"), sweep.Axis.parse("noise_sigma=1:2:lin:2")]
    records = [_rec(a, lam, sig, ok) for a in ("mppi", "log-mppi")
               for lam in (0.1, 1.0) for sig in (1.0, 2.0) for ok in (True, False)]  # fmt: skip
    text = sweep.table(records, axes)
    assert text.count("\n") == 6 and "| 0.1 | 1 | 1/2 [" in text
    sweep.heat_maps(records, axes, tmp_path / "h.png")
    assert (tmp_path / "h.png").stat().st_size > 10_000


def test_sweep_command_runs_and_resumes(tmp_path, capsys):
    argv = ["sweep", "--env", "logmppi_gym/ClutteredNav-v0", "--agents", "mppi", "--grid",
            "lambda_=0.1:1:log:2", "noise_sigma=0.01:0.02:lin:1", "--tasks", "1", "--quiet",
            "--env-kwargs", '{"world_size": 10.0, "obstacle_spacing": 3.0, "time_limit": 0.1}',
            "--out", str(tmp_path)]  # fmt: skip
    assert main(argv) == 0
    records = read_records(tmp_path / "episodes.jsonl")
    assert sorted(r["agent_kwargs"]["lambda_"] for r in records) == [0.1, 1.0]
    assert main(argv) == 0
    assert read_records(tmp_path / "episodes.jsonl") == records
    assert (tmp_path / "heat_maps.png").is_file()
    assert np.isclose(records[0]["agent_kwargs"]["noise_sigma"], 0.01)
    with pytest.raises(SystemExit, match="--grid: a grid axis is"):
        main([*argv[:6], "lambda_=1", "noise_sigma=1:2:lin:2", "--out", str(tmp_path)])


def test_random_points_pool_into_bins(tmp_path):
    axes = [sweep.Axis.parse("lambda_=0.01:10:log:3"), sweep.Axis.parse("noise_sigma=1:4:lin:3")]
    assert np.allclose(axes[0].edges(), [0.01, 0.1, 1.0, 10.0])
    assert [axes[0].bin(v) for v in (0.01, 0.099, 0.1, 9.99, 10.0)] == [0, 0, 1, 2, 2]
    assert [axes[1].bin(v) for v in (1.0, 1.99, 2.0, 4.0)] == [0, 0, 1, 2]
    with pytest.raises(ValueError, match=r"lambda_ = 20.0 is outside the axis's range"):
        axes[0].bin(20.0)
    records = [_rec("mppi", 0.02, 1.5, True), _rec("mppi", 0.05, 1.2, False),
               _rec("mppi", 5.0, 3.9, True)]  # fmt: skip
    text = sweep.table(records, axes, binned=True)
    assert "| 0.01-0.1 | 1-2 | 1/2 [" in text and "| 1-10 | 3-4 | 1/1 [" in text
    assert text.count("\n") == 4
    sweep.heat_maps(records, axes, tmp_path / "h.png", binned=True)
    assert (tmp_path / "h.png").stat().st_size > 10_000
