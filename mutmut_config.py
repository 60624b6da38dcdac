"""mutmut's hooks for the mutation score of the formula modules (docs/testing.md).

mutmut (2.x, which edits the source in place and so works with numba's kernels) imports this
file from the working directory. For each mutant it runs only the tests of the mutated module,
stopping at the first failure, and it leaves out mutants of error-message text: the validation
tests match the parameter a message names, not its wording.
"""

from __future__ import annotations

# The tests that speak for each formula module, as pytest arguments: the quick oracles first,
# so that most mutants fail before a kernel recompiles (a mutant of a module that kernels
# compile in drops their cache, numba_cache.py), then the module's broader tests.
_EQ = "test_equations.py"
_FROZEN = "test_validation.py::test_shared_defaults_cannot_be_changed_in_place"
TESTS = {
    "logmppi_gym/agents/smoothing.py": ["test_smoothing.py", "test_mppi.py"],
    "logmppi_gym/agents/sampling.py": ["test_sampling.py", _EQ, "test_mppi.py"],
    "logmppi_gym/agents/controller.py": [_EQ, "test_mppi.py", "test_agents.py"],
    "logmppi_gym/agents/kernels.py": [_EQ, "test_fast_path.py"],
    "logmppi_gym/models/unicycle.py": [
        f"{_EQ}::test_eq11_unicycle_by_hand",
        _FROZEN,
        _EQ,
        "test_navigation.py",
        "test_validation.py",
    ],
    "logmppi_gym/models/cartpole.py": [
        "test_cartpole.py::test_accelerations_match_the_lagrangian",
        "test_cartpole.py::test_step_is_one_rk4_step_of_the_lagrangian",
        "test_cartpole.py::test_energy_by_hand",
        _FROZEN,
        "test_cartpole.py",
        _EQ,
    ],
    "logmppi_gym/envs/cartpole/cost.py": [
        f"{_EQ}::test_eq10_with_distinct_weights",
        f"{_EQ}::test_eq10_worked_example",
        _FROZEN,
        "test_cartpole.py",
        _EQ,
    ],
    "logmppi_gym/envs/navigation/costmap.py": ["test_navigation.py", "test_unknown_worlds.py"],
    "logmppi_gym/envs/navigation/problem.py": [_FROZEN, _EQ, "test_navigation.py"],
    "logmppi_gym/envs/navigation/kernels.py": [_EQ, "test_fast_path.py"],
}

# pytest exits 2 when a mutant breaks the import of a test module, and mutmut 2 counts every
# exit status but 1 as a surviving mutant: any failure is made status 1.
_PYTEST = 'python -m pytest -x -q -n 0 -p no:cacheprovider -m "not slow"'
_COMMAND = f"sh -c '{_PYTEST} {{tests}} || exit 1'"

# Source lines that only build an error message (its text, or the raise that carries it).
_MESSAGE_STARTS = ("raise ", 'f"', '"', "f'", "'")


def pre_mutation(context) -> None:  # context: mutmut's Context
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
