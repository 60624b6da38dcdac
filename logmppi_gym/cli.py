"""The ``logmppi-gym`` command."""

from __future__ import annotations

import argparse
import shlex
import sys
from dataclasses import replace
from pathlib import Path


def _cmd_demo(args: argparse.Namespace) -> int:
    out = Path(args.out)
    if args.task == "cartpole":
        from logmppi_gym.evaluation import cartpole_experiment as ce
        from logmppi_gym.evaluation.report import cartpole_figure, cartpole_table

        configs = [c for c in ce.paper_configs() if c.num_samples == 1000 and c.sigma_u is None]
        print(
            f"Cartpole swing-up, MPPI vs log-MPPI (Sigma_u = {ce.SIGMA_U}, "
            f"M = 1000), seed {args.seed}"
        )
        records = [ce.run_episode(c, args.seed, ce.DEFAULT_TOLERANCE) for c in configs]
        print(cartpole_table(records))
        cartpole_figure(records, out / "cartpole.png")
        print(f"figure: {out / 'cartpole.png'}")
        return 0
    from logmppi_gym.evaluation import demo

    kwargs = {"obstacle_spacing": args.spacing, "world_size": args.world_size}
    print(
        f"MPPI vs log-MPPI in a {args.world_size:g} m x {args.world_size:g} m world, obstacles "
        f"{args.spacing:g} m apart, seed {args.seed} (the paper's controllers, M = 2500, N = 250)"
    )
    runs = demo.run(out, seed=args.seed, frame_every=args.frame_every, **kwargs)
    print(demo.table(runs))
    gifs = [out / f"{r['scheme']}.gif" for r in runs if r["frames"]]
    print("wrote " + ", ".join(str(p) for p in [out / "table.md", out / "fig6.png", *gifs]))
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from logmppi_gym.evaluation import bench

    schemes = args.schemes.split(",")
    if args.scaling:
        bench.run_scaling(schemes, args.repeats, args.warmup, args.device)
        return 0
    cases = (
        args.cases.split(",")
        if args.cases
        else [*bench.CASES, *bench.EPISODE_CASES, *bench.ENV_CASES]
    )
    bench.run(
        cases, schemes, args.repeats, args.warmup, args.device, args.threads,
        peers=not args.no_peers,
    )  # fmt: skip
    return 0


def _check_variants(names: list[str], option: str) -> None:
    from logmppi_gym.evaluation.ablation import VARIANTS

    for name in names:
        if name not in VARIANTS:
            raise SystemExit(f"{option} must be one of {list(VARIANTS)}, got {name!r}")


def _cmd_reproduce(args: argparse.Namespace) -> int:
    if args.variant is not None:
        _check_variants([args.variant], "--variant")
    if args.experiment == "cartpole" and args.sensitivity:
        return _reproduce_cartpole_sensitivity(args)
    if args.experiment == "cartpole":
        from logmppi_gym.evaluation import cartpole_experiment as ce
        from logmppi_gym.evaluation.report import cartpole_figure, cartpole_table

        out = Path(args.out or "docs/results/cartpole")
        records = ce.run(out, seeds=range(args.seeds or 20), progress=not args.quiet,
                         **_executor(args))  # fmt: skip
        command = _command()
        table = cartpole_table(records)
        (out / "table.md").write_text(
            f"# Cartpole swing-up (paper Sec. IV-A, Fig. 5)\n\nMade by `{command}`.\n"
            f"Converged: |x| < {ce.SwingUpTolerance().x} m and |theta - pi| < "
            f"{ce.SwingUpTolerance().theta} rad from that time to the end of the 12 s episode.\n\n"
            + table
        )
        cartpole_figure(records, out / "fig5.png")
        print(table)
        print(f"wrote {out / 'table.md'}, {out / 'fig5.png'}, {out / 'episodes.jsonl'}")
        return 0
    if args.experiment == "table1":
        from logmppi_gym.evaluation import table1
        from logmppi_gym.evaluation.paper import TABLE1_PAPER
        from logmppi_gym.evaluation.report import (
            navigation_paths_figure,
            navigation_success_figure,
            navigation_table,
        )

        out = Path(args.out or "docs/results/table1")
        scenarios = ["scenario1"] if args.scenario1 else ["scenario2", "scenario3", "scenario4"]
        if args.scenarios:
            scenarios = args.scenarios.split(",")
        overrides = {
            "env_kwargs": _json_kwargs(args.env_kwargs, "--env-kwargs"),
            "agent_kwargs": _json_kwargs(args.agent_kwargs, "--agent-kwargs"),
        }
        records = table1.run(out, scenarios, args.tasks or 50, progress=not args.quiet,
                             **_executor(args), variant=args.variant, **overrides)  # fmt: skip
        table = navigation_table(records)
        paper = "\n".join(
            f"| {name} | {p['tasks']} | {p['mppi']} | {p['log-mppi']} |"
            for name, p in TABLE1_PAPER.items()
            if name in scenarios
        )
        (out / "table.md").write_text(
            f"# Table I: known-map cluttered worlds\n\nMade by `{_command()}`.\n\n{table}\n"
            "The paper's (Table I):\n\n| scenario | tasks | MPPI | log-MPPI |\n|---|---|---|---|\n"
            f"{paper}\n"
        )
        made = [out / "table.md", out / "episodes.jsonl", out / "success_rates.png"]
        navigation_success_figure(records, TABLE1_PAPER, made[-1])
        if "scenario1" in scenarios:
            made += _scenario1_heat_map(records, out)
        for name in ("scenario2", "scenario3"):
            if name in scenarios:
                made.append(out / f"paths_{name}.png")
                navigation_paths_figure(records, made[-1], name, seeds=(0, 1, 2))
        print(table)
        print("wrote " + ", ".join(str(p) for p in made))
        return 0
    if args.experiment == "table1-ablation":
        return _reproduce_ablation(args)
    if args.experiment in ("table2", "table3"):
        return _reproduce_unknown_worlds(args)
    if args.experiment == "corridor":
        return _reproduce_corridor(args)
    raise AssertionError(args.experiment)


def _scenario1_heat_map(records: list[dict], out: Path) -> list[Path]:
    """Scenario 1 as a sweep: its random (lambda, Sigma) pooled into bins, a table and heat maps."""
    from logmppi_gym.evaluation import sweep
    from logmppi_gym.evaluation.table1 import SCENARIO1_AXES

    s1 = [r for r in records if r["group"] == "scenario1"]
    made = [out / "scenario1_bins.md", out / "heat_maps.png"]
    made[0].write_text(
        f"# Scenario 1 by (lambda, Sigma) bin\n\nMade by `{_command()}`; each task has its own "
        "world and its own point, pooled here into bins equal in log scale.\n\n"
        + sweep.table(s1, SCENARIO1_AXES, binned=True)
    )
    sweep.heat_maps(s1, SCENARIO1_AXES, made[1], binned=True)
    return made


def _reproduce_cartpole_sensitivity(args: argparse.Namespace) -> int:
    from logmppi_gym.evaluation import cartpole_experiment as ce
    from logmppi_gym.evaluation.report import sensitivity_figure, sensitivity_table

    out = Path(args.out or "docs/results/cartpole_sensitivity")
    records = ce.run(out, seeds=range(args.seeds or 10), configs=ce.sensitivity_configs(),
                     progress=not args.quiet, **_executor(args))  # fmt: skip
    table = sensitivity_table(records)
    tol = ce.SwingUpTolerance()
    (out / "table.md").write_text(
        "# Cartpole swing-up: sensitivity to the model the paper does not give\n\n"
        f"Made by `{_command()}`. Both schemes at the paper's settings (M = 1000, Sigma_u = "
        f"{ce.SIGMA_U}); converged: |x| < {tol.x} m and |theta - pi| < {tol.theta} rad from "
        "that time to the end of the 12 s episode. Ours: m_c = m_p = 1 kg, F_max = 10 N.\n\n"
        + table
    )
    sensitivity_figure(records, out / "sensitivity.png")
    print(table)
    print(f"wrote {out / 'table.md'}, {out / 'sensitivity.png'}, {out / 'episodes.jsonl'}")
    return 0


def _reproduce_ablation(args: argparse.Namespace) -> int:
    from logmppi_gym.evaluation import ablation

    out = Path(args.out or "docs/results/table1_ablation")
    variants = args.variants.split(",") if args.variants else list(ablation.VARIANTS)
    _check_variants(variants, "--variants")
    records = ablation.run(out, args.tasks or 25, variants=variants, progress=not args.quiet,
                           **_executor(args))  # fmt: skip
    table = ablation.table(records)
    sources = "\n".join(f"- `{n}`: {ablation.VARIANTS[n].source}" for n in variants)
    (out / "table.md").write_text(
        f"# Table I as the authors ran it: an ablation\n\nMade by `{_command()}`.\n\n"
        f"Variants (each changes ours in one place, `authors` in the four its code "
        f"shows):\n\n{sources}\n\n"
        "Every episode ends early once the robot has moved less than 0.25 m in 10 s "
        "(`stall_timeout`), counted with the timeouts as *stopped*.\n\n" + table
    )
    ablation.figure(records, out / "success_rates.png")
    print(table)
    print(f"wrote {out / 'table.md'}, {out / 'success_rates.png'}, {out / 'episodes.jsonl'}")
    return 0


def _reproduce_unknown_worlds(args: argparse.Namespace) -> int:
    from logmppi_gym.evaluation import unknown_worlds as uw
    from logmppi_gym.evaluation.paper import TABLE2_PAPER, TABLE3_PAPER
    from logmppi_gym.evaluation.report import route_paths_figure, route_table
    from logmppi_gym.evaluation.runner import run_specs

    if args.experiment == "table2":
        specs = uw.table2_specs(args.trials, args.forests)
        title, paper = "Table II: unknown forests, lidar costmap", TABLE2_PAPER
    else:
        specs = uw.table3_specs(args.trials, args.rooms)
        title, paper = "Table III: indoor cluttered room (simulated), lidar costmap", TABLE3_PAPER
    env_kwargs = _json_kwargs(args.env_kwargs, "--env-kwargs")
    agent_kwargs = _json_kwargs(args.agent_kwargs, "--agent-kwargs")
    specs = [replace(s, env_kwargs={**s.env_kwargs, **env_kwargs},
                     agent_kwargs={**s.agent_kwargs, **agent_kwargs}) for s in specs]  # fmt: skip
    out = Path(args.out or f"docs/results/{args.experiment}")
    records = run_specs(specs, out / "episodes.jsonl", **_executor(args),
                        progress=not args.quiet)  # fmt: skip
    table = route_table(records)
    (out / "table.md").write_text(
        f"# {title}\n\nMade by `{_command()}`.\n\n{table}\nThe paper's:\n\n{paper}"
    )
    route_paths_figure(records, out / "paths.png")
    print(table)
    print(f"wrote {out / 'table.md'}, {out / 'paths.png'}, {out / 'episodes.jsonl'}")
    return 0


def _reproduce_corridor(args: argparse.Namespace) -> int:
    from logmppi_gym.evaluation import corridor
    from logmppi_gym.evaluation.report import corridor_figure, corridor_table
    from logmppi_gym.evaluation.runner import run_specs

    env_kwargs = _json_kwargs(args.env_kwargs, "--env-kwargs")
    agent_kwargs = _json_kwargs(args.agent_kwargs, "--agent-kwargs")
    specs = [replace(s, env_kwargs={**s.env_kwargs, **env_kwargs},
                     agent_kwargs={**s.agent_kwargs, **agent_kwargs})
             for s in corridor.specs(args.seeds_corridor, args.sweep_seeds)]  # fmt: skip
    out = Path(args.out or "docs/results/corridor")
    records = run_specs(specs, out / "episodes.jsonl", **_executor(args),
                        progress=not args.quiet)  # fmt: skip
    table = corridor_table(records)
    (out / "table.md").write_text(
        "# Pedestrian corridor (the paper's Corridor #1, Sec. IV-C, and a sweep beyond it)\n\n"
        f"Made by `{_command()}`. The paper gives no table for this scenario.\n\n{table}"
    )
    corridor_figure(records, out / "rates.png")
    made = [out / "table.md", out / "rates.png", out / "episodes.jsonl"]
    if args.gif_every:
        from logmppi_gym.evaluation.demo import run_scheme, save_gif

        for scheme in corridor.AGENTS:  # seed 0 of the paper's crowd, in real time
            run = run_scheme(scheme, 0, env_kwargs, args.gif_every, corridor.ENV_ID,
                             **agent_kwargs)  # fmt: skip
            made.append(out / f"{scheme}.gif")
            save_gif(run["frames"], made[-1], fps=max(round(1 / (run["dt"] * args.gif_every)), 1))
    print(table)
    print("wrote " + ", ".join(str(p) for p in made))
    return 0


def _cmd_figures(args: argparse.Namespace) -> int:
    from logmppi_gym.evaluation import cartpole_experiment
    from logmppi_gym.evaluation.figures import figure3, figure4, figure7
    from logmppi_gym.evaluation.records import read_records
    from logmppi_gym.evaluation.report import cartpole_figure

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    figure3(out / "fig3.png")
    figure4(out / "fig4.png")
    figure7(out / "fig7.png")
    made = ["fig3.png", "fig4.png", "fig7.png"]
    # The paper's configurations at the default tolerance (a file may hold others too).
    cartpole = cartpole_experiment.select(
        read_records(Path(args.results) / "cartpole" / "episodes.jsonl")
    )
    if cartpole:
        cartpole_figure(cartpole, out / "fig5.png")
        made.append("fig5.png")
    print(f"wrote {', '.join(str(out / m) for m in made)}")
    return 0


def _json_kwargs(text: str, option: str) -> dict:
    """The keyword arguments in ``text`` (a JSON object; empty: none), or a one-line exit."""
    import json

    if not text:
        return {}
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise SystemExit(f"{option} must be a JSON object, got {text!r} ({exc})") from None
    if not isinstance(value, dict):
        raise SystemExit(f"{option} must be a JSON object, got {text!r}")
    return value


def _command() -> str:
    return "logmppi-gym " + " ".join(shlex.quote(a) for a in sys.argv[1:])


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from logmppi_gym.evaluation.report import episode_table, navigation_table
    from logmppi_gym.evaluation.runner import run_specs, specs_for

    env_kwargs = _json_kwargs(args.env_kwargs, "--env-kwargs")
    agents = args.agents.split(",")
    group = args.group or args.env
    specs = specs_for(args.env, agents, args.tasks, args.base_seed, env_kwargs, group=group)
    out = Path(args.out)
    records = run_specs(specs, out / "episodes.jsonl", **_executor(args), progress=not args.quiet)
    navigation = all(r.get("path_length_m") is not None for r in records)
    table = (navigation_table if navigation else episode_table)(records)
    (out / "table.md").write_text(f"Made by `{_command()}`.\n\n{table}")
    print(table)
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from logmppi_gym.evaluation import sweep
    from logmppi_gym.evaluation.runner import run_specs

    try:
        axes = [sweep.Axis.parse(text) for text in args.grid]
        specs = sweep.specs(args.env, args.agents.split(","), axes, args.tasks, args.random,
                            _json_kwargs(args.env_kwargs, "--env-kwargs"),
                            base_seed=args.base_seed)  # fmt: skip
    except ValueError as exc:
        raise SystemExit(f"--grid: {exc}") from None
    out = Path(args.out)
    records = run_specs(specs, out / "episodes.jsonl", **_executor(args),
                        progress=not args.quiet)  # fmt: skip
    binned = args.random is not None
    table = sweep.table(records, axes, binned)
    (out / "table.md").write_text(f"Made by `{_command()}`.\n\n{table}")
    sweep.heat_maps(records, axes, out / "heat_maps.png", binned)
    print(table)
    print(f"wrote {out / 'table.md'}, {out / 'heat_maps.png'}, {out / 'episodes.jsonl'}")
    return 0


def _cmd_stops(args: argparse.Namespace) -> int:
    from logmppi_gym.evaluation import stops
    from logmppi_gym.evaluation.records import read_records

    path = Path(args.records)
    if not path.is_file():
        raise SystemExit(f"--records must be an episodes.jsonl file, got {args.records!r}")
    records = [r for r in read_records(path) if r["outcome"] in ("timeout", "stalled")]
    if args.groups:
        wanted = set(args.groups.split(","))
        records = [r for r in records if r["group"] in wanted]
    if not records:
        raise SystemExit(f"no stopped runs (timeout or stalled) in {path} for these groups")
    out = Path(args.out or path.parent / "stops")
    out.mkdir(parents=True, exist_ok=True)
    cells: dict[tuple[str, str], list[dict]] = {}
    for r in records:
        cells.setdefault((r["group"], r["agent"]), []).append(r)
    rows, figures = [], []
    for (grp, agent), rs in cells.items():
        chosen = sorted(rs, key=lambda r: r["seed"])[: args.limit]
        rows += [stops.diagnose(r) for r in chosen]
        name = f"stop_{grp.replace('/', '_')}_{agent}_seed{chosen[0]['seed']}.png"
        stops.stop_figure(chosen[0], out / name)
        figures.append(out / name)
    table = stops.stops_table(rows)
    summary = stops.summary_table(rows)
    (out / "stops.md").write_text(
        f"# Why robots stop\n\nMade by `{_command()}`, from `{path}`: each stopped run "
        "replayed to its last step, where its controller's last iteration is read with every "
        f"rollout kept.\n\n{summary}\n{table}"
    )
    print(summary)
    print("wrote " + ", ".join(str(p) for p in [out / "stops.md", *figures]))
    return 0


def _cmd_train(args: argparse.Namespace) -> int:
    from logmppi_gym.training import train

    env_kwargs = _json_kwargs(args.env_kwargs, "--env-kwargs")
    rl_kwargs = _json_kwargs(args.rl_kwargs, "--rl-kwargs")
    try:
        out = train(args.env, args.algo, args.out, timesteps=args.timesteps, seed=args.seed,
                    n_envs=args.n_envs, env_kwargs=env_kwargs, eval_episodes=args.eval_episodes,
                    eval_freq=args.eval_freq, progress=not args.quiet,
                    rl_kwargs=rl_kwargs)  # fmt: skip
    except (ValueError, FileExistsError) as exc:
        raise SystemExit(str(exc)) from None
    print(f"wrote {out / 'model.zip'} and {out / 'logmppi_gym.json'}")
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    from logmppi_gym.evaluation.report import compare_table, navigation_success_figure
    from logmppi_gym.evaluation.runner import run_specs, specs_for

    env_kwargs = _json_kwargs(args.env_kwargs, "--env-kwargs")
    agents = args.agents.split(",")
    for name in agents:
        _, sep, path = name.partition(":")
        if sep and not Path(path).exists():
            raise SystemExit(f"--agents: no trained model at {path!r} (in {name!r})")
    specs = specs_for(args.env, agents, args.tasks, args.base_seed, env_kwargs, group=args.env)
    out = Path(args.out)
    records = run_specs(specs, out / "episodes.jsonl", **_executor(args),
                        progress=not args.quiet)  # fmt: skip
    table = compare_table(records)
    (out / "table.md").write_text(f"Made by `{_command()}`.\n\n{table}")
    navigation_success_figure(records, {}, out / "success.png")
    print(table)
    print(f"wrote {out / 'table.md'}, {out / 'success.png'}, {out / 'episodes.jsonl'}")
    return 0


def _executor(args: argparse.Namespace) -> dict:
    """The runner's executor settings from the command line."""
    return {"workers": args.workers, "backend": args.backend, "address": args.address}


def _add_executor_options(parser: argparse.ArgumentParser, workers_help: str) -> None:
    parser.add_argument("--workers", type=int, default=1, help=workers_help)
    parser.add_argument("--backend", choices=["serial", "process", "ray"], default=None,
                        help="where episodes run (default: serial for one worker, else a "
                        "local process pool); ray needs the 'ray' extra")  # fmt: skip
    parser.add_argument(
        "--address", default=None, help="--backend ray: the cluster to join (default: a local Ray)"
    )


def _add_run_options(parser: argparse.ArgumentParser, agents_help: str, tasks: int,
                     tasks_help: str) -> None:  # fmt: skip
    """What every command that runs agents on seeded tasks of one env takes."""
    parser.add_argument("--env", required=True, help="env id, e.g. logmppi_gym/ClutteredNav-v0")
    parser.add_argument("--agents", default="mppi,log-mppi", help=agents_help)
    parser.add_argument("--tasks", type=int, default=tasks, help=f"{tasks_help} ({tasks})")
    parser.add_argument("--base-seed", type=int, default=0, help="task i is seed base + i")
    _add_executor_options(parser, "episodes at a time")
    example = "JSON gym.make settings, e.g. '{\"obstacle_spacing\": 1.5}'"
    parser.add_argument("--env-kwargs", default="", help=example)
    parser.add_argument("--out", required=True, help="folder of the records and the table")
    parser.add_argument("--quiet", action="store_true")


def _non_negative_int(text: str) -> int:
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be an integer >= 0, got {value}")
    return value


def build_parser() -> argparse.ArgumentParser:
    """The ``logmppi-gym`` argument parser, one sub-command per entry of the README."""
    parser = argparse.ArgumentParser(prog="logmppi-gym", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    demo = sub.add_parser("demo", help="MPPI vs log-MPPI on one world: table, figure, GIFs")
    demo.add_argument("--task", choices=["navigation", "cartpole"], default="navigation")
    demo.add_argument("--seed", type=int, default=0)
    demo.add_argument("--world-size", type=float, default=50.0, help="navigation: side [m]")
    demo.add_argument("--spacing", type=float, default=2.0, help="navigation: obstacle spacing [m]")
    demo.add_argument("--frame-every", type=_non_negative_int, default=25,
                      help="navigation: a GIF frame every this many steps; 0: no GIF")  # fmt: skip
    demo.add_argument("--out", default="demo-output", help="output folder")
    demo.set_defaults(func=_cmd_demo)

    bench = sub.add_parser("bench", help="controller timings, one JSON line per case")
    bench.add_argument("--cases", default="", help="comma-separated; default all")
    bench.add_argument("--schemes", default="mppi,log-mppi")
    bench.add_argument(
        "--repeats", type=int, default=50, help="timed calls per case (soak: env steps per env)"
    )
    bench.add_argument("--warmup", type=int, default=5)
    bench.add_argument("--device", default="cpu")
    bench.add_argument("--threads", type=int, default=None)
    bench.add_argument(
        "--scaling",
        action="store_true",
        help="navigation over M in {256..16384} x N in {50, 100, 250} instead of the cases",
    )
    bench.add_argument(
        "--no-peers", action="store_true", help="skip pytorch-mppi even when it is installed"
    )
    bench.set_defaults(func=_cmd_bench)

    rep = sub.add_parser("reproduce", help="run one of the paper's experiments (resumable)")
    rep.add_argument("experiment", choices=["cartpole", "table1", "table1-ablation", "table2",
                                            "table3", "corridor"])  # fmt: skip
    rep.add_argument(
        "--seeds",
        type=int,
        default=None,
        help="cartpole: seeds 0..N-1 per config (20; 10 with --sensitivity)",
    )
    rep.add_argument(
        "--sensitivity",
        action="store_true",
        help="cartpole: both schemes over cart mass x pole mass x force bound",
    )
    rep.add_argument(
        "--tasks",
        type=int,
        default=None,
        help="table1: worlds per scenario (50); table1-ablation: per cell (25)",
    )
    rep.add_argument(
        "--variant",
        default=None,
        help="table1: a setup of the ablation, e.g. authors (default: ours)",
    )
    rep.add_argument(
        "--variants", default="", help="table1-ablation: e.g. ours,cell (default: all)"
    )
    _add_executor_options(rep, "episodes at a time")
    rep.add_argument("--trials", type=int, default=10, help="table2/3: trials per scheme")
    rep.add_argument("--forests", type=int, default=1, help="table2: forests 0..K-1 per route")
    rep.add_argument("--rooms", type=int, default=1, help="table3: rooms 0..K-1")
    rep.add_argument("--seeds-corridor", type=int, default=50,
                     help="corridor: seeds of the paper's crowd")  # fmt: skip
    rep.add_argument("--sweep-seeds", type=int, default=20,
                     help="corridor: seeds of each crowd size x speed cell")  # fmt: skip
    rep.add_argument("--gif-every", type=_non_negative_int, default=10,
                     help="corridor: a GIF of seed 0 per scheme, a frame every this many steps; "
                     "0: none")  # fmt: skip
    rep.add_argument("--env-kwargs", default="", help="table1/2/3, corridor: JSON env overrides")
    rep.add_argument("--agent-kwargs", default="",
                     help="table1/2/3, corridor: JSON controller overrides")  # fmt: skip
    rep.add_argument("--scenario1", action="store_true", help="table1: the lambda/Sigma sweep")
    rep.add_argument("--scenarios", default="", help="table1: e.g. scenario2,scenario3")
    rep.add_argument("--out", default=None, help="output folder (default docs/results/NAME)")
    rep.add_argument("--quiet", action="store_true")
    rep.set_defaults(func=_cmd_reproduce)

    fig = sub.add_parser("figures", help="the paper's figures (Fig. 5 from the cartpole records)")
    fig.add_argument("--out", default="docs/figures")
    fig.add_argument("--results", default="docs/results", help="where reproduce wrote records")
    fig.set_defaults(func=_cmd_figures)

    ev = sub.add_parser("evaluate", help="agents x seeded tasks on one env (resumable)")
    _add_run_options(ev, agents_help="e.g. mppi,log-mppi", tasks=10, tasks_help="seeded tasks")
    ev.add_argument("--group", default="", help="label stored with the records")
    ev.set_defaults(func=_cmd_evaluate)
    tr = sub.add_parser("train", help="train an SB3 baseline with the shipped hyperparameters")
    tr.add_argument("--env", required=True, help="env id, e.g. logmppi_gym/CartPoleSwingUp-v0")
    tr.add_argument("--algo", choices=["sac", "ppo", "td3", "tqc"], default="sac")
    tr.add_argument("--timesteps", type=int, default=None,
                    help="env steps (default: the hyperparameters' n_timesteps)")  # fmt: skip
    tr.add_argument("--seed", type=int, default=0)
    tr.add_argument("--n-envs", type=int, default=None, help="parallel envs")
    tr.add_argument("--env-kwargs", default="", help="JSON gym.make settings")
    tr.add_argument("--rl-kwargs", default="",
                    help='JSON RL wrapper settings over the shipped ones, e.g. '
                    '\'{"success_bonus": 1.0}\' (the shaped reward)')  # fmt: skip
    tr.add_argument("--eval-episodes", type=int, default=5)
    tr.add_argument("--eval-freq", type=int, default=10_000, help="env steps between evaluations")
    tr.add_argument("--out", required=True, help="a new folder for the model")
    tr.add_argument("--quiet", action="store_true")
    tr.set_defaults(func=_cmd_train)

    cmp = sub.add_parser("compare", help="agents (MPPI, trained models) on the same seeded tasks")
    _add_run_options(cmp, agents_help="e.g. mppi,log-mppi,sac:runs/sac", tasks=50,
                     tasks_help="seeded tasks")  # fmt: skip
    cmp.set_defaults(func=_cmd_compare)

    sw = sub.add_parser("sweep", help="two controller settings over a grid: tables, heat maps")
    _add_run_options(sw, agents_help="e.g. mppi,log-mppi", tasks=10,
                     tasks_help="seeded tasks per point")  # fmt: skip
    sw.add_argument(
        "--grid",
        nargs=2,
        required=True,
        metavar="NAME=LOW:HIGH:log|lin:COUNT",
        help="the two swept MPPIConfig fields, e.g. lambda_=0.01:10:log:8",
    )
    sw.add_argument(
        "--random",
        type=int,
        default=None,
        help="K random points in the grid's ranges instead of the grid",
    )
    sw.set_defaults(func=_cmd_sweep)

    st = sub.add_parser("stops", help="why stopped runs stopped: replay them, read the controller")
    st.add_argument("--records", required=True, help="an episodes.jsonl of navigation runs")
    st.add_argument("--groups", default="", help="e.g. scenario2/ours,scenario2/authors")
    st.add_argument("--limit", type=int, default=5, help="stops per group and agent, by seed")
    st.add_argument("--out", default=None, help="default: the records' folder / stops")
    st.set_defaults(func=_cmd_stops)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the `logmppi-gym` command with `argv` (default: the process arguments); the exit
    status."""
    args = build_parser().parse_args(argv)
    for name in ("seeds", "tasks", "workers", "trials", "forests", "rooms", "seeds_corridor",
                 "limit", "timesteps", "n_envs", "eval_episodes", "eval_freq",
                 "random"):  # fmt: skip
        value = getattr(args, name, 1)
        if value is not None and value < 1:
            raise SystemExit(f"--{name} must be >= 1, got {getattr(args, name)}")
    from logmppi_gym.evaluation.runner import EpisodesFailed

    try:
        return args.func(args)
    except KeyboardInterrupt:
        # Records are written as episodes finish: the same command skips what is there.
        print("\ninterrupted: every finished episode is in the records; run the same command "
              "again to resume", file=sys.stderr)  # fmt: skip
        return 130
    except EpisodesFailed as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    raise SystemExit(main())
