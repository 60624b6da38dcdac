import pytest

from logmppi_gym.evaluation import demo


@pytest.mark.slow
def test_demo_writes_table_figure_and_gifs(tmp_path):
    runs = demo.run(
        tmp_path,
        seed=1,
        frame_every=20,
        world_size=6.0,
        obstacle_spacing=3.0,
        time_limit=4.0,
        agent_overrides={"num_samples": 200, "horizon": 100},
    )
    assert [r["scheme"] for r in runs] == ["mppi", "log-mppi"]
    for name in ("table.md", "fig6.png", "mppi.gif", "log-mppi.gif"):
        assert (tmp_path / name).stat().st_size > 0
    assert "log-mppi" in (tmp_path / "table.md").read_text()
    from PIL import Image

    with Image.open(tmp_path / "mppi.gif") as gif:
        assert gif.size[0] >= 480 and gif.n_frames >= 2
