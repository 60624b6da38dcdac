"""The ``logmppi-gym`` command."""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path


def _cmd_demo(args: argparse.Namespace) -> int:
    out = Path(args.out)
    if args.task == "cartpole":
        from logmppi_gym.evaluation.experiments import cartpole as ce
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
    from logmppi_gym.bench import cases as bench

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
    from logmppi_gym.evaluation.experiments.ablation import VARIANTS

    for name in names:
        if name not in VARIANTS:
            raise SystemExit(f"{option} must be one of {list(VARIANTS)}, got {name!r}")


def _cmd_reproduce(args: argparse.Namespace) -> int:
    if args.variant is not None:
        _check_variants([args.variant], "--variant")
    common = {"command": _command(), "progress": not args.quiet, **_executor(args)}
    overrides = {
        "env_kwargs": _json_kwargs(args.env_kwargs, "--env-kwargs"),
        "agent_kwargs": _json_kwargs(args.agent_kwargs, "--agent-kwargs"),
    }
    name = args.experiment
    if name == "cartpole":
        from logmppi_gym.evaluation.experiments import cartpole

        if args.sensitivity:
            out = args.out or "docs/results/cartpole_sensitivity"
            done = cartpole.reproduce_sensitivity(out, args.seeds or 10, **common)
        else:
            done = cartpole.reproduce(args.out or "docs/results/cartpole", args.seeds or 20,
                                      **common)  # fmt: skip
    elif name == "table1":
        from logmppi_gym.evaluation.experiments import table1

        scenarios = ["scenario1"] if args.scenario1 else ["scenario2", "scenario3", "scenario4"]
        if args.scenarios:
            scenarios = args.scenarios.split(",")
        done = table1.reproduce(args.out or "docs/results/table1", scenarios, args.tasks or 50,
                                args.variant, base_seed=args.base_seed, **overrides,
                                **common)  # fmt: skip
    elif name == "table1-ablation":
        from logmppi_gym.evaluation.experiments import ablation

        variants = args.variants.split(",") if args.variants else list(ablation.VARIANTS)
        _check_variants(variants, "--variants")
        done = ablation.reproduce(args.out or "docs/results/table1_ablation", args.tasks or 25,
                                  variants, **common)  # fmt: skip
    elif name in ("table2", "table3"):
        from logmppi_gym.evaluation.experiments import unknown_worlds

        worlds = args.forests if name == "table2" else args.rooms
        done = unknown_worlds.reproduce(name, args.out or f"docs/results/{name}",
                                        args.trials or 10, worlds, **overrides,
                                        **common)  # fmt: skip
    elif name == "barn":
        from logmppi_gym.evaluation.experiments import barn

        try:
            worlds = barn.world_ids(args.worlds)
        except ValueError as exc:
            raise SystemExit(f"--worlds: {exc}") from None
        agents = args.agents.split(",") if args.agents else list(barn.AGENTS)
        done = barn.reproduce(args.out or "docs/results/barn", worlds, args.trials or barn.TRIALS,
                              agents, **overrides, **common)  # fmt: skip
    elif name == "corridor":
        from logmppi_gym.evaluation.experiments import corridor

        done = corridor.reproduce(args.out or "docs/results/corridor", args.seeds_corridor,
                                  args.sweep_seeds, args.gif_every, **overrides,
                                  **common)  # fmt: skip
    else:
        raise AssertionError(name)
    print(done.table)
    print("wrote " + ", ".join(str(p) for p in done.files))
    return 0


def _cmd_figures(args: argparse.Namespace) -> int:
    from logmppi_gym.evaluation.experiments import cartpole as cartpole_experiment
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
    from logmppi_gym.evaluation.tasks import evaluate

    done = evaluate(args.env, args.agents.split(","), args.tasks, args.out, args.base_seed,
                    _json_kwargs(args.env_kwargs, "--env-kwargs"), args.group,
                    command=_command(), progress=not args.quiet, **_executor(args))  # fmt: skip
    print(done.table)
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from logmppi_gym.evaluation import sweep

    try:
        axes = [sweep.Axis.parse(text) for text in args.grid]
        sweep.points(axes, args.random)  # the axes and the count, checked before any episode
    except ValueError as exc:
        raise SystemExit(f"--grid: {exc}") from None
    done = sweep.run(args.env, args.agents.split(","), axes, args.tasks, args.out, args.random,
                     _json_kwargs(args.env_kwargs, "--env-kwargs"), args.base_seed,
                     command=_command(), progress=not args.quiet, **_executor(args))  # fmt: skip
    print(done.table)
    print("wrote " + ", ".join(str(p) for p in done.files))
    return 0


def _cmd_stops(args: argparse.Namespace) -> int:
    from logmppi_gym.evaluation import stops

    groups = args.groups.split(",") if args.groups else None
    try:
        done = stops.report(args.records, groups, args.limit, args.out, command=_command())
    except ValueError as exc:
        raise SystemExit(str(exc)) from None
    print(done.table)
    print("wrote " + ", ".join(str(p) for p in done.files))
    return 0


def _cmd_train(args: argparse.Namespace) -> int:
    from logmppi_gym.training import train

    env_kwargs = _json_kwargs(args.env_kwargs, "--env-kwargs")
    rl_kwargs = _json_kwargs(args.rl_kwargs, "--rl-kwargs")
    hyperparams = _json_kwargs(args.hyperparams, "--hyperparams")
    try:
        out = train(args.env, args.algo, args.out, timesteps=args.timesteps, seed=args.seed,
                    n_envs=args.n_envs, env_kwargs=env_kwargs, eval_episodes=args.eval_episodes,
                    eval_freq=args.eval_freq, progress=not args.quiet,
                    rl_kwargs=rl_kwargs, hyperparams=hyperparams)  # fmt: skip
    except (ValueError, FileExistsError) as exc:
        raise SystemExit(str(exc)) from None
    print(f"wrote {out / 'model.zip'} and {out / 'logmppi_gym.json'}")
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    from logmppi_gym.evaluation.tasks import compare

    try:
        done = compare(args.env, args.agents.split(","), args.tasks, args.out, args.base_seed,
                       _json_kwargs(args.env_kwargs, "--env-kwargs"), command=_command(),
                       progress=not args.quiet, **_executor(args))  # fmt: skip
    except ValueError as exc:
        raise SystemExit(str(exc)) from None
    print(done.table)
    print("wrote " + ", ".join(str(p) for p in done.files))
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
                                            "table3", "corridor", "barn"])  # fmt: skip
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
        "--base-seed",
        type=int,
        default=0,
        help="table1: task i is world seed base + i (0: the evaluation worlds; 1000+: training)",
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
    rep.add_argument(
        "--trials",
        type=int,
        default=None,
        help="table2/3: trials per scheme (10); barn: per world and agent (3)",
    )
    rep.add_argument(
        "--worlds",
        default="test",
        help="barn: test (0, 6, ..., 294), train, all, or indices like 0,6,12",
    )
    rep.add_argument(
        "--agents", default="", help="barn: agents, e.g. mppi,log-mppi (default: those two)"
    )
    rep.add_argument(
        "--forests",
        type=int,
        default=None,
        help="table2: generated forests 0..K-1 per route (default: the authors')",
    )
    rep.add_argument("--rooms", type=int, default=1, help="table3: rooms 0..K-1")
    rep.add_argument("--seeds-corridor", type=int, default=50,
                     help="corridor: seeds of the paper's crowd")  # fmt: skip
    rep.add_argument("--sweep-seeds", type=int, default=20,
                     help="corridor: seeds of each crowd size x speed cell")  # fmt: skip
    rep.add_argument("--gif-every", type=_non_negative_int, default=10,
                     help="corridor: a GIF of seed 0 per scheme, a frame every this many steps; "
                     "0: none")  # fmt: skip
    rep.add_argument("--env-kwargs", default="",
                     help="table1/2/3, corridor, barn: JSON env overrides")  # fmt: skip
    rep.add_argument("--agent-kwargs", default="",
                     help="table1/2/3, corridor, barn: JSON controller overrides")  # fmt: skip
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
    tr.add_argument("--hyperparams", default="",
                    help="JSON algorithm settings over the shipped ones, e.g. "
                    '\'{"gamma": 0.99}\'')  # fmt: skip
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
    from logmppi_gym.evaluation.runner import EpisodesFailed, SettingsChanged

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
    except SettingsChanged as exc:
        raise SystemExit(f"error: {exc}") from None


if __name__ == "__main__":
    raise SystemExit(main())
