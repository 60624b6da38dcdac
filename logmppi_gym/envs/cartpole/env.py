"""CartPoleSwingUp-v0: the paper's cartpole swing-up (Sec. IV-A)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import ArrayLike

from logmppi_gym.checks import check_positive
from logmppi_gym.envs.cartpole.cost import SWING_UP_COST, SwingUpCost, SwingUpTolerance
from logmppi_gym.envs.cartpole.problem import CartPoleProblem
from logmppi_gym.envs.rendering import check_render_mode, present
from logmppi_gym.models import cartpole
from logmppi_gym.models.cartpole import CARTPOLE, CartPoleParams

if TYPE_CHECKING:
    from logmppi_gym.envs.cartpole.viewer import CartPoleViewer


class CartPoleSwingUpEnv(gym.Env):
    """
    ## Description
    A pole, a point mass on a massless rod of length ``l``, hangs from a cart on a frictionless
    track. Pushing the cart, swing the pole up and hold it upright over the cart at the track's
    centre. This is the cartpole of Williams et al. (2017) with the log-MPPI paper's pole length
    and running cost (Mohamed, Yin, Liu, RA-L 2022, Sec. IV-A).

    ## Action Space
    ``Box(-max_force, max_force, (1,), float32)``:

    | Num | Action                      | Min         | Max        | Unit |
    |-----|-----------------------------|-------------|------------|------|
    | 0   | horizontal force on the cart| -max_force  | max_force  | N    |

    ``max_force`` is 10 N by default (the paper does not state a bound). An action outside the
    bound is saturated at the bound (the actuator's limit); ``info["force"]`` is the applied force.
    A non-finite action raises ``ValueError``.

    ## Observation Space
    ``Box(-inf, inf, (4,), float32)``:

    | Num | Observation          | Unit  |
    |-----|----------------------|-------|
    | 0   | cart position x      | m     |
    | 1   | cart velocity x_dot  | m/s   |
    | 2   | pole angle theta     | rad   |
    | 3   | pole angular velocity| rad/s |

    ``theta = 0`` hangs down, ``theta = pi`` is upright, counter-clockwise positive. ``theta`` is
    **not wrapped**: it is the integrated angle (a full turn adds 2 pi), so the env's and the
    controller's model stay identical; use ``cos``/``sin`` of it where a wrapped angle is needed.

    ## Dynamics
    Point mass at the tip, ``g = 9.81``, cart 1 kg, pole 1 kg, ``l = 1`` m
    (:class:`~logmppi_gym.models.cartpole.CartPoleParams`), RK4 at ``dt = 0.02`` s
    (50 Hz). The controller's model is the same function.

    ## Rewards
    ``-q(x) * dt`` with ``q = 10 x^2 + 1000 (1 + cos theta)^2 + 2 theta_dot^2 + 2 x_dot^2`` (the
    paper's running cost, Eq. 10), so the return is minus the integrated cost. Hanging at rest
    costs ``-80`` per step; upright at rest at ``x = 0``, ``0``.

    ## Starting State
    At rest, pole hanging down: ``[0, 0, 0, 0]``; with ``start_low`` and ``start_high`` given
    (each a number or a 4-vector), every reset draws each state variable uniformly from
    ``[start_low, start_high]`` with the env's ``np_random``, so that each seed is another start
    (for held-out evaluation of learned policies). ``reset(options={"state": s})`` starts from a
    given state; ``reset(options={"low": a, "high": b})`` draws from ``[a, b]`` for this reset.

    ## Success
    ``info["is_success"]`` on every step: the state is within ``tolerance``
    (:class:`SwingUpTolerance`, ``|x| < 5 cm`` and ``|theta - pi| < 0.05 rad``), so at the end of
    an episode it says whether the pole is up and the cart centred (what SB3's ``Monitor`` and
    ``EvalCallback`` report). It does not end the episode.

    ## Episode End
    Truncated after 600 steps (12 s, the paper's episode) by the ``TimeLimit`` wrapper that
    ``gym.make`` adds (registered with ``max_episode_steps=600``); the class itself never
    truncates. Never terminated unless ``track_limit`` is set, in which case
    ``|x| > track_limit`` terminates.

    ## Arguments
    ``gym.make("logmppi_gym/CartPoleSwingUp-v0", render_mode=None, params=CartPoleParams(),
    track_limit=None, cost=SwingUpCost(), tolerance=SwingUpTolerance(), start_low=None,
    start_high=None)``: the model's constants, the running cost's weights, the success tolerance
    (``CartPoleParams`` of :mod:`logmppi_gym.models.cartpole`, the others of this module; the
    paper's values where it gives them) and the range of random starts (none: the paper's).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["human", "rgb_array"], "render_fps": 50}

    def __init__(
        self,
        render_mode: str | None = None,
        params: CartPoleParams = CARTPOLE,
        track_limit: float | None = None,
        cost: SwingUpCost = SWING_UP_COST,
        tolerance: SwingUpTolerance | None = None,
        start_low: ArrayLike | None = None,
        start_high: ArrayLike | None = None,
    ) -> None:
        check_render_mode(render_mode)
        self._start: tuple[np.ndarray, np.ndarray] | None = None
        if start_low is not None or start_high is not None:
            bounds = {"start_low": start_low, "start_high": start_high}
            low, high = (_state_bound(bounds, key, "") for key in bounds)
            if np.any(low > high):
                raise ValueError(f"start_low {low} must not exceed start_high {high}")
            self._start = (low, high)
        if not isinstance(params, CartPoleParams):
            raise ValueError(f"params must be a CartPoleParams, got {params!r}")
        for name, unit in (("cart_mass", "kg"), ("pole_mass", "kg"), ("pole_length", "m"),
                           ("max_force", "N"), ("dt", "s")):  # fmt: skip
            check_positive(f"params.{name}", getattr(params, name), unit)
        if track_limit is not None:
            check_positive("track_limit", track_limit, "m (or None)")
        self.params = params
        self.cost = cost
        self.tolerance = tolerance or SwingUpTolerance()
        self.track_limit = track_limit
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": round(1.0 / params.dt)}
        f = np.float32(params.max_force)
        self.action_space = spaces.Box(-f, f, shape=(1,), dtype=np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(4,), dtype=np.float32)
        self.state = np.zeros(4, dtype=np.float64)
        self._last_force = 0.0
        self._viewer: CartPoleViewer | None = None

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        options = options or {}
        unknown = set(options) - {"state", "low", "high"}
        if unknown:
            raise ValueError(
                f"unknown reset option(s) {sorted(unknown)}; allowed: state, low, high"
            )
        if "state" in options:
            state = np.asarray(options["state"], dtype=np.float64)
            if state.shape != (4,) or not np.all(np.isfinite(state)):
                raise ValueError(
                    f"options['state'] must be 4 finite numbers, got {options['state']}"
                )
            self.state = state.copy()
        elif "low" in options or "high" in options:
            low, high = (_state_bound(options, key) for key in ("low", "high"))
            if np.any(low > high):
                raise ValueError(f"options['low'] {low} must not exceed options['high'] {high}")
            self.state = self.np_random.uniform(low, high)
        elif self._start is not None:
            self.state = self.np_random.uniform(*self._start)
        else:
            self.state = np.zeros(4, dtype=np.float64)
        self._last_force = 0.0
        if self.render_mode == "human":
            self.render()
        # Python floats: numpy scalar arithmetic here is slower, and this runs every step.
        upright = self.tolerance.holds(float(self.state[0]), float(self.state[2]))
        return self.state.astype(np.float32), {"is_success": upright}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (1,) or not math.isfinite(a[0]):
            raise ValueError(f"action must be one finite force [N], got {action!r}")
        p = self.params
        force = min(max(float(a[0]), -p.max_force), p.max_force)
        x, x_dot, theta, theta_dot = cartpole.step(*map(float, self.state), force, p)
        self.state = np.array((x, x_dot, theta, theta_dot))
        self._last_force = force
        q = self.cost(x, x_dot, theta, theta_dot)
        terminated = bool(self.track_limit is not None and abs(x) > self.track_limit)
        if self.render_mode == "human":
            self.render()
        info = {"force": force, "cost": q, "is_success": self.tolerance.holds(x, theta)}
        return self.state.astype(np.float32), float(-q * p.dt), terminated, False, info

    def planning_problem(self) -> CartPoleProblem:
        """The swing-up task for a controller (same model, cost and bounds)."""
        return CartPoleProblem(self.params, self.cost)

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array'")
            return None
        if self._viewer is None:
            from logmppi_gym.envs.cartpole.viewer import CartPoleViewer  # imports matplotlib

            self._viewer = CartPoleViewer(self.params)
        self._viewer.update(self.state, self._last_force)
        return present(self._viewer.canvas, self.render_mode)

    def close(self) -> None:
        if self._viewer is not None:
            self._viewer.canvas.close()
            self._viewer = None


def _state_bound(options: dict[str, Any], key: str, kind: str = "reset options") -> np.ndarray:
    """``options[key]``: one finite number or 4 of them, as a ``(4,)`` array."""
    name = f"options[{key!r}]" if kind else key
    if options.get(key) is None:
        pair = "'low' and 'high'" if kind else "start_low and start_high"
        raise ValueError(f"{kind + ' ' if kind else ''}{pair} go together; got only one of them")
    message = f"{name} must be one finite number or 4 of them, got {options[key]!r}"
    try:
        value = np.asarray(options[key], dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(message) from None
    if value.shape not in ((), (1,), (4,)) or not np.all(np.isfinite(value)):
        raise ValueError(message)
    return np.broadcast_to(value, (4,))
