"""Tables (Markdown) and figures (matplotlib, Agg) from episode records."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

AGENT_COLORS = {"mppi": "tab:orange", "log-mppi": "tab:blue"}


@dataclass
class Report:
    """What a command wrote: the Markdown table it shows and its files."""

    table: str
    files: list[Path] = field(default_factory=list)


def _fmt(values: Sequence[float | None], digits: int = 2) -> str:
    vals = np.array([v for v in values if v is not None], dtype=float)
    if vals.size == 0:
        return "-"
    return f"{vals.mean():.{digits}f} ± {vals.std():.{digits}f}"


def _median_iqr(values: Sequence[float | None], digits: int = 2) -> str:
    vals = np.array([v for v in values if v is not None], dtype=float)
    if vals.size == 0:
        return "-"
    q1, q2, q3 = np.percentile(vals, [25, 50, 75])
    return f"{q2:.{digits}f} [{q1:.{digits}f}, {q3:.{digits}f}]"


def group(
    records: Sequence[dict[str, Any]], key: str = "config"
) -> dict[str, list[dict[str, Any]]]:
    """Records by ``key``, in first-seen order."""
    out: dict[str, list[dict[str, Any]]] = {}
    for r in records:
        out.setdefault(r[key], []).append(r)
    return out


def _check_one_per_episode(records: Sequence[dict[str, Any]]) -> None:
    """A cartpole file can hold one trajectory under several tolerances: refuse to count it
    twice."""
    seen: set[tuple] = set()
    for r in records:
        key = (r["config"], r["seed"])
        if key in seen:
            raise ValueError(
                f"two records of configuration {r['config']!r}, seed {r['seed']} (other "
                f"tolerances or settings?); pass one record per episode"
            )
        seen.add(key)


def cartpole_table(records: Sequence[dict[str, Any]]) -> str:
    """The cartpole results as a Markdown table, one row per configuration."""
    _check_one_per_episode(records)
    lines = [
        "| configuration | Sigma_u | episodes | converged | convergence time [s], median [IQR] | "
        "final abs x [cm] | overshoot past pi [rad] | mean cost q | controller ms |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, rs in group(records).items():
        conv = sum(r["converged"] for r in rs)
        lines.append(
            f"| {name} | {rs[0]['sigma_u']:.3f} | {len(rs)} | {conv}/{len(rs)} | "
            f"{_median_iqr([r['convergence_time_s'] for r in rs])} | "
            f"{_fmt([100 * r['final_abs_x_m'] for r in rs], 1)} | "
            f"{_fmt([r['overshoot_rad'] for r in rs], 3)} | "
            f"{_fmt([r['mean_cost'] for r in rs], 0)} | "
            f"{np.median([r['controller_ms_median'] for r in rs]):.1f} |"
        )
    return "\n".join(lines) + "\n"


def _by_model(records: Sequence[dict[str, Any]]) -> dict[tuple, dict[str, list[dict[str, Any]]]]:
    """Sensitivity records by model ``(cart_mass, pole_mass, max_force)``, then by scheme."""
    out: dict[tuple, dict[str, list[dict[str, Any]]]] = {}
    for r in records:
        p = r["params"]
        key = (p["cart_mass"], p["pole_mass"], p["max_force"])
        out.setdefault(key, {}).setdefault(r["scheme"], []).append(r)
    return dict(sorted(out.items()))


def _paired_gain(by_scheme: dict[str, list[dict[str, Any]]]) -> tuple[float | None, int, int]:
    """Over the seeds where both schemes converged: the median of MPPI's convergence time minus
    log-MPPI's [s] (> 0: log-MPPI faster), how many seeds log-MPPI was faster, and the count."""
    times = {s: {r["seed"]: r["convergence_time_s"] for r in rs if r["converged"]}
             for s, rs in by_scheme.items()}  # fmt: skip
    seeds = sorted(set(times.get("mppi", {})) & set(times.get("log-mppi", {})))
    gains = [times["mppi"][k] - times["log-mppi"][k] for k in seeds]
    if not gains:
        return None, 0, 0
    return float(np.median(gains)), sum(g > 0 for g in gains), len(gains)


def sensitivity_table(records: Sequence[dict[str, Any]]) -> str:
    """The cartpole sensitivity as Markdown, one row per model: each scheme's converged count
    and median convergence time, and the paired gain of log-MPPI over MPPI on the same seeds."""
    _check_one_per_episode(records)
    lines = [
        "| m_c [kg] | m_p [kg] | F_max [N] | MPPI converged | MPPI t_conv [s], median | "
        "log-MPPI converged | log-MPPI t_conv [s], median | MPPI - log-MPPI [s], median over "
        "seeds both converged | log-MPPI faster |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for (m_c, m_p, f), by_scheme in _by_model(records).items():
        cells = []
        for scheme in ("mppi", "log-mppi"):
            rs = by_scheme.get(scheme, [])
            done = [r["convergence_time_s"] for r in rs if r["converged"]]
            t = f"{np.median(done):.2f}" if done else "-"
            cells.append(f"{len(done)}/{len(rs)} | {t}")
        gain, faster, n = _paired_gain(by_scheme)
        g = f"{gain:+.2f}" if gain is not None else "-"
        lines.append(f"| {m_c:g} | {m_p:g} | {f:g} | {cells[0]} | {cells[1]} | {g} | "
                     f"{faster}/{n} |")  # fmt: skip
    return "\n".join(lines) + "\n"


def sensitivity_figure(records: Sequence[dict[str, Any]], path: str | Path) -> None:
    """Heat maps of the median paired gain (MPPI's convergence time minus log-MPPI's, seconds;
    > 0 where log-MPPI is faster) over pole x cart mass, one panel per force bound; each cell
    also shows both schemes' converged counts."""
    models = _by_model(records)
    carts = sorted({k[0] for k in models})
    poles = sorted({k[1] for k in models})
    forces = sorted({k[2] for k in models})
    fig = Figure(figsize=(4.0 * len(forces) + 1.2, 4.0), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(forces), squeeze=False)[0]
    image = None
    for ax, f in zip(axes, forces, strict=True):
        grid = np.full((len(poles), len(carts)), np.nan)
        for i, m_p in enumerate(poles):
            for j, m_c in enumerate(carts):
                by_scheme = models.get((m_c, m_p, f))
                if by_scheme is None:
                    continue
                gain, _, _ = _paired_gain(by_scheme)
                grid[i, j] = np.nan if gain is None else gain
                counts = "/".join(str(sum(r["converged"] for r in by_scheme.get(s, [])))
                                  for s in ("mppi", "log-mppi"))  # fmt: skip
                label = f"{gain:+.2f} s" if gain is not None else "-"
                ax.text(j, i, f"{label}\n{counts}", ha="center", va="center", fontsize=8)
        image = ax.imshow(grid, cmap="RdBu", vmin=-1.0, vmax=1.0, origin="lower")
        ax.set_xticks(range(len(carts)), [f"{c:g}" for c in carts])
        ax.set_yticks(range(len(poles)), [f"{p:g}" for p in poles])
        ax.set_xlabel("cart mass [kg]")
        if ax is axes[0]:
            ax.set_ylabel("pole mass [kg]")
        ax.set_title(f"F_max = {f:g} N", fontsize=10)
    if image is not None:
        fig.colorbar(image, ax=list(axes), label="MPPI - log-MPPI convergence time [s]")
    fig.suptitle("Cartpole: log-MPPI's gain (blue: faster); converged MPPI/log-MPPI of seeds",
                 fontsize=10)  # fmt: skip
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)


def cartpole_figure(records: Sequence[dict[str, Any]], path: str | Path) -> None:
    """Fig. 5 of the paper: x, theta and u over time per panel, mean with a 10-90 % band over
    seeds (mirrored so that every seed swings up to +pi)."""
    _check_one_per_episode(records)
    by_panel = group(records, "panel")
    # Panels (a) and (b) share one Sigma_u; the records say which.
    sigma = {p: f"{rs[0]['sigma_u']:.3f}" for p, rs in by_panel.items()}
    panels = {"a": f"(a) Sigma_u = {sigma.get('a', '?')}, M = 1000",
              "b": f"(b) Sigma_u = {sigma.get('b', '?')}, M = 5",
              "c": "(c) MPPI, larger Sigma_u, M = 1000"}  # fmt: skip
    cols = [p for p in panels if p in by_panel]
    fig = Figure(figsize=(5 * len(cols), 8), dpi=100)
    FigureCanvasAgg(fig)
    axes = fig.subplots(3, len(cols), squeeze=False, sharex=True)
    quantities = (("x", "x [m]"), ("theta", "theta [rad]"), ("force", "u [N]"))
    for j, panel in enumerate(cols):
        axes[0, j].set_title(panels[panel])
        for name, rs in group(by_panel[panel]).items():
            dt = rs[0]["dt"]
            # The system is mirror-symmetric, (x, theta, u) -> (-x, -theta, -u): fold the seeds
            # that swung up through -pi onto +pi so that all seeds overlay.
            sign = np.array([1.0 if r["theta"][-1] >= 0 else -1.0 for r in rs])[:, None]
            for i, (key, label) in enumerate(quantities):
                data = sign * np.array([r[key] for r in rs])
                t = np.arange(data.shape[1]) * dt
                mean = data.mean(axis=0)
                lo, hi = np.percentile(data, [10, 90], axis=0)
                (line,) = axes[i, j].plot(t, mean, lw=1.5, label=name)
                axes[i, j].fill_between(t, lo, hi, color=line.get_color(), alpha=0.2, lw=0)
                axes[i, j].set_ylabel(label)
        axes[1, j].axhline(np.pi, color="k", ls=":", lw=1)
        axes[0, j].legend(fontsize=7)
        axes[2, j].set_xlabel("t [s]")
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)


def episode_table(records: Sequence[dict[str, Any]]) -> str:
    """Any env's runner records per group and agent, as Markdown: episodes, how they ended,
    the return (sum of rewards) and the episode length, mean +- std, and the controller's
    time (median over episodes of each episode's median)."""
    lines = [
        "| group | agent | episodes | outcomes | return | steps | controller ms |",
        "|---|---|---|---|---|---|---|",
    ]
    for grp, rs in group(records, "group").items():
        for agent, ar in group(rs, "agent").items():
            counts: dict[str, int] = {}
            for r in ar:
                counts[r["outcome"]] = counts.get(r["outcome"], 0) + 1
            outcomes = ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))
            ms = np.median([r["controller_ms_median"] for r in ar])
            lines.append(
                f"| {grp} | {agent} | {len(ar)} | {outcomes} | "
                f"{_fmt([r.get('return') for r in ar])} | {_fmt([r['steps'] for r in ar], 0)} | "
                f"{ms:.2f} |"
            )
    return "\n".join(lines) + "\n"


def compare_table(records: Sequence[dict[str, Any]]) -> str:
    """Agents on the same seeded tasks, as Markdown, one row per agent: success rate with its
    95 % Wilson interval, collisions, stops (timeouts and stalls), the return mean +- std, and
    the time per action (median over episodes of each episode's median); for navigation also
    the mean path length and pooled speed over the tasks every agent solved."""
    by_agent = group(records, "agent")
    navigation = all(r.get("path_length_m") is not None for r in records)
    solved = [{r["seed"] for r in ar if r["is_success"]} for ar in by_agent.values()]
    common = set.intersection(*solved) if solved else set()
    head = "| agent | tasks | success [95 %] | collisions | stopped | return | ms per action |"
    rule = "|---|---|---|---|---|---|---|"
    if navigation:
        head += f" l_av [m] ({len(common)} tasks all solved) | v_av [m/s] |"
        rule += "---|---|"
    lines = [head, rule]
    for agent, ar in by_agent.items():
        n, succ = len(ar), sum(r["is_success"] for r in ar)
        lo, hi = wilson_interval(succ, n)
        crashes = sum(r["outcome"] == "collision" for r in ar)
        stopped = sum(r["outcome"] in ("timeout", "stalled") for r in ar)
        ms = np.median([r["controller_ms_median"] for r in ar])
        ret = _fmt([r.get("return") for r in ar])
        line = (f"| {agent} | {n} | {100 * succ / n:.0f} % [{100 * lo:.0f}, {100 * hi:.0f}] | "
                f"{crashes} | {stopped} | {ret} | {ms:.2f} |")  # fmt: skip
        if navigation:
            ok = [r for r in ar if r["seed"] in common]
            l_av = f"{np.mean([r['path_length_m'] for r in ok]):.2f}" if ok else "-"
            line += f" {l_av} | {pooled_speed(ok)} |"
        lines.append(line)
    return "\n".join(lines) + "\n"


def _by_agent(records: Sequence[dict[str, Any]]) -> list[tuple[str, list[dict[str, Any]]]]:
    """Records by agent, MPPI first, then the others by name (records of parallel workers
    arrive in any order)."""
    return sorted(group(records, "agent").items(), key=lambda kv: (kv[0] != "mppi", kv[0]))


def pooled(records: Sequence[dict[str, Any]], mean_key: str, std_key: str) -> str:
    """Mean +- std of a per-step quantity over every step of ``records``, pooled from each
    episode's mean, std and step count, or ``"-"`` for none."""
    if not records:
        return "-"
    steps = np.array([r["steps"] for r in records], dtype=float)
    means = np.array([r[mean_key] for r in records])
    stds = np.array([r[std_key] for r in records])
    mean = float(np.sum(steps * means) / steps.sum())
    var = float(np.sum(steps * (stds**2 + (means - mean) ** 2)) / steps.sum())
    return f"{mean:.2f} ± {np.sqrt(var):.2f}"


def pooled_speed(records: Sequence[dict[str, Any]]) -> str:
    """Mean +- std of the speed over every step of ``records`` [m/s]."""
    return pooled(records, "mean_speed_mps", "speed_std_mps")


def route_table(records: Sequence[dict[str, Any]]) -> str:
    """Tables II and III's metrics per group (route, or route and forest) and agent, as
    Markdown: trials; completed (every goal reached); N_crash the trials that failed, in the
    paper's sense ("getting stuck in a local minimum" counts, Sec. IV-C), split into collisions
    and stops (time limits); the goals of the route reached (mean); l_av the path length over
    the completed trials and the distance driven over all (mean +- std); v_av the speed |v|
    (the robots drive backwards too) over every step of every trial and t_mppi the
    controller's iteration time over every step (mean +- std)."""
    lines = [
        "| route | agent | trials | completed | N_crash (collided / stopped) | goals reached | "
        "l_av [m] | driven [m] | v_av [m/s] | t_mppi [ms] |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for grp, rs in group(records, "group").items():
        for agent, ar in _by_agent(rs):
            done = [r for r in ar if r["is_success"]]
            crashes = sum(r["outcome"] == "collision" for r in ar)
            goals = np.mean([r["goals_reached"] for r in ar])
            n_goals = len(ar[0].get("route_goals", [])) or "?"
            failed = len(ar) - len(done)
            lines.append(
                f"| {grp} | {agent} | {len(ar)} | {len(done)} | {failed} ({crashes} / "
                f"{failed - crashes}) | {goals:.1f} / {n_goals} | "
                f"{_fmt([r['path_length_m'] for r in done])} | "
                f"{_fmt([r['path_length_m'] for r in ar], 1)} | {pooled_speed(ar)} | "
                f"{pooled(ar, 'controller_ms_mean', 'controller_ms_std')} |"
            )
    return "\n".join(lines) + "\n"


def route_paths_figure(records: Sequence[dict[str, Any]], path: str | Path) -> None:
    """Every trial's path per group (one panel each, by name, five to a row), both agents over
    the world's obstacles and the route's goals. Worlds are rebuilt from the records' env id
    and kwargs (the authors' forest, or the forest or room seed, fixes the world)."""
    import gymnasium as gym
    from matplotlib.collections import EllipseCollection, PolyCollection

    import logmppi_gym  # noqa: F401  (registers the env ids)
    from logmppi_gym.envs.navigation.viewer import _box_corners

    groups = dict(sorted(group(records, "group").items()))
    cols = min(len(groups), 5)
    rows = -(-len(groups) // cols)
    fig = Figure(figsize=(5.5 * cols, 5.8 * rows), dpi=100)
    FigureCanvasAgg(fig)
    for k, (name, rs) in enumerate(groups.items()):
        env = gym.make(rs[0]["env_id"], **rs[0]["env_kwargs"])
        env.reset(seed=rs[0]["seed"])
        world, mission = env.unwrapped.world, env.unwrapped.mission
        ax = fig.add_subplot(rows, cols, k + 1)
        d = 2 * world.radii
        ax.add_collection(EllipseCollection(d, d, np.zeros_like(d), units="xy",
                                            offsets=world.centers, offset_transform=ax.transData,
                                            color="tab:red", alpha=0.6))  # fmt: skip
        ax.add_collection(PolyCollection(_box_corners(world.boxes), color="tab:brown", alpha=0.6))
        route = np.array([mission.start[:2], *[g[:2] for g in mission.goals]])
        ax.plot(route[:, 0], route[:, 1], ":", color="tab:green", lw=1)
        ax.plot(route[1:, 0], route[1:, 1], "*", color="tab:green", ms=12)
        for agent, ar in group(rs, "agent").items():
            outcomes: dict[str, int] = {}
            for i, r in enumerate(ar):
                xy = np.array(r["path"])
                ax.plot(xy[:, 0], xy[:, 1], lw=1.0, alpha=0.8, color=AGENT_COLORS.get(agent),
                        label=agent if i == 0 else None)  # fmt: skip
                outcomes[r["outcome"]] = outcomes.get(r["outcome"], 0) + 1
            summary = ", ".join(f"{v} {o}" for o, v in sorted(outcomes.items()))
            ax.plot([], [], " ", label=f"  {summary}")
        x0, y0, x1, y1 = world.bounds
        ax.set_xlim(x0 - 1, x1 + 1)
        ax.set_ylim(y0 - 1, y1 + 1)
        ax.set_aspect("equal")
        per_agent = max(len(a) for a in group(rs, "agent").values())
        ax.set_title(f"{name}: {per_agent} trials per scheme", fontsize=10)
        ax.legend(fontsize=7, loc="lower right")
        env.close()
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)


def navigation_table(records: Sequence[dict[str, Any]]) -> str:
    """The paper's Table I metrics per group (scenario) and agent, as Markdown.

    N_T tasks, S_T successes, S_R success rate; l_av the mean path length and N_lmin the number
    of tasks where that agent's path was the shortest, both over the tasks that *every* agent of
    the group solved; v_av the mean +- std of the speed over all steps of those episodes.
    """
    lines = [
        "| scenario | agent | N_T | S_T | S_R | l_av [m] (N_lmin / common) | v_av [m/s] | "
        "collisions | stopped (timeout or stall) | controller ms, median (p95) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for grp, rs in group(records, "group").items():
        by_agent = group(rs, "agent")
        solved = [{r["seed"] for r in a if r["is_success"]} for a in by_agent.values()]
        common = set.intersection(*solved) if solved else set()
        shortest: dict[str, int] = dict.fromkeys(by_agent, 0)
        for seed in common:
            lengths = {a: next(r["path_length_m"] for r in ar if r["seed"] == seed)
                       for a, ar in by_agent.items()}  # fmt: skip
            shortest[min(lengths, key=lengths.get)] += 1
        for agent, ar in by_agent.items():
            ok = [r for r in ar if r["seed"] in common]
            n, succ = len(ar), sum(r["is_success"] for r in ar)
            l_av = f"{np.mean([r['path_length_m'] for r in ok]):.2f}" if ok else "-"
            v_av = pooled_speed(ok)
            collisions = sum(r["outcome"] == "collision" for r in ar)
            stopped = sum(r["outcome"] in ("timeout", "stalled") for r in ar)
            ms = np.median([r["controller_ms_median"] for r in ar])
            p95 = np.median([r["controller_ms_p95"] for r in ar])
            lines.append(
                f"| {grp} | {agent} | {n} | {succ} | {100 * succ / n:.0f} % | "
                f"{l_av} ({shortest[agent]}/{len(common)}) | {v_av} | {collisions} | {stopped} | "
                f"{ms:.1f} ({p95:.1f}) |"
            )
    return "\n".join(lines) + "\n"


def navigation_paths_figure(
    records: Sequence[dict[str, Any]], path: str | Path, group_name: str, seeds: Sequence[int]
) -> None:
    """Each agent's path over the obstacles of a few worlds of one group (scenario), with the
    outcome in the legend. Worlds are rebuilt from the records' env id, kwargs and seed."""
    import gymnasium as gym

    import logmppi_gym  # noqa: F401  (registers the env ids)

    rs = [r for r in records if r["group"] == group_name and r["seed"] in set(seeds)]
    by_seed = group(rs, "seed")
    fig = Figure(figsize=(5 * len(by_seed), 5.2), dpi=100)
    FigureCanvasAgg(fig)
    for k, (seed, runs) in enumerate(sorted(by_seed.items())):
        env = gym.make(runs[0]["env_id"], **runs[0]["env_kwargs"])
        env.reset(seed=seed)
        world = env.unwrapped.world
        ax = fig.add_subplot(1, len(by_seed), k + 1)
        ax.scatter(world.centers[:, 0], world.centers[:, 1], s=4, color="tab:red")
        for r in sorted(runs, key=lambda r: r["agent"]):
            xy = np.array(r["path"])
            ax.plot(xy[:, 0], xy[:, 1], lw=1.2, color=AGENT_COLORS.get(r["agent"]),
                    label=f"{r['agent']}: {r['outcome']}, {r['path_length_m']:.1f} m")  # fmt: skip
        ax.set_aspect("equal")
        ax.set_title(f"{group_name}, world seed {seed}", fontsize=10)
        ax.legend(fontsize=7, loc="lower right")
        env.close()
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)


def wilson_interval(successes: int, trials: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of a success rate, as fractions."""
    if trials == 0:
        return 0.0, 1.0
    p = successes / trials
    centre = (p + z * z / (2 * trials)) / (1 + z * z / trials)
    half = z * np.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / (1 + z * z / trials)
    return max(0.0, centre - half), min(1.0, centre + half)


def navigation_success_figure(
    records: Sequence[dict[str, Any]],
    paper: dict[str, dict[str, Any]],
    path: str | Path,
) -> None:
    """Success rate per group (scenario) and agent with 95 % Wilson intervals, beside the
    paper's rates (hatched) where ``paper[group]["success_percent"][agent]`` gives one."""
    groups = group(records, "group")
    agents = sorted({r["agent"] for r in records})
    fig = Figure(figsize=(1.8 + 1.9 * len(groups), 4.0), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    width = 0.8 / (2 * len(agents))
    for g, (name, rs) in enumerate(groups.items()):
        by_agent = group(rs, "agent")
        for a, agent in enumerate(agents):
            runs = by_agent.get(agent, [])
            succ, n = sum(r["is_success"] for r in runs), len(runs)
            x = g - 0.4 + width * (2 * a + 0.5)
            color = AGENT_COLORS.get(agent)
            if n:
                lo, hi = wilson_interval(succ, n)
                rate = succ / n
                ax.bar(x, 100 * rate, width, color=color,
                       label=f"{agent} (ours)" if g == 0 else None)  # fmt: skip
                ax.errorbar(x, 100 * rate, yerr=[[100 * (rate - lo)], [100 * (hi - rate)]],
                            color="k", capsize=3, lw=1)  # fmt: skip
                ax.text(x, 2, f"{succ}/{n}", ha="center", fontsize=7, rotation=90, color="w")
            reported = paper.get(name, {}).get("success_percent", {}).get(agent)
            if reported is not None:
                ax.bar(x + width, reported, width, color="none", edgecolor=color, hatch="//",
                       label=f"{agent} (paper)" if g == 0 else None)  # fmt: skip
    ax.set_xticks(range(len(groups)), list(groups), fontsize=9)
    ax.set_ylabel("success rate [%]")
    ax.set_ylim(0, 105)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.08), ncol=4)
    ax.set_title("Table I: success rate, 95 % Wilson intervals (ours)", fontsize=10)
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)


def corridor_table(records: Sequence[dict[str, Any]]) -> str:
    """The pedestrian corridor per group (crowd) and agent, as Markdown: episodes, successes,
    collisions and timeouts with 95 % Wilson intervals of the success rate, the time to the goal
    and the path length over the successful episodes (median, mean), the closest gap to any
    pedestrian (mean over episodes of each one's minimum) and the time spent within 0.5 m of
    one (mean)."""
    lines = [
        "| crowd | agent | episodes | success (95 % interval) | collisions | timeouts | "
        "time to goal [s], median | path [m] | closest gap [m] | time within 0.5 m [s] |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for grp, rs in group(records, "group").items():
        for agent, ar in _by_agent(rs):
            ok = [r for r in ar if r["is_success"]]
            n = len(ar)
            lo, hi = wilson_interval(len(ok), n)
            t = f"{np.median([r['sim_time_s'] for r in ok]):.1f}" if ok else "-"
            lines.append(
                f"| {grp} | {agent} | {n} | {100 * len(ok) / n:.0f} % ({100 * lo:.0f}-"
                f"{100 * hi:.0f} %) | {sum(r['outcome'] == 'collision' for r in ar)} | "
                f"{sum(r['outcome'] == 'timeout' for r in ar)} | {t} | "
                f"{_fmt([r['path_length_m'] for r in ok])} | "
                f"{_fmt([r['pedestrian_min_gap_m'] for r in ar])} | "
                f"{_fmt([r['pedestrian_close_s'] for r in ar], 1)} |"
            )
    return "\n".join(lines) + "\n"


def corridor_figure(records: Sequence[dict[str, Any]], path: str | Path) -> None:
    """Success and collision rates against the pedestrians' speed, one line per crowd size and
    agent, with 95 % Wilson intervals."""
    cells: dict[tuple, list[dict[str, Any]]] = {}
    for r in records:
        kw = r["env_kwargs"]
        cells.setdefault((r["agent"], kw["num_pedestrians"], kw["max_speed"]), []).append(r)
    fig = Figure(figsize=(10, 4), dpi=100)
    FigureCanvasAgg(fig)
    styles = {4: ":", 8: "-", 16: "--"}
    for k, (title, outcome) in enumerate((("success", "success"), ("collision", "collision"))):
        ax = fig.add_subplot(1, 2, k + 1)
        agents = sorted({a for a, _, _ in cells}, key=lambda a: (a != "mppi", a))
        for i, agent in enumerate(agents):
            # Agents side by side at each speed, so that equal rates do not hide each other.
            shift = 0.02 * (i - (len(agents) - 1) / 2)
            for n in sorted({m for a, m, _ in cells if a == agent}):
                speeds = sorted(v for a, m, v in cells if a == agent and m == n)
                rates, err = [], [[], []]
                for v in speeds:
                    rs = cells[(agent, n, v)]
                    hits = sum(r["outcome"] == outcome for r in rs)
                    lo, hi = wilson_interval(hits, len(rs))
                    rates.append(100 * hits / len(rs))
                    err[0].append(rates[-1] - 100 * lo)
                    err[1].append(100 * hi - rates[-1])
                ax.errorbar(np.array(speeds) + shift, rates, yerr=err, ls=styles.get(n, "-"),
                            marker="o",
                            color=AGENT_COLORS.get(agent), capsize=3, lw=1.2,
                            label=f"{agent}, {n} pedestrians")  # fmt: skip
        ax.set_xlabel("pedestrians' maximum speed [m/s]")
        ax.set_ylabel(f"{title} rate [%]")
        ax.set_ylim(-3, 103)
        ax.set_title(f"{title} rate, 95 % Wilson intervals", fontsize=10)
        if k == 0:
            ax.legend(fontsize=7)
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
