"""Episode functions for the runner's worker processes: module level, so that they pickle, and
in a module of their own that imports no more than the runner, so that a spawned worker starts
quickly (a worker imports the module that defines its function)."""


def record(spec):
    return {"group": spec.group, "agent": spec.agent, "seed": spec.seed, "env_id": spec.env_id,
            "env_kwargs": spec.env_kwargs, "agent_kwargs": spec.agent_kwargs}  # fmt: skip


def failing_episode(spec):
    """Seed 0 always fails; seed 1 fails at its first try only (a file remembers it); the
    others succeed."""
    import pathlib

    if spec.seed == 0:
        raise RuntimeError("episode 0 failed")
    if spec.seed == 1:
        flag = pathlib.Path(spec.env_kwargs["scratch"]) / "seed1-tried"
        if not flag.exists():
            flag.touch()
            raise RuntimeError("episode 1 failed once")
    return record(spec)


def killed_episode(spec):
    """Seed 0's worker dies (as if killed or out of memory) at its first try only."""
    import os
    import pathlib

    flag = pathlib.Path(spec.env_kwargs["scratch"]) / "seed0-died"
    if spec.seed == 0 and not flag.exists():
        flag.touch()
        os._exit(1)
    return record(spec)
