"""Write the docs site's pages that come from the code: one per registered env id, and the
controller presets.

Each page (``docs/environments/<Name>.md``) holds the id's ``gym.make`` line, its spaces (their
reprs, as ``gym.make(id)`` builds them), the env class's docstring (its spec card), its keyword
arguments with their defaults (from the class's signature) and a rendered frame
(``<Name>.png``: the paper's log-MPPI driving the env's first seeded episode for a few steps,
its sampled rollouts drawn). ``docs/environments/index.md`` lists the ids;
``docs/presets.md`` is the table of ``logmppi_gym.agents.presets.PRESETS``.

    python docs/_scripts/reference_pages.py              # pages and frames
    python docs/_scripts/reference_pages.py --check      # exit 1 if a page differs from the code
    python docs/_scripts/reference_pages.py --no-frames  # pages only
"""

from __future__ import annotations

import argparse
import importlib
import inspect
import re
import sys
from pathlib import Path

import gymnasium as gym

import logmppi_gym
from logmppi_gym.envs import ENV_IDS

DOCS = Path(__file__).resolve().parents[1]
PAGES = DOCS / "environments"
# Steps of log-MPPI before the frame: the cartpole mid-swing, a robot on its way.
FRAME_STEPS = {"logmppi_gym/CartPoleSwingUp-v0": 150}
NAV_FRAME_STEPS = 60
FRAME_SEED = 0
# Sphinx roles in the docstrings, shown as code on the site: :class:`~a.b.C` -> `C`.
_ROLE = re.compile(r":(?:class|mod|func|meth|attr|data|obj):`(~?)([^`]+)`")


def page_name(env_id: str) -> str:
    """``"logmppi_gym/ForestNav-v0"`` -> ``"ForestNav-v0"``."""
    return env_id.split("/", 1)[1]


def _markdown(doc: str) -> str:
    def role(m: re.Match) -> str:
        target = m.group(2)
        return f"``{target.rsplit('.', 1)[-1] if m.group(1) else target}``"

    return _ROLE.sub(role, inspect.cleandoc(doc))


def env_class(env_id: str) -> type:
    module, name = gym.spec(env_id).entry_point.split(":")
    return getattr(importlib.import_module(module), name)


def arguments_table(cls: type) -> str:
    lines = ["| argument | default |", "|---|---|"]
    for name, p in inspect.signature(cls.__init__).parameters.items():
        if name == "self" or p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
            continue
        default = "required" if p.default is p.empty else f"`{p.default!r}`"
        lines.append(f"| `{name}` | {default} |")
    return "\n".join(lines)


def page(env_id: str) -> str:
    """The Markdown page of ``env_id``."""
    cls = env_class(env_id)
    spec = gym.spec(env_id)
    env = gym.make(env_id)
    name = page_name(env_id)
    limit = spec.max_episode_steps
    rows = [
        ("id", f"`{env_id}`"),
        ("make", f'`gym.make("{env_id}")` after `import logmppi_gym`'),
        ("class", f"`{cls.__module__}.{cls.__name__}`"),
        ("action space", f"`{env.action_space!r}`"),
        ("observation space", f"`{env.observation_space!r}`"),
        ("episode length", f"{limit} steps (TimeLimit)" if limit else "the env's own time limit"),
        ("render modes", ", ".join(f'`"{m}"`' for m in cls.metadata["render_modes"])),
    ]
    env.close()
    table = "\n".join(["| | |", "|---|---|", *(f"| {k} | {v} |" for k, v in rows)])
    return (
        f"# {name}\n\n"
        "<!-- Written by docs/_scripts/reference_pages.py from the env; edit its docstring. -->\n\n"
        f"![{name}]({name}.png)\n\n"
        f"{table}\n\n"
        f"{_markdown(cls.__doc__)}\n\n"
        f"## Keyword arguments and defaults\n\n"
        f'`gym.make("{env_id}", **kwargs)` passes them to `{cls.__name__}`:\n\n'
        f"{arguments_table(cls)}\n"
    )


def index() -> str:
    lines = [
        "# Environments",
        "",
        "Every id is registered when `logmppi_gym` is imported. Each page shows the env's spec "
        "card (its class docstring), its spaces and its keyword arguments with their defaults.",
        "",
        "| id | summary |",
        "|---|---|",
    ]
    for env_id in ENV_IDS:
        module = inspect.getmodule(env_class(env_id))
        summary = inspect.cleandoc(module.__doc__).splitlines()[0].split(": ", 1)[-1]
        lines.append(f"| [`{env_id}`]({page_name(env_id)}.md) | {summary} |")
    return "\n".join(lines) + "\n"


# The presets' columns: MPPIConfig fields, in this order, then any other a preset sets.
_PRESET_FIELDS = ("sampler", "num_samples", "horizon", "lambda_", "noise_sigma", "nu",
                  "control_cost_scale", "sg_window", "sg_order")  # fmt: skip


def presets() -> str:
    """The Markdown page of the controller presets."""
    from logmppi_gym.agents.presets import PRESETS

    fields = list(_PRESET_FIELDS)
    fields += sorted({k for p in PRESETS.values() for k in p} - set(fields))
    lines = [
        "# Presets",
        "",
        "<!-- Written by docs/_scripts/reference_pages.py from logmppi_gym/agents/presets.py. -->",
        "",
        "`make_agent(scheme, env)` takes these `MPPIConfig` fields for the env's task "
        "(`env.unwrapped.planning_problem().name`); keyword arguments override any of them. "
        "`logmppi_gym/agents/presets.py` names the paper's section for each number.",
        "",
        "| task | scheme | " + " | ".join(f"`{f}`" for f in fields) + " |",
        "|---|---|" + "---|" * len(fields),
    ]
    for (task, scheme), values in PRESETS.items():
        cells = [f"{values[f]!r}" if f in values else "-" for f in fields]
        lines.append(f"| `{task}` | `{scheme}` | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def frame(env_id: str, path: Path) -> None:
    """A frame of log-MPPI in the env's first seeded episode, its rollouts drawn."""
    from matplotlib.image import imsave

    env = gym.make(env_id, render_mode="rgb_array")
    obs, _ = env.reset(seed=FRAME_SEED)
    agent = logmppi_gym.make_agent("log-mppi", env, seed=FRAME_SEED)
    for _ in range(FRAME_STEPS.get(env_id, NAV_FRAME_STEPS)):
        obs, _, terminated, truncated, _ = env.step(agent.act(obs))
        if terminated or truncated:
            break
    if hasattr(env.unwrapped, "attach_plan"):
        env.unwrapped.attach_plan(agent.plan)
    imsave(path, env.render())
    env.close()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare, write nothing")
    parser.add_argument("--no-frames", action="store_true", help="pages only")
    args = parser.parse_args(argv)
    expected = {PAGES / "index.md": index(), DOCS / "presets.md": presets()}
    expected |= {PAGES / f"{page_name(i)}.md": page(i) for i in ENV_IDS}
    if args.check:
        stale = [p for p, text in expected.items() if not p.is_file() or p.read_text() != text]
        for p in stale:
            print(f"{p} differs from the env; run python docs/_scripts/reference_pages.py")
        return 1 if stale else 0
    PAGES.mkdir(parents=True, exist_ok=True)
    for p, text in expected.items():
        p.write_text(text)
        print(f"wrote {p}")
    if not args.no_frames:
        for env_id in ENV_IDS:
            png = PAGES / f"{page_name(env_id)}.png"
            frame(env_id, png)
            print(f"wrote {png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
