"""mutmut's hooks for the mutation score of the formula modules (docs/testing.md).

mutmut (2.x, which edits the source in place and so works with numba's kernels) imports this
file from the working directory. For each mutant it runs only the tests of the mutated module,
stopping at the first failure, and it leaves out mutants of error-message text: the validation
tests match the parameter a message names, not its wording.
"""

from __future__ import annotations

# The tests that speak for each formula module, the quickest to fail first.
TESTS = {
    "logmppi_gym/agents/sampling.py": ["test_sampling.py", "test_equations.py", "test_mppi.py"],
    "logmppi_gym/agents/smoothing.py": ["test_smoothing.py", "test_mppi.py"],
    "logmppi_gym/agents/kernels.py": ["test_equations.py", "test_fast_path.py"],
    "logmppi_gym/agents/controller.py": ["test_equations.py", "test_mppi.py", "test_agents.py"],
    "logmppi_gym/models/unicycle.py": ["test_equations.py", "test_navigation.py"],
    "logmppi_gym/models/cartpole.py": ["test_equations.py", "test_cartpole.py"],
    "logmppi_gym/envs/cartpole/cost.py": ["test_equations.py", "test_cartpole.py"],
    "logmppi_gym/envs/navigation/costmap.py": ["test_navigation.py", "test_unknown_worlds.py"],
    "logmppi_gym/envs/navigation/problem.py": ["test_equations.py", "test_navigation.py"],
    "logmppi_gym/envs/navigation/kernels.py": ["test_equations.py", "test_fast_path.py"],
}

# pytest exits 2 when a mutant breaks the import of a test module, and mutmut 2 counts every
# exit status but 1 as a surviving mutant: any failure is made status 1.
_COMMAND = "sh -c 'python -m pytest -x -q -n 0 -p no:cacheprovider -m \"not slow\" {tests} || exit 1'"

# Source lines that only build an error message (its text, or the raise that carries it).
_MESSAGE_STARTS = ("raise ", 'f"', '"', "f'", "'")


def pre_mutation(context) -> None:  # noqa: ANN001 - mutmut's Context
    """Pick the module's tests; skip mutants of message text."""
    tests = TESTS.get(context.filename.replace("\\", "/"))
    if tests is None:
        raise ValueError(
            f"mutmut_config.TESTS has no tests for {context.filename!r}; add the module there "
            "or leave it out of [tool.mutmut] paths_to_mutate"
        )
    if context.current_source_line.strip().startswith(_MESSAGE_STARTS):
        context.skip = True
        return
    context.config.test_command = _COMMAND.format(tests=" ".join(f"tests/{t}" for t in tests))
