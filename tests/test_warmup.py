import pytest

from logmppi_gym import warmup


@pytest.mark.parametrize("jobs", [0, -2])
def test_warm_up_rejects_a_job_count_below_one(jobs):
    with pytest.raises(ValueError, match=rf"jobs must be at least 1, got {jobs}"):
        warmup.warm_up(jobs)


@pytest.mark.parametrize("call", [warmup.compile_groups, lambda names: warmup.warm_up(1, names)])
def test_an_unknown_group_is_named_before_anything_runs(call):
    with pytest.raises(ValueError, match=r"groups must be among .*got \['forest'\]"):
        call(["sensing", "forest"])


def test_the_default_groups_are_groups():
    assert set(warmup.DEFAULT_GROUPS) <= set(warmup.GROUPS)


def test_the_command_line_rejects_negative_jobs(capsys):
    with pytest.raises(SystemExit):
        warmup.main(["--jobs", "-1"])
    assert "--jobs must be at least 0, got -1" in capsys.readouterr().err
