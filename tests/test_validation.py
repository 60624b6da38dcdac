"""Bad settings raise a ValueError that names the parameter, the value and what is allowed."""

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

from logmppi_gym.agents.config import MPPIConfig
from logmppi_gym.cli import main
from logmppi_gym.envs.cartpole import SwingUpTolerance
from logmppi_gym.envs.navigation.costmap import Costmap, Inflation, inflate_layer
from logmppi_gym.envs.navigation.env import CostmapConfig, Mission, RewardConfig
from logmppi_gym.evaluation import demo
from logmppi_gym.models.unicycle import DiffDriveParams

CARTPOLE = "logmppi_gym/CartPoleSwingUp-v0"


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: MPPIConfig(lambda_=True), "lambda_ must be a finite number > 0, got True"),
        (lambda: MPPIConfig(nu=True), "nu must be a number >= 1, got True"),
        (lambda: MPPIConfig(num_samples=True), "num_samples must be an integer >= 1, got True"),
        (lambda: MPPIConfig(control_cost_scale=float("inf")), "control_cost_scale must be a"),
        (lambda: MPPIConfig(num_samples=5, num_plot_rollouts=64),
         r"num_plot_rollouts must be at most num_samples \(5\), got 64"),
        (lambda: CostmapConfig(resolution=0.0), "resolution must be a finite number > 0 m"),
        (lambda: CostmapConfig(window=-1.0), "window must be a finite number > 0 m, got -1.0"),
        (lambda: CostmapConfig(inscribed_radius=0.3),
         r"inflation_radius must be >= the inscribed radius \(0.3 m, inscribed_radius\), "
         r"got 0.23"),
        (lambda: CostmapConfig(inflation_radius=float("nan")), "inflation_radius must be a finite"),
        (lambda: CostmapConfig(inscribed_radius="a"), "inscribed_radius must be a finite number"),
        (lambda: CostmapConfig(resolution=True), "resolution must be a finite number > 0 m"),
        (lambda: DiffDriveParams(dt=True), "dt must be a finite number > 0 s, got True"),
        (lambda: DiffDriveParams(v_max=0.0), r"^v_max must be a finite number > 0 m/s, got 0.0"),
        (lambda: DiffDriveParams(w_max=-1.0), r"^w_max must be a finite number > 0 rad/s, got"),
        (lambda: DiffDriveParams(footprint_radius=0), r"^footprint_radius must be a finite "
         r"number > 0 m, got 0"),
        (lambda: Mission(goals=((50, 50, None),)), "mission goals must be finite"),
        (lambda: CostmapConfig(lookahead=0.0), "lookahead must be a finite number > 0 s"),
        (lambda: CostmapConfig(cost_scaling_factor=0), "cost_scaling_factor must be a finite"),
        (lambda: RewardConfig(goal_bonus=float("nan")), "reward goal_bonus must be a finite"),
        (lambda: Mission(start=(0.0, 0.0)), "mission start must be finite"),
        (lambda: Mission(goals=((1.0, float("inf"), 0.0),)), "mission goals must be finite"),
        (lambda: Mission(heading_tolerance=0.0), "heading_tolerance must be a finite number > 0"),
        (lambda: DiffDriveParams(dt=0.0), "dt must be a finite number > 0 s, got 0.0"),
        (lambda: DiffDriveParams(w_max=-1.0), "w_max must be a finite number > 0 rad/s"),
        (lambda: SwingUpTolerance(x=0.0), "tolerance x must be a finite number > 0 m, got 0.0"),
        (lambda: SwingUpTolerance(theta=-1.0),
         r"tolerance theta must be a finite number > 0 rad, got -1.0"),
        (lambda: Costmap(np.zeros((2, 3), np.uint8), (0.0, 0.0), 0.0),
         r"costmap resolution must be a finite number > 0 m, got 0\.0"),
        (lambda: Inflation(-0.05, 0.1, 0.2, 10.0),
         r"costmap resolution must be a finite number > 0 m, got -0\.05"),
        (lambda: Inflation(0.05, 0.1, 0.2, 0.0),
         r"cost_scaling_factor must be a finite number > 0 1/m, got 0\.0"),
        (lambda: Inflation(0.05, 0.3, 0.2, 10.0),
         r"inflation_radius 0\.2 must be >= inscribed_radius 0\.3 >= 0"),
        (lambda: Costmap(np.zeros((2, 3), np.float32), (0.0, 0.0), 0.05),
         r"costmap data must be \(H, W\) uint8, got \(2, 3\) float32"),
        (lambda: Costmap(np.zeros((2, 3, 1), np.uint8), (0.0, 0.0), 0.05),
         r"costmap data must be \(H, W\) uint8, got \(2, 3, 1\) uint8"),
    ],
)  # fmt: skip
def test_bad_settings_name_themselves(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_plot_rollouts_default_to_64_or_every_sample():
    assert MPPIConfig().plot_rollouts == 64
    assert MPPIConfig(num_samples=5).plot_rollouts == 5
    assert MPPIConfig(num_samples=5, num_plot_rollouts=3).plot_rollouts == 3


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"low": float("nan"), "high": 1.0}, r"options\['low'\] must be one finite number or 4"),
        ({"low": [0, 0, 0], "high": 1.0}, r"options\['low'\] must be one finite number or 4"),
        ({"low": -1.0}, "'low' and 'high' go together"),
        ({"low": 1.0, "high": 0.0}, r"must not exceed options\['high'\]"),
    ],
)
def test_cartpole_reset_options_are_checked(options, message):
    env = gym.make(CARTPOLE)
    with pytest.raises(ValueError, match=message):
        env.reset(seed=0, options=options)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"start_low": -1.0}, "start_low and start_high go together"),
        ({"start_high": [1, 2, 3, 4]}, "start_low and start_high go together"),
        ({"start_low": [0, 0], "start_high": 1.0}, "start_low must be one finite number or 4"),
        ({"start_low": 0.0, "start_high": float("inf")}, "start_high must be one finite number"),
        ({"start_low": 1.0, "start_high": 0.0}, "start_low .* must not exceed start_high"),
    ],
)
def test_cartpole_random_start_bounds_are_checked(kwargs, message):
    with pytest.raises(ValueError, match=message):
        gym.make(CARTPOLE, **kwargs)


def test_cartpole_random_starts_differ_by_seed_within_their_bounds():
    low, high = [-0.5, -0.1, -0.4, -0.3], [0.5, 0.1, 0.4, 0.3]
    env = gym.make(CARTPOLE, start_low=low, start_high=high)
    starts = np.array([env.reset(seed=s)[0] for s in range(20)])
    assert np.all(starts >= np.float32(low)) and np.all(starts <= np.float32(high))
    assert len({tuple(s) for s in starts}) == 20
    np.testing.assert_array_equal(env.reset(seed=3)[0], starts[3])
    # A reset's own options still win.
    np.testing.assert_array_equal(env.reset(options={"state": [1, 0, 0, 0]})[0], [1, 0, 0, 0])
    assert np.all(gym.make(CARTPOLE).reset(seed=3)[0] == 0)


def test_cartpole_reset_draws_between_the_bounds():
    env = gym.make(CARTPOLE)
    obs, _ = env.reset(seed=0, options={"low": [-1, 0, 2, 0], "high": [1, 0, 3, 0.5]})
    assert -1 <= obs[0] <= 1 and obs[1] == 0 and 2 <= obs[2] <= 3 and 0 <= obs[3] <= 0.5


def test_demo_and_its_command_reject_a_negative_frame_period(tmp_path, capsys):
    with pytest.raises(ValueError, match="frame_every must be an integer >= 0"):
        demo.run(tmp_path, frame_every=-1)
    with pytest.raises(SystemExit):
        main(["demo", "--frame-every", "-1", "--out", str(tmp_path)])
    assert "must be an integer >= 0, got -1" in capsys.readouterr().err


def test_a_footprint_wider_than_the_inflation_fails_at_make():
    from logmppi_gym.models.unicycle import DiffDriveParams

    match = r"the inscribed radius \(0.3 m, the robot's footprint_radius\), got 0.23"
    with pytest.raises(ValueError, match=match):
        gym.make("logmppi_gym/ClutteredNav-v0", robot=DiffDriveParams(footprint_radius=0.3))


def test_the_config_defaults_are_the_navigation_mppi_preset():
    from logmppi_gym.agents.presets import preset

    defaults = MPPIConfig()
    for name, value in preset("navigation", "mppi").items():
        assert getattr(defaults, name) == value, name


def test_the_cartpole_sigma_u_is_the_nln_rule_to_its_digits():
    from logmppi_gym.agents.presets import _CARTPOLE_SIGMA_N, CARTPOLE_SIGMA_U
    from logmppi_gym.agents.sampling import NLNSampler

    exact = NLNSampler(_CARTPOLE_SIGMA_N**0.5, 1).variance[0]
    assert round(exact, 3) == CARTPOLE_SIGMA_U


def test_numpy_scalars_are_numbers():
    assert Mission(position_tolerance=np.float32(0.3)).position_tolerance == np.float32(0.3)
    assert CostmapConfig(resolution=np.float64(0.1)).window_cells(1.0) == 120
    assert DiffDriveParams(dt=np.float32(0.01)).dt == np.float32(0.01)
    assert MPPIConfig(num_samples=np.int64(10), lambda_=np.float32(0.5)).num_samples == 10


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [({"num_samples": 0}, "num_samples must be an integer >= 1, got 0"),
     ({"num_samples": True}, "num_samples must be an integer >= 1, got True"),
     ({"num_samples": 10, "max_block": 8}, "max_block must be an integer >= 16, got 8"),
     ({"num_samples": 10, "max_block": 40}, "max_block must be a multiple of 16, got 40"),
     ({"num_samples": 10, "tasks": 0}, "tasks must be an integer >= 1, got 0")],
)  # fmt: skip
def test_block_size_arguments_are_checked(kwargs, message):
    from logmppi_gym.planning import sample_block_size

    with pytest.raises(ValueError, match=message):
        sample_block_size(**kwargs)


def test_the_costmap_lookahead_is_the_navigation_horizon():
    from logmppi_gym.agents.presets import preset
    from logmppi_gym.models.unicycle import JACKAL

    horizon_s = preset("navigation", "mppi")["horizon"] * JACKAL.dt
    assert CostmapConfig().lookahead == pytest.approx(horizon_s)


@pytest.mark.parametrize("module", ["logmppi_gym", "logmppi_gym.agents"])
def test_every_public_name_resolves(module):
    import importlib

    mod = importlib.import_module(module)
    for name in mod.__all__:
        assert getattr(mod, name) is not None, name
    assert set(mod.__all__) <= set(dir(mod))
    with pytest.raises(AttributeError, match="no_such_name"):
        mod.no_such_name  # noqa: B018


def test_importing_the_package_registers_the_ids_without_torch():
    import subprocess
    import sys

    code = ("import sys, gymnasium, logmppi_gym; print('logmppi_gym/ClutteredNav-v0' in "
            "gymnasium.registry, 'torch' in sys.modules)")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         timeout=120)  # fmt: skip
    assert out.stdout.split() == ["True", "False"]


@pytest.mark.parametrize(
    "config",
    [
        "logmppi_gym.envs.cartpole.cost:SwingUpCost",
        "logmppi_gym.envs.cartpole.cost:SwingUpTolerance",
        "logmppi_gym.models.cartpole:CartPoleParams",
        "logmppi_gym.models.unicycle:DiffDriveParams",
        "logmppi_gym.envs.navigation.problem:NavigationCost",
        "logmppi_gym.envs.navigation.sensors:CostmapConfig",
        "logmppi_gym.envs.navigation.lidar:LidarConfig",
        "logmppi_gym.envs.navigation.env:RewardConfig",
        "logmppi_gym.envs.navigation.pedestrians:SocialForceParams",
    ],
)
def test_shared_defaults_cannot_be_changed_in_place(config):
    # Module-level defaults (SWING_UP_COST, JACKAL, ...) are shared by every env and agent:
    # a change in place would leak into all of them; dataclasses.replace makes a new one.
    import dataclasses
    import importlib

    module, name = config.split(":")
    instance = getattr(importlib.import_module(module), name)()
    field = dataclasses.fields(instance)[0].name
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(instance, field, getattr(instance, field))
    assert dataclasses.replace(instance) == instance


def test_an_inflation_radius_equal_to_the_inscribed_one_or_zero_is_allowed():
    assert Inflation(0.05, 0.2, 0.2, 10.0).cell_radius == 4
    assert Inflation(0.05, 0.0, 0.0, 10.0).cell_radius == 0  # costmap_2d's cellDistance(0)


def test_inflation_parameters_cannot_change_under_their_cached_distance_bins():
    inflation = Inflation(0.05, 0.22, 0.23, 10.0)
    assert inflation.distance_bins[0].shape == (7, 7)
    with pytest.raises(dataclasses.FrozenInstanceError):
        inflation.resolution = 0.1


def test_inflation_takes_maps_up_to_65535_cells_a_side():
    # The wavefront packs a cell's row and column into 16 bits each.
    inflation = Inflation(0.05, 0.1, 0.2, 10.0)
    grid = np.zeros((1, 0xFFFF), np.uint8)
    grid[0, 7] = 254
    out = np.empty_like(grid)
    inflate_layer(grid, inflation, out)
    assert out[0, 7] == 254 and out[0, 8] == 253 and out[0, 100] == 0
    with pytest.raises(ValueError, match=r"at most 65535 cells a side, got \(1, 65536\)"):
        inflate_layer(np.zeros((1, 0x10000), np.uint8), inflation, np.empty((1, 0x10000), np.uint8))
