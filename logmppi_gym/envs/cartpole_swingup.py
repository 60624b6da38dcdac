"""Cartpole swing-up (the log-MPPI paper, Sec. IV-A)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import torch
from gymnasium import spaces
from matplotlib.patches import Rectangle
from numpy.typing import ArrayLike

from logmppi_gym.checks import check_positive
from logmppi_gym.envs.rendering import Canvas, check_render_mode, present
from logmppi_gym.models import cartpole
from logmppi_gym.models.cartpole import CARTPOLE, CartPoleParams
from logmppi_gym.planning import BlockUpdates, Perturbations, Rollouts, sample_block_size


def build_swing_up_cost(xp: Any, decorate: Any = lambda f: f) -> Any:
    """``q(x, x_dot, theta, theta_dot, w)`` with ``w = (w_x, w_theta, w_thd, w_xd)``, written
    with ``xp.cos`` (``math``, ``torch``) and wrapped by ``decorate`` (``numba.njit``)."""

    def q(x: Any, x_dot: Any, theta: Any, theta_dot: Any, w: tuple) -> Any:
        up = 1.0 + xp.cos(theta)
        return w[0] * x * x + w[1] * up * up + w[2] * theta_dot * theta_dot + w[3] * x_dot * x_dot

    return decorate(q)


_COST = {"math": build_swing_up_cost(math), "torch": build_swing_up_cost(torch)}


@dataclass(frozen=True)
class SwingUpCost:
    """Running cost ``q = w_x x^2 + w_theta (1 + cos theta)^2 + w_thd thd^2 + w_xd xd^2``
    (Sec. IV-A1, Eq. 10)."""

    w_x: float = 10.0
    w_theta: float = 1000.0
    w_theta_dot: float = 2.0
    w_x_dot: float = 2.0

    @property
    def weights(self) -> tuple[float, float, float, float]:
        return (self.w_x, self.w_theta, self.w_theta_dot, self.w_x_dot)

    def __call__(self, x: Any, x_dot: Any, theta: Any, theta_dot: Any, xp: Any = math) -> Any:
        return _COST[xp.__name__](x, x_dot, theta, theta_dot, self.weights)


SWING_UP_COST = SwingUpCost()


def upright_error(theta: Any) -> Any:
    """``theta - pi`` wrapped to ``[-pi, pi)`` [rad], for a float or an array (floor modulo in
    both: a float stays a Python float, which keeps the env's step cheap)."""
    return theta % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class SwingUpTolerance:
    """When the pole counts as up: ``|x| < x`` [m] and ``|theta - pi| < theta`` [rad] (angle
    wrapped). Chosen before any run, not fitted to the paper's numbers; the env's
    ``info["is_success"]`` and the experiment's convergence use the same one."""

    x: float = 0.05
    theta: float = 0.05

    def __post_init__(self) -> None:
        check_positive("tolerance x", self.x, "m")
        check_positive("tolerance theta", self.theta, "rad")

    def holds(self, x: Any, theta: Any) -> Any:
        """Whether (each) ``x`` [m], ``theta`` [rad] is within the tolerance: a bool for floats,
        a bool array for arrays."""
        return (abs(x) < self.x) & (abs(upright_error(theta)) < self.theta)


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
        self._viewer: _CartPoleViewer | None = None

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
        # Python floats: numpy scalar arithmetic here cost 20 % of the env's steps per second.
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
            self._viewer = _CartPoleViewer(self.params)
        self._viewer.update(self.state, self._last_force)
        return present(self._viewer.canvas, self.render_mode)

    def close(self) -> None:
        if self._viewer is not None:
            self._viewer.canvas.close()
            self._viewer = None


class CartPoleProblem:
    """The cartpole swing-up as a :class:`~logmppi_gym.planning.PlanningProblem`.

    State ``[x, x_dot, theta, theta_dot]``; control ``[F]`` within ``+-max_force``. On the CPU
    the costs come from a numba kernel (``use_kernel``); the torch path keeps one ``(M,)`` tensor
    per state variable, loops over the horizon only, and is the kernel's reference.
    """

    name = "cartpole-swingup"
    state_dim = 4
    control_dim = 1

    def __init__(
        self,
        params: CartPoleParams = CARTPOLE,
        cost: SwingUpCost = SWING_UP_COST,
        use_kernel: bool = True,
    ) -> None:
        self.use_kernel = use_kernel
        self.params = params
        self.cost = cost
        self.dt = params.dt
        self.control_low = np.array([-params.max_force])
        self.control_high = np.array([params.max_force])
        self.device, self.dtype = torch.device("cpu"), torch.float32

    def bind(self, device: torch.device, dtype: torch.dtype) -> None:
        self.device, self.dtype = torch.device(device), dtype

    def update(self, obs: Any) -> torch.Tensor:
        state = np.asarray(obs, dtype=np.float64).reshape(-1)
        if state.shape != (4,):
            raise ValueError(f"cartpole observation must have 4 entries, got shape {state.shape}")
        return torch.as_tensor(state, device=self.device, dtype=self.dtype)

    def evaluate(self, x0: torch.Tensor, controls: torch.Tensor) -> Rollouts:
        if self.use_kernel and controls.device.type == "cpu":
            from logmppi_gym.envs.cartpole_kernels import swing_up_cost

            samples, horizon, _ = controls.shape
            cost = torch.empty(samples, dtype=controls.dtype)
            # Samples last, (N, M); a view when the controller's storage is samples last.
            forces = controls.permute(1, 2, 0).reshape(horizon, samples).numpy()
            block = sample_block_size(samples)
            swing_up_cost(
                tuple(x0.double().tolist()), forces, self.params.constants, self.cost.weights,
                block, cost.numpy(),
            )  # fmt: skip
            return Rollouts(cost=cost, recompute=lambda: self.rollout(x0, controls))
        return self.evaluate_reference(x0, controls)

    def evaluate_perturbations(
        self, x0: torch.Tensor, perturbations: Perturbations, out: BlockUpdates
    ) -> bool:
        """Draw, perturb, roll out and weigh the samples in one kernel
        (:func:`~logmppi_gym.envs.cartpole_kernels.swing_up_sampled_cost`); ``False`` off the
        CPU kernel path."""
        if not (self.use_kernel and self.device.type == "cpu"):
            return False
        from logmppi_gym.envs.cartpole_kernels import swing_up_sampled_cost

        swing_up_sampled_cost(
            tuple(x0.double().tolist()),
            self.params.constants,
            self.cost.weights,
            perturbations,
            out,
        )
        return True

    def rollout(self, x0: torch.Tensor, controls: torch.Tensor) -> torch.Tensor:
        """States ``(M, N + 1, 4)`` of ``controls`` ``(M, N, 1)`` from ``x0``."""
        return self.evaluate_reference(x0, controls).states

    def evaluate_reference(self, x0: torch.Tensor, controls: torch.Tensor) -> Rollouts:
        """The torch path: any device, vectorised over samples, a loop over the horizon."""
        m, n, _ = controls.shape
        kw = {"device": controls.device, "dtype": controls.dtype}
        comps = tuple(torch.empty((m, n + 1), **kw) for _ in range(4))
        for c, value in zip(comps, x0, strict=True):
            c[:, 0] = value
        s = [c[:, 0] for c in comps]
        force = controls[..., 0]
        cost = torch.zeros(m, **kw)
        for k in range(n):
            s = cartpole.step(*s, force[:, k], self.params, torch)
            for c, value in zip(comps, s, strict=True):
                c[:, k + 1] = value
            cost += self.cost(*s, xp=torch)
        return Rollouts(cost=cost.mul_(self.dt), components=comps)


class _CartPoleViewer:
    """Track, cart, pole and a force arrow."""

    def __init__(self, params: CartPoleParams) -> None:
        self.params = params
        self.canvas = Canvas(600, 400)
        ax = self.canvas.figure.add_axes((0, 0, 1, 1))
        ax.set_xlim(-3.0, 3.0)
        ax.set_ylim(-1.6, 1.6)
        ax.set_aspect("equal")
        ax.set_axis_off()
        ax.axhline(0.0, color="0.4", lw=2, zorder=0)
        self.ax = ax
        self.cart = ax.add_patch(Rectangle((-0.25, -0.12), 0.5, 0.24, color="tab:blue", zorder=2))
        (self.pole,) = ax.plot([0, 0], [0, -params.pole_length], color="tab:brown", lw=4, zorder=3)
        (self.tip,) = ax.plot([0], [-params.pole_length], "o", color="tab:red", ms=10, zorder=4)
        self.arrow = ax.annotate(
            "",
            xy=(0, 0),
            xytext=(0, 0),
            arrowprops={"arrowstyle": "->", "color": "tab:green", "lw": 2},
        )
        self.label = ax.text(-2.9, 1.4, "", fontsize=10, family="monospace")

    def update(self, state: np.ndarray, force: float) -> None:
        x, _, theta, _ = (float(v) for v in state)
        # Keep the cart in view by wrapping the drawing position on a 6 m wide window.
        shown = (x + 3.0) % 6.0 - 3.0
        length = self.params.pole_length
        tip = (shown + length * math.sin(theta), -length * math.cos(theta))
        self.cart.set_xy((shown - 0.25, -0.12))
        self.pole.set_data([shown, tip[0]], [0.0, tip[1]])
        self.tip.set_data([tip[0]], [tip[1]])
        arrow = 0.8 * force / self.params.max_force
        self.arrow.xy = (shown + arrow, -0.3)
        self.arrow.set_position((shown, -0.3))
        self.label.set_text(f"x={x:+.2f} m  theta={theta:+.2f} rad  F={force:+.1f} N")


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
