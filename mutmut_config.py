"""mutmut's hooks and the mutation score of the formula and outcome modules (docs/testing.md).

mutmut (2.x, which edits the source in place and so works with numba's kernels) imports this
file from the working directory. For each mutant it runs only the tests of the mutated module,
stopping at the first failure. It leaves out mutants of error-message text (the validation
tests match the parameter a message names, not its wording) and the mutants listed in
``EQUIVALENT``, which no test can kill. ``python mutmut_config.py`` prints the score per module
and every surviving mutant from mutmut's cache, read-only.
"""

from __future__ import annotations

import re
import sys

# The tests that speak for each formula module, as pytest arguments: the quick oracles first,
# so that most mutants fail before a kernel recompiles (a mutant of a module that kernels
# compile in drops their cache, numba_cache.py), then the module's broader tests.
_EQ = "test_equations.py"
_FROZEN = "test_validation.py::test_shared_defaults_cannot_be_changed_in_place"
_DEFAULTS = f"{_EQ}::test_default_constants_are_the_papers_and_the_cited_codes"
_KERNEL_ORACLES = [
    f"test_fast_path.py::{name}"
    for name in (
        "test_gaussian_draws_are_splitmix64_box_muller",
        "test_standard_normals_are_standard_normal",
        "test_kernel_nln_draw_has_the_formula_moments",
        "test_perturbation_kernel_applies_bounds_and_cost",
        "test_block_updates_combine_to_the_single_pass_update",
        "test_weights_below_the_floor_are_zero_and_above_it_kept",
        "test_sample_controls_draws_again_what_the_pass_drew",
    )
]
TESTS = {
    "logmppi_gym/agents/smoothing.py": ["test_smoothing.py", "test_mppi.py"],
    "logmppi_gym/agents/sampling.py": [
        "test_sampling.py",
        "test_correlated_samplers.py",
        "test_kernel_team.py",
        _EQ,
        "test_validation.py",
        "test_mppi.py",
    ],
    "logmppi_gym/agents/controller.py": [
        _EQ,
        "test_validation.py",
        "test_correlated_samplers.py",
        "test_mppi.py",
        "test_agents.py",
        "test_path_critics.py",
    ],
    "logmppi_gym/agents/backends.py": [
        _EQ,
        "test_mppi.py",
        "test_fast_path.py",
        "test_kernel_team.py",
    ],
    # The kernels' own oracles first (tests/test_kernel_oracles.py: each kernel alone against
    # its formula, one small kernel compiled per test), where most other tests compile a whole
    # fused driver (10-20 s a mutant).
    "logmppi_gym/agents/kernels.py": [
        "test_kernel_oracles.py",
        *_KERNEL_ORACLES,
        _EQ,
        "test_fast_path.py",
        "test_mppi.py",
    ],
    "logmppi_gym/agents/fused/sample_kernels.py": [
        "test_kernel_oracles.py",
        *_KERNEL_ORACLES,
        f"{_EQ}::test_eq3_in_the_kernels_lane_arithmetic",
        _EQ,
        "test_sampling.py",
        "test_fast_path.py",
        "test_correlated_samplers.py",
    ],
    "logmppi_gym/agents/noise_filters.py": ["test_correlated_samplers.py", "test_fast_path.py"],
    "logmppi_gym/models/unicycle.py": [
        f"{_EQ}::test_eq11_unicycle_by_hand",
        _DEFAULTS,
        _FROZEN,
        _EQ,
        "test_navigation.py",
        "test_validation.py",
        # wrap_angle: the goal's heading tolerance and the critics' angles
        "test_outcome_edges.py",
        "test_path_critics.py",
    ],
    "logmppi_gym/models/cartpole.py": [
        "test_cartpole.py::test_accelerations_match_the_lagrangian",
        "test_cartpole.py::test_step_is_one_rk4_step_of_the_lagrangian",
        "test_cartpole.py::test_energy_by_hand",
        _DEFAULTS,
        _FROZEN,
        "test_cartpole.py",
        _EQ,
        "test_validation.py",
    ],
    "logmppi_gym/envs/cartpole/cost.py": [
        f"{_EQ}::test_eq10_with_distinct_weights",
        f"{_EQ}::test_eq10_worked_example",
        _DEFAULTS,
        _FROZEN,
        "test_cartpole.py",
        _EQ,
        "test_validation.py",
    ],
    "logmppi_gym/envs/navigation/costmap.py": [
        "test_validation.py::test_bad_settings_name_themselves",
        "test_validation.py::test_inflation_parameters_cannot_change_under_their_cached_distance_bins",
        "test_validation.py::test_an_inflation_radius_equal_to_the_inscribed_one_or_zero_is_allowed",
        "test_validation.py::test_inflation_takes_maps_up_to_65535_cells_a_side",
        "test_unknown_worlds.py::test_a_wavefront_queue_too_small_runs_again_with_twice_the_room",
        "test_unknown_worlds.py::test_the_wavefront_reports_a_queue_too_small_for_the_lethal_cells",
        "test_unknown_worlds.py::test_inflation_at_the_authors_radius_reaches_five_cells",
        "test_unknown_worlds.py::test_a_cell_at_the_waves_edge_still_spreads_to_its_other_neighbours",
        "test_unknown_worlds.py::test_rasterized_circles_take_the_cells_whose_centres_lie_inside_or_on_them",
        "test_unknown_worlds.py::test_rasterized_boxes_take_the_cells_whose_centres_lie_inside_them",
        "test_unknown_worlds.py::test_inflation_matches_a_port_of_costmap_2d",
        "test_navigation.py::test_inflation_matches_costmap_2d_formula",
        "test_navigation.py::test_cell_obstacles_are_one_costmap_cell_each",
        "test_navigation.py",
        "test_unknown_worlds.py",
    ],
    "logmppi_gym/envs/navigation/problem.py": [
        _DEFAULTS,
        _FROZEN,
        _EQ,
        "test_fast_path.py::test_the_recipe_and_the_lane_context_are_in_the_controls_dtype",
        "test_navigation.py",
        "test_fast_path.py::test_seeded_forest_steps_are_the_same_with_the_footprint_windows_or_without",
        "test_path_critics.py",
    ],
    # The cartpole's lanes on the fast path: the model's sine and cosine, and the lane task
    # that compiles the model and Eq. 10 from their own source.
    "logmppi_gym/lane_math.py": [
        "test_fast_path.py::test_polynomial_sin_cos",
        "test_fast_path.py::test_lane_sin_cos_in_a_vectorised_loop_keep_the_argument_precision",
        "test_fast_path.py::test_lane_sin_cos_compile_in_the_argument_dtype",
        "test_kernel_oracles.py::test_cartpole_lanes_are_the_models_steps_and_eq10",
        "test_fast_path.py",
        "test_cartpole.py",
    ],
    "logmppi_gym/envs/cartpole/kernels.py": [
        "test_kernel_oracles.py::test_cartpole_lanes_are_the_models_steps_and_eq10",
        "test_fast_path.py",
        "test_cartpole.py",
    ],
    # The footprint windows: the bits and the window's lookups first (small kernels), then the
    # lanes that use them and an episode either way.
    "logmppi_gym/envs/navigation/footprint_window.py": [
        "test_kernel_oracles.py::test_column_bits_are_the_mask_down_each_column",
        "test_kernel_oracles.py::test_row_length_is_the_power_of_two_at_or_above",
        "test_kernel_oracles.py::test_row_length_names_a_bad_column_count",
        "test_kernel_oracles.py::test_window_lookups_are_on_where_the_host_has_avx512",
        "test_kernel_oracles.py::test_window_hits_count_only_into_float_lanes",
        "test_kernel_oracles.py::test_window_hits_are_the_points_lookups_or_nothing",
        "test_kernel_oracles.py::test_navigation_lanes_by_eq11_and_eq12",
        "test_navigation.py::test_footprint_windows_are_on_by_default_and_off_leave_the_lane_task_no_bits",
        "test_navigation.py::test_occupancy_follows_maps_of_another_size_and_the_bound_dtype",
        "test_fast_path.py::test_seeded_forest_steps_are_the_same_with_the_footprint_windows_or_without",
    ],
    "logmppi_gym/envs/navigation/kernels.py": [
        "test_kernel_oracles.py::test_navigation_lanes_by_eq11_and_eq12",
        f"{_EQ}::test_eq12_navigation_cost",
        f"{_EQ}::test_eq12_counts_each_colliding_step",
        "test_fast_path.py::test_navigation_kernel_takes_both_turn_branches",
        "test_fast_path.py::test_navigation_kernel_reads_samples_last_views",
        _EQ,
        "test_fast_path.py",
        "test_navigation.py",
    ],
}
# The modules that decide a run's outcome (collisions, goals, info, the adapters, the records
# and tables): each one's own tests, the edge and table tests first.
_EDGES = "test_outcome_edges.py"
_TABLES = "test_outcome_tables.py"
_ADAPTER = "test_sb3_adapter.py"
_STOPS_CLI = "test_cli.py::test_stops_replays_stopped_runs_and_writes_a_table_and_pictures"
OUTCOME_TESTS = {
    "logmppi_gym/envs/navigation/env.py": [_EDGES, "test_navigation.py", "test_validation.py"],
    "logmppi_gym/envs/navigation/worlds.py": [_EDGES, "test_navigation.py"],
    "logmppi_gym/envs/navigation/lidar.py": [_EDGES, "test_unknown_worlds.py"],
    "logmppi_gym/envs/navigation/rolling.py": ["test_unknown_worlds.py", _EDGES],
    "logmppi_gym/envs/navigation/pedestrians.py": ["test_pedestrians.py", _EDGES],
    "logmppi_gym/envs/navigation/corridor.py": [_EDGES, "test_pedestrians.py"],
    "logmppi_gym/envs/navigation/gazebo_forest.py": ["test_unknown_worlds.py"],
    "logmppi_gym/envs/navigation/barn_worlds.py": ["test_barn.py"],
    "logmppi_gym/envs/navigation/barn.py": ["test_barn.py", "test_conformance.py"],
    "logmppi_gym/evaluation/barn_results.py": ["test_barn.py"],
    "logmppi_gym/envs/navigation/global_path.py": ["test_global_path.py", "test_path_critics.py"],
    "logmppi_gym/envs/navigation/path_critics.py": ["test_path_critics.py"],
    "logmppi_gym/envs/navigation/path_kernels.py": ["test_path_critics.py"],
    "logmppi_gym/envs/rl.py": [_ADAPTER, "test_rl.py"],
    "logmppi_gym/agents/base.py": [_ADAPTER, "test_agents.py"],
    "logmppi_gym/agents/sb3.py": [_ADAPTER, "test_rl.py"],
    "logmppi_gym/evaluation/episode.py": ["test_agents.py", "test_evaluation.py"],
    "logmppi_gym/evaluation/records.py": [_TABLES, "test_evaluation.py"],
    "logmppi_gym/evaluation/metrics.py": ["test_evaluation.py", "test_cartpole.py"],
    "logmppi_gym/evaluation/tasks.py": ["test_evaluation.py", "test_sweep.py"],
    "logmppi_gym/evaluation/runner.py": ["test_evaluation.py", "test_executors.py"],
    "logmppi_gym/evaluation/sweep.py": ["test_sweep.py"],
    "logmppi_gym/evaluation/report.py": [_TABLES, "test_report.py"],
    "logmppi_gym/evaluation/stops.py": [_TABLES, _STOPS_CLI],
}
TESTS.update(OUTCOME_TESTS)

# Within those modules, the tests of the function a mutant is in (or of the whole module, where
# one list serves every line), run first by themselves: a kernel's oracle then compiles that
# kernel alone, not every kernel that the module's earlier tests compile (their collection
# still takes a pytest start, ~5 s).
_ORACLES = "test_kernel_oracles.py"


def _oracles(*names: str) -> list[str]:
    return [f"{_ORACLES}::test_{name}" for name in names]


_PAIRS = _oracles("pairs_are_splitmix64_box_muller", "the_polynomials_at_their_worst_points")
_MIXINGS = _oracles(
    "both_mixings_give_splitmix64s_bits",
    "the_words_are_mixed_whole_where_the_host_multiplies_64_bit_lanes",
)
_BLOCK_UPDATE = _oracles(
    "block_update_by_the_formula",
    "block_update_counts_nan_and_inf_as_the_largest_finite_cost",
    "block_update_counts_minus_inf_as_the_lowest_finite_cost",
    "a_block_weight_at_the_floor_is_zero",
)
_NAV_LANES = _oracles(
    "navigation_lanes_by_eq11_and_eq12",
    "navigation_heading_is_carried_as_its_cosine_and_sine_to_1e_12",
    "navigation_points_off_the_map_are_free_and_on_it_are_read",
)
# Bounds checks: a write past a view's end, or a read past the mask's, gives the same numbers in
# numba's unchecked code.
_BOUNDS = _oracles("the_kernels_index_only_within_their_arrays[sampling-and-cartpole]")
_NAV_BOUNDS = _oracles("the_kernels_index_only_within_their_arrays[navigation]")
FIRST_TESTS = {
    "logmppi_gym/agents/fused/sample_kernels.py": {
        "mix64": _oracles("iteration_key_mixes_the_seed_with_the_mixed_iteration"),
        "iteration_key": _oracles("iteration_key_mixes_the_seed_with_the_mixed_iteration"),
        "_times_halves": _MIXINGS + _PAIRS,
        "_mixed_counters": _MIXINGS + _PAIRS,
        "_mixed_words": _MIXINGS + _PAIRS,
        "gaussian_pairs": _PAIRS,
        "_exp_inplace": _oracles(
            "the_exp_polynomial_is_libms_exp_to_its_documented_error",
            "the_exp_saturates_at_float32s_normal_range",
        ),
        "standard_rows": _oracles("standard_rows_are_the_documented_noise"),
        "scratch_buffers": _oracles("standard_rows_are_the_documented_noise"),
        "perturb_lanes": _oracles("perturb_lanes_by_the_formula") + _BOUNDS,
        "perturb_block": _oracles("perturb_block_by_the_formula") + _BOUNDS,
        "block_update": _BLOCK_UPDATE,
        "_weighted_rows": _BLOCK_UPDATE,
        "sample_controls": _oracles("sample_controls_are_the_documented_controls") + _BOUNDS,
    },
    "logmppi_gym/agents/kernels.py": {
        "sample_perturbations": _oracles("sample_perturbations_by_the_formula") + _BOUNDS,
        "standard_noise": _oracles("standard_noise_is_the_documented_noise") + _BOUNDS,
        "importance_weights_into": _oracles(
            "importance_weights_by_the_formula", "importance_weights_of_many_samples_to_the_bit"
        ),
        "weighted_sum": _oracles("weighted_sum_by_the_formula"),
        "combine_block_updates": _oracles(
            "combine_block_updates_by_the_formula",
            "combine_block_updates_of_many_blocks_to_the_bit",
        ),
    },
    # Every line of the navigation kernels is one of the lanes' steps: one list for the module.
    "logmppi_gym/envs/navigation/kernels.py": _NAV_LANES + _NAV_BOUNDS,
}


def _enclosing_function(source: str, line_number: int) -> str | None:
    """The name of the top-level function around 0-based ``line_number`` of ``source``."""
    import ast

    for node in ast.parse(source).body:
        if isinstance(node, ast.FunctionDef) and node.lineno <= line_number + 1 <= node.end_lineno:
            return node.name
    return None


# pytest exits 2 when a mutant breaks the import of a test module, and mutmut 2 counts every
# exit status but 1 as a surviving mutant: any failure is made status 1.
# A mutant may loop forever inside a kernel, which holds the GIL: pytest-timeout's signal is
# never handled and its timer thread never runs. coreutils' timeout ends the process after 8
# minutes (well over what a surviving mutant's whole list of tests takes), which counts as a
# kill; mutmut's own timeout, ten times the run without mutants, would take half an hour.
_PYTEST = 'timeout 480 python -m pytest -x -q -n 0 -p no:cacheprovider -m "not slow"'
_COMMAND = f"sh -c '{_PYTEST} {{tests}} || exit 1'"
# The first stage's tests are chosen by name, slow ones (the bounds checks) included.
_CHOSEN = "timeout 480 python -m pytest -x -q -n 0 -p no:cacheprovider"
_TWO_STAGES = f"sh -c '{_CHOSEN} {{first}} || exit 1; {_PYTEST} {{tests}} || exit 1'"

# Source lines that only build an error message (its text, or the raise that carries it); a
# line that is one name in quotes is an element of a tuple of names (kernels.PARAMS), not text.
_MESSAGE_STARTS = ("raise ", 'f"', '"', "f'", "'")
_NAME_ELEMENT = re.compile(r'"[A-Za-z_][A-Za-z0-9_]*",?')


_SMOOTHING = "logmppi_gym/agents/smoothing.py"
_SAMPLING = "logmppi_gym/agents/sampling.py"
_CONTROLLER = "logmppi_gym/agents/controller.py"
_BACKENDS = "logmppi_gym/agents/backends.py"
_COSTMAP = "logmppi_gym/envs/navigation/costmap.py"
_CARTPOLE = "logmppi_gym/models/cartpole.py"
_PROBLEM = "logmppi_gym/envs/navigation/problem.py"
_SAMPLE_KERNELS = "logmppi_gym/agents/fused/sample_kernels.py"
_KERNELS = "logmppi_gym/agents/kernels.py"
_NAV_KERNELS_MODULE = "logmppi_gym/envs/navigation/kernels.py"
_CARTPOLE_LANES = "logmppi_gym/envs/cartpole/kernels.py"
_LANE_MATH = "logmppi_gym/lane_math.py"
_NAV_ENV = "logmppi_gym/envs/navigation/env.py"
_UNCACHED = "cache=False: compiled in every process instead of loaded from disk, the same code"
_SIGN_DIVIDED = "/: the sign factor is +1 or -1, and dividing by it is multiplying by it"
_OTHER_MIXING = (
    "the other mixing: the same bits by design (tested: both mixings against "
    "SplitMix64 in Python integers); only the speed differs"
)
# Mutants that change no behaviour: (module, source line stripped, mutmut's indices of the
# mutations within the line, why). The line's text is the key, so an edit of the line drops its
# entries (and mutmut tests the new line's mutants).
_EQUIVALENT_LINES = [
    (_SMOOTHING, "t = np.arange(-half, half + 1, dtype=np.float64) / max(half, 1)", (4,),
        "max(half, 2): any positive scale of the offsets leaves the least-squares weights "
        "unchanged (row j of A gets a factor s^j, e_0 only row 0); the 1 only avoids 0 / 0"),
    (_SMOOTHING, "cols = rows + np.arange(-half, half + 1)[None, :]", (0,),
        "rows - offsets: the centre-point weights are symmetric, so the window may run either way"),
    (_SMOOTHING,
     "cols = np.where(cols > horizon - 1, 2 * (horizon - 1) - cols, cols)  # and about N - 1", (0,),
        ">= N - 1: reflecting N - 1 about N - 1 gives N - 1"),
    (_SMOOTHING,
     "cols = np.where(cols > horizon - 1, 2 * (horizon - 1) - cols, cols)  # and about N - 1", (2,),
        "> N - 2: the same as >= N - 1 on integers"),
    # NoiseStreams and CounterNoise: which draws a seed gives is not a promise, only that a
    # seed gives the same draws whatever the thread count, with the law asked for (tested).
    (_SAMPLING,
     "generator.manual_seed(int(child.generate_state(1, dtype=np.uint64)[0] >> 1))", (0,),
        "generate_state(2)[0] is generate_state(1)[0]: SeedSequence words come in order"),
    (_SAMPLING,
     "generator.manual_seed(int(child.generate_state(1, dtype=np.uint64)[0] >> 1))", (2,),
        "<< 1: another seed per stream, the same law (the shift only keeps the seed in 63 bits)"),
    (_SAMPLING,
     "generator.manual_seed(int(child.generate_state(1, dtype=np.uint64)[0] >> 1))", (3,),
        ">> 2: another seed per stream, the same law"),
    (_SAMPLING, "chunks = out.chunk(len(self.generators), dim=0)", (0,),
        "chunks along the horizon: other draws per seed, still independent of the thread count"),
    (_SAMPLING, "for generator, child in zip(self.generators, children, strict=True):", (0,),
        "strict=False: the children are spawned one per generator, the lengths always match"),
    (_SAMPLING, 'if self.device.type != "cpu" or out.numel() < 1 << 16:', (0,),
        "the serial path on the CPU too: the same generators fill the same chunks, only slower"),
    (_SAMPLING, 'if self.device.type != "cpu" or out.numel() < 1 << 16:', (1,),
        "every device takes the serial path: the same draws"),
    (_SAMPLING, 'if self.device.type != "cpu" or out.numel() < 1 << 16:', (2, 3, 4, 5),
        "the size from which chunks fill in threads: the same draws either way"),
    (_SAMPLING, "state = np.random.SeedSequence(seed).generate_state(1, dtype=np.uint64)[0]", (0,),
        "generate_state(2)[0] is generate_state(1)[0]: SeedSequence words come in order"),
    (_SAMPLING, 'if self.device.type != "cpu" or out.numel() < 1 << 16:', (6,),
        "threads for small CPU buffers too: the same generators fill the same chunks"),
    (_SAMPLING, "mu = np.asarray(mu_ln, dtype=np.float32).reshape(-1)", (1,),
        "reshape(-2): numpy takes any negative size as the rest of the array"),
    (_SAMPLING, "sl = np.asarray(std_ln, dtype=np.float32).reshape(-1)", (1,),
        "reshape(-2): numpy takes any negative size as the rest of the array"),
    (_SAMPLING, "ones = np.ones(out.shape[-1])", (0, 1, 2),
        "placeholders of a Gaussian draw: every channel gets unit scale whatever their length"),
    (_SAMPLING, "_pool: ThreadPoolExecutor | None = None", (0,),
        "an annotation, not evaluated (from __future__ import annotations)"),
    (_SAMPLING, "def __init__(self, device: torch.device, streams: int = 4) -> None:", (0,),
        "five streams: other draws per seed, the same law, still free of the thread count"),
    (_SAMPLING, "ArrayLike = float | Sequence[float] | np.ndarray", (2,),
        "a type alias used only in annotations, which are not evaluated"),
    (_SMOOTHING, "horizon = matrix.shape[0]", (0,),
        "shape[1]: the matrix is square (savgol_matrix's (N, N))"),
    (_CONTROLLER, "self.plan: Plan | None = None", (0,),
        "an annotation, not evaluated"),
    (_CONTROLLER, "self._fused_tail: tuple[np.ndarray, ...] | None = None", (0,),
        "an annotation, not evaluated"),
    (_CONTROLLER, "self._fused_tail = (first, band, self._low.numpy(), self._high.numpy())", (0,),
        "None: the torch steps make the same U (tests/test_smoothing.py holds the two together), "
        "more slowly"),
    # The fused path's numpy steps and the torch path's steps give the same numbers, and the
    # tests run both (fused_kernels=True and False).
    (_CONTROLLER, "if self._fused_tail is not None:", (0,),
        "U[0] and the shift the other path's way: the same float64 copy, the same sequence"),
    (_CONTROLLER, "self.plan: Plan | None = None", (1,),
        "reset(), at the end of __init__, sets the plan to None again"),
    (_BACKENDS, "if cfg.overflow_scale == 1.0:", (1,),
        "folding with overflow_scale 1 puts an out-of-range control on its bound: the clamp"),
    (_BACKENDS, "self.controls: torch.Tensor | None = None", (0,),
        "an annotation, not evaluated"),
    (_BACKENDS, "self.noise: torch.Tensor | None = None", (0,),
        "an annotation, not evaluated"),
    (_BACKENDS, "self.controls: torch.Tensor | None = None", (1,),
        "perturb() sets the controls with the noise, the first time it needs either"),
    (_BACKENDS, "self.block_sums: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None", (0,),
        "an annotation, not evaluated"),
    (_BACKENDS, "self.recipe: Perturbations | None = None  # the last one, to draw the plan's "
     "samples", (0,), "an annotation, not evaluated"),
    (_BACKENDS, "self.recipe: Perturbations | None = None  # the last one, to draw the plan's "
     "samples", (1,), "read only to draw again the samples of an iteration that set it"),
    (_BACKENDS, "self.controls = torch.empty(shape, **kw)", (0,),
        "torch.add(..., out=None) allocates the same sums: the buffer only saves page faults"),
    (_BACKENDS, "block_sums = self.block_sums", (0,),
        "None: the block buffers made again at every iteration, the same numbers"),
    (_BACKENDS, "self._no_rows = np.empty((0, config.num_samples), np.float32)", (0,),
        "1 row: the driver reads the rows of that buffer only below the rows ready, 0 with it"),
    (_BACKENDS, "self.r_diag = bool(np.allclose(R, np.diag(np.diag(R))))", (0,),
        "a diagonal R through the matrix products gives the same costs, more slowly"),
    (_CARTPOLE, "@cache", (0,),
        "without the cache each call builds the same closures again: slower, the same numbers"),
    (_PROBLEM,
     "occupancy_mask(data, 256 if self.cost.unknown_is_obstacle else NO_INFORMATION, length,",
     (0,),
        "257 matches no uint8 value either: unknown cells still count as obstacles"),
    (_PROBLEM, "b = torch.sin(th).mul_(r_cells * self.cost.footprint_sin_sign)", (0,),
        _SIGN_DIVIDED),
    (_PROBLEM, "self._mask_np: np.ndarray | None = None", (0,),
        "an annotation, not evaluated"),
    (_PROBLEM, "self._mask: torch.Tensor | None = None", (0,),
        "an annotation, not evaluated"),
    (_PROBLEM, "self._mask: torch.Tensor | None = None", (1,),
        "set_costmap, which any use of the mask needs first, sets it to None"),
    (_PROBLEM, "size, dtype = (h + 2) * length, numpy_dtype(self.dtype)", (1,),
        "a larger buffer: the padded map's cells are addressed row * length + col, the rest is "
        "never read"),
    (_PROBLEM, "self.goal = np.zeros(3)", (0, 1),
        "update() sets the goal from the first observation, before any rollout"),
    (_PROBLEM, "self.heading_target = 0.0", (0, 1),
        "update() sets the heading target from the first observation, before any rollout"),
    (_PROBLEM,
     "dth = torch.remainder(th - self.heading_target + math.pi, 2 * math.pi).sub_(math.pi)", (1,),
        "- pi inside the remainder: it differs from + pi by the modulus 2 pi"),
    (_PROBLEM, 'resolution = float(np.asarray(obs["costmap_resolution"]).reshape(-1)[0])', (1,),
        "reshape(1) of the (1,) resolution is the same array"),
    (_PROBLEM, 'resolution = float(np.asarray(obs["costmap_resolution"]).reshape(-1)[0])', (2,),
        "reshape(-2): numpy takes any negative size as the rest of the array"),
    (_PROBLEM,
     "self.set_costmap(Costmap(data.astype(np.uint8, copy=False), origin, resolution))", (0,),
        "copy=True: set_costmap reads the map once, a copy changes nothing"),
    (_COSTMAP, "lethal = int(np.count_nonzero(flat == LETHAL))", (0,),
        "only the queue's first size: a queue too small runs the wavefront again with twice the "
        "room, to the same costs"),
    (_COSTMAP, "index = np.where(d <= c, np.searchsorted(values, d), -1).astype(np.int64)", (2,),
        "-2: the wavefront takes any negative index as beyond the radius (nb < b)"),
    (_COSTMAP, "capacity = 8 * lethal + 1024", (0, 3),
        "a larger first size of the queue: the same costs"),
    (_COSTMAP, "@numba.njit(cache=True)", (0, 1),
        "not cached, or not compiled: the same wavefront, slower"),
    (_COSTMAP, "centers = np.asarray(centers, dtype=np.float64).reshape(-1, 2)", (1,),
        "reshape(-2, 2): numpy takes any negative size as the rest of the array"),
    (_COSTMAP, "radii = np.asarray(radii, dtype=np.float64).reshape(-1)", (1,),
        "reshape(-2): numpy takes any negative size as the rest of the array"),
    (_COSTMAP, "for (cx, cy), r in zip(centers, radii, strict=True):", (0,),
        "strict=False: the lengths are checked just before, with a message naming radii"),
    (_COSTMAP, "c1 = min(int(np.ceil((cx + reach - origin[0]) / resolution)) + 1, w)", (5,),
        "+ 2: a wider window only tests more cells against the circle, which leaves them out"),
    (_COSTMAP, "r1 = min(int(np.ceil((cy + reach - origin[1]) / resolution)) + 1, h)", (5,),
        "+ 2: a wider window only tests more cells against the circle, which leaves them out"),
    (_COSTMAP, "if c0 >= c1 or r0 >= r1:", (0, 1, 2),
        "c0 > c1, and, r0 > r1: an empty window marks nothing either way"),
    (_COSTMAP, "for cx, cy, hl, hw, yaw in np.asarray(boxes, dtype=np.float64).reshape(-1, 5):",
        (1,), "reshape(-2, 5): numpy takes any negative size as the rest of the array"),
    (_COSTMAP, "elif new > old:", (0,),
        ">=: writing a cost equal to the cell's own changes nothing"),
    (_COSTMAP, "elif k == 2:", (0, 1),
        "k != 2 or k == 3: a cell queues its upper neighbour before its right one; the two are "
        "of one wave (one source) and queued together, so their waves stay runs of that source "
        "in every later bin and no other source's claim on a cell changes (none in 3000 maps)"),
    (_COSTMAP, "if nb < b:", (0,),
        "<=: a neighbour is never in the cell's own bin (one step changes d^2 by 2|d| + 1)"),
    (_COSTMAP, "for k in range(4):", (0,),
        "range(5): the fifth turn takes the last branch and queues the cell above again, which "
        "is skipped as seen when read (a fuller queue only reruns with more room)"),
    (_SAMPLE_KERNELS, '_WHOLE_WORDS = target_has("avx512dq")', (0,), _OTHER_MIXING),
    (_SAMPLE_KERNELS, "if _WHOLE_WORDS:", (0,), _OTHER_MIXING),
    (_SAMPLE_KERNELS, "WEIGHT_FLOOR = -600.0", (1,),
        "-601: weights between exp(-601) and exp(-600) are 1e-261 of the best sample's 1, "
        "nothing in a float64 sum; the floor only has to keep the products above -708"),
    (_SAMPLE_KERNELS, '_jit = numba.njit(fastmath=True, error_model="numpy", cache=True)', (0,),
        "fastmath=False: the same formulas in strict IEEE order (no fused multiply-adds or "
        "reordering), equal to float32 rounding, only slower"),
    (_SAMPLE_KERNELS, '_jit = numba.njit(fastmath=True, error_model="numpy", cache=True)', (2,),
        _UNCACHED),
    (_SAMPLE_KERNELS,
     "+ t2 * (_f32(1 / 3) + t2 * (_f32(1 / 5) + t2 * (_f32(1 / 7) + t2 * _f32(1 / 9))))",
     (14, 15, 17, 19),
        "1/7 -> 1/8, the last term's sign, 1/9 -> 2/9 or 1/10: log u moves by at most 1.6e-7 "
        "and a normal by 2e-7 (three float32 ulps at the series' worst point), below float32 "
        "rounding's reach of a tolerance; the larger changes of this line are killed"),
    (_SAMPLE_KERNELS,
     "- a2 * (_f32(1 / 5040) - a2 * (_f32(1 / 362880) - a2 * _f32(1 / 39916800)))", (9, 14),
        "the sine's 1/9! or 1/11! with its denominator 1 larger: the series moves by at most "
        "4.4e-10 (7.6e-12 (pi/2)^9), a normal by 2.6e-9, far below float32's rounding"),
    (_SAMPLE_KERNELS,
     "- a2 * (_f32(1 / 40320) - a2 * (_f32(1 / 3628800) - a2 * _f32(1 / 479001600)))",
     (4, 9, 14),
        "the cosine's 1/8!, 1/10! or 1/12! with its denominator 1 larger: the series moves by "
        "at most 2.3e-8 (6.2e-10 (pi/2)^8), a normal by 1.4e-7 at the largest radius, under "
        "the 7.5e-7 by which the float32 series itself is off libm there"),
    (_SAMPLE_KERNELS, "+ f * (_f32(1 / 120) + f * (_f32(1 / 720) + f * _f32(1 / 5040)))",
     (9, 14),
        "the exp's 1/6! or 1/7! with its denominator 1 larger: a relative change of at most "
        "3.3e-9 (1.9e-6 (ln2 / 2)^6), a twentieth of a float32 ulp"),
    (_SAMPLE_KERNELS, "for q in range((rows + step - 1) // step):", (3,),
        "/: numba's range truncates a float bound, which for these positive operands is the "
        "floor division"),
    (_SAMPLE_KERNELS, "last = column + count", (1,),
        "None: the row views then run to the row's end instead of the block's; perturb_lanes "
        "writes the block's count of elements from the same first one either way"),
    (_SAMPLE_KERNELS, "@numba.njit(fastmath=False, cache=True)", (1,),
        _UNCACHED),
    (_SAMPLE_KERNELS, "if not c <= big:", (1,),
        "not c < big: a cost equal to the largest finite one is set to itself"),
    (_SAMPLE_KERNELS, "elif c < -big:", (0,),
        "<= -big: a cost equal to minus the largest finite one is set to itself"),
    (_SAMPLE_KERNELS,
     "@_jit  # the flags of the passes it repeats: fastmath contracts u + s z into one FMA", (0,),
        "sample_controls without the decorator runs in Python and calls the same compiled "
        "perturb_block (numba compiles a callee with its own flags); it only copies the values"),
    (_KERNELS, '@numba.njit(parallel=True, fastmath=True, error_model="numpy", cache=True)',
     (0, 1, 3, 4),
        "sample_perturbations and weighted_sum serial, strict, uncached or in Python: the same "
        "values (the draws do not depend on the threads, perturb_block keeps its own flags; the "
        "weighted sum's order moves it within float64 rounding)"),
    (_BACKENDS, "nominal = U.numpy().reshape(-1).copy()", (1,),
        "reshape(-2): numpy takes any negative size as the rest of the array"),
    (_BACKENDS,
     "combine_block_updates(out.shifts, out.norms, out.sums, cfg.lambda_, update.reshape(-1))",
     (1,), "reshape(-2): numpy takes any negative size as the rest of the array"),
    (_COSTMAP, "flat = obstacles.reshape(-1)", (1,),
        "reshape(-2): numpy and numba take any negative size as the rest of the array"),
    (_COSTMAP, "out_flat = out.reshape(-1)", (1,),
        "reshape(-2): numba takes any negative size as the rest of the array"),
    (_KERNELS, '@numba.njit(fastmath={"reassoc", "contract"}, cache=True)', (2, 3),
        "update_nominal uncached or in Python: the same band sums in float64, their order "
        "moved within rounding"),
    (_KERNELS, "if value > high[j]:", (0,),
        ">=: a value on the bound is set to the bound"),
    (_KERNELS, "elif value < low[j]:", (0,),
        "<=: a value on the bound is set to the bound"),
    (_KERNELS, "@numba.njit(fastmath=False, cache=True)", (1, 2),
        "the weights' and the blocks' combination uncached or in Python: the same strict IEEE "
        "operations in the same order on float64 scalars (libm's exp both ways), slower"),
    (_NAV_KERNELS_MODULE, '@numba.njit(fastmath=True, error_model="numpy", cache=True)', (0,),
        "fastmath=False on a navigation kernel: the same formulas in strict IEEE order, within "
        "float64 rounding of the fast ones (the oracles' tolerances are 1e-9 and 1e-12)"),
    (_NAV_KERNELS_MODULE, '@numba.njit(fastmath=True, error_model="numpy", cache=True)', (2,),
        _UNCACHED),
    (_NAV_KERNELS_MODULE, "@numba.njit(cache=True)", (0,),
        _UNCACHED),
    ("logmppi_gym/envs/navigation/footprint_window.py",
        '@numba.njit(fastmath=True, error_model="numpy", cache=True)', (0,),
        "column_bits in strict IEEE: integer shifts and ors, and one comparison with 0, the "
        "same words"),
    ("logmppi_gym/envs/navigation/footprint_window.py",
        '@numba.njit(fastmath=True, error_model="numpy", cache=True)', (2,), _UNCACHED),
    ("logmppi_gym/envs/navigation/footprint_window.py",
        "for i, j in zip(i_q, j_q, strict=True):", (0,),
        "strict=False: the code generator zips two lists of the four points"),
    ("logmppi_gym/envs/navigation/footprint_window.py",
        "with builder.if_then(fits, likely=True):", (0,),
        "likely=False: a branch weight for LLVM's code layout, the same results"),
    ("logmppi_gym/envs/navigation/footprint_window.py",
        "[width_i, ir.Constant(ir.IntType(1), 0)])  # fmt: skip", (1,),
        "cttz's zero-is-poison flag set: it differs only at a row length of 0, which no mask "
        "has (row_length gives >= 1) and which the power-of-two test turns away either way"),
    ("logmppi_gym/envs/navigation/footprint_window.py", "return ir.Constant(i64, -1)", (0, 1),
        "generated only for a target without AVX-512, where the kernels never call it "
        "(kernels._WINDOWS); this host has AVX-512 (the window test checks the -1 on one "
        "without)"),
    ("logmppi_gym/envs/navigation/footprint_window.py",
        "for r in range(size // width - 1, -1, -1):", (0,),
        "size / width: the mask is whole rows, so the same count (numba's range takes the "
        "float)"),
    ("logmppi_gym/envs/navigation/footprint_window.py",
        '@numba.njit(fastmath=True, error_model="numpy", cache=True)', (3,),
        "column_bits without the decorator runs in Python: the same words, slowly"),
    (_NAV_KERNELS_MODULE, "if _WINDOWS and bits.shape[0] > 0:  # no bits: one by one", (2,),
        "> 1: the mask bits are either none or (H + 2) L + 16 >= 28 words"),
    (_NAV_KERNELS_MODULE, "_WINDOWS = has_window_lookups()", (0,),
        "no footprint windows: every point looked up alone, the same costs by design (tested: "
        "a seeded forest episode either way); only the speed differs, which "
        "benchmarks/bench_footprint_window.py shows"),
    (_NAV_KERNELS_MODULE, "@numba.njit(cache=True)", (1,),
        "occupancy_mask in Python: the same loop over the cells, slower"),
    (_NAV_KERNELS_MODULE,
     '_lane = numba.njit(fastmath=True, error_model="numpy", cache=True, inline="always")', (0,),
        "fastmath=False on the lane functions: the same formulas in strict IEEE order"),
    (_NAV_KERNELS_MODULE,
     '_lane = numba.njit(fastmath=True, error_model="numpy", cache=True, inline="always")', (2,),
        _UNCACHED),
    (_NAV_KERNELS_MODULE,
     "return np.array([1.0, 0.5, 1 / 24, 1 / 720, 1 / 6, 1 / 120, 1 / 5040, 2 * math.pi,", (16,),
        "the sine's 1/7! with its denominator 1 larger: the rotation moves by at most 3.9e-15 "
        "per step (4e-8 (dt w)^7 below the Taylor limit of 0.1), inside the 1e-12 it promises"),
    (_CARTPOLE_LANES, '_jit = numba.njit(fastmath=True, error_model="numpy", cache=True)', (0,),
        "fastmath=False on the cartpole's lane functions: the model and Eq. 10 inlined into "
        "them in strict IEEE order, within float64 rounding of the fast ones"),
    (_CARTPOLE_LANES, '_jit = numba.njit(fastmath=True, error_model="numpy", cache=True)', (2,),
        _UNCACHED),
    (_CARTPOLE_LANES,
     '_inline = numba.njit(fastmath=True, error_model="numpy", cache=True, inline="always")',
     (0, 1, 2),
        "the model's and the cost's own flags: numba inlines them into the lane functions at "
        "its IR level, where the callers' flags apply, and they are never compiled alone (an "
        "unknown error model is not even looked at)"),
    (_LANE_MATH,
     '_inline = numba.njit(fastmath=True, error_model="numpy", cache=True, inline="always")',
     (0, 2),
        "the polynomials' own flags, used only where Python calls them: strict IEEE order is as "
        "accurate, uncached the same code (lane loops inline them with their own flags)"),
    (_LANE_MATH,
     "- r2 * (1 / 5040 - r2 * (1 / 362880 - r2 * (1 / 39916800 - r2 * (1 / 6227020800))))",
     (14, 19),
        "the float64 sine's 1/11! or 1/13! with its denominator 1 larger: it moves the series "
        "by at most 4.4e-17 (6.3e-16 (pi/4)^11), under half an ulp of the sine there"),
    (_LANE_MATH,
     "- r2 * (1 / 40320 - r2 * (1 / 3628800 - r2 * (1 / 479001600 - r2 / 87178291200)))",
     (9, 14, 17),
        "the float64 cosine's 1/10!, 1/12! or 1/14! with its denominator 1 larger: the series "
        "moves by at most 6.8e-15 (7.6e-14 (pi/4)^10), inside the 5e-14 its docstring promises"),
    (_LANE_MATH, "_C4, _C6, _C8, _C10 = (_F32(1 / math.factorial(k)) for k in (4, 6, 8, 10))",
     (5,),
        "the float32 cosine's 1/10! as 1/11!: the series moves by at most 2.2e-8 (2.5e-7 "
        "(pi/4)^10), inside the 1.5e-7 its docstring promises"),
    (_LANE_MATH,
     "c = _ONE32 - r2 * (_HALF32 - r2 * (_C4 - r2 * (_C6 - r2 * (_C8 - r2 * _C10))))", (8,),
        "+ r2 _C10: the float32 cosine's last term with the wrong sign moves the series by at "
        "most 4.9e-8 (2 (pi/4)^10 / 10!), inside the 1.5e-7 its docstring promises"),
    (_LANE_MATH, "return value * (1.0 - 2.0 * np.floor(q * 0.5))", (0,), _SIGN_DIVIDED),
    (_LANE_MATH,
     "return value * (1.0 - 2.0 * np.floor((q + 1.0) * 0.5 - 2.0 * np.floor((q + 1.0) * 0.25)))",
     (0,), _SIGN_DIVIDED),
    (_LANE_MATH, '_options = {"fastmath": True, "error_model": "numpy"}', (1,),
        "fastmath False: the overloads are inlined into their callers at numba's IR level, "
        "where the callers' flags apply (100,000 arguments in +-1e3, float32 and float64, give "
        "the same bits from a fastmath loop and a strict one either way); the options are still "
        "read, so an unknown one fails"),
    (_LANE_MATH, "return value * (_ONE32 - _TWO32 * np.floor(q * _HALF32))", (0,), _SIGN_DIVIDED),
    (_LANE_MATH,
     "return value * (_ONE32 - _TWO32 * np.floor(k * _HALF32 - _TWO32 * np.floor(k * _QUARTER32)))",
     (0,), _SIGN_DIVIDED),
    (_NAV_KERNELS_MODULE, "pose, params = context[0], context[1]", (1,),
        "context[2], the mask: start reads params only for the lanes' dtype, and the problem "
        "builds the mask in that dtype too"),
    (_NAV_KERNELS_MODULE, "limit = TAYLOR_LIMIT / dt", (0,),
        "* dt: every block's step then takes cos and sin, exact where the series it replaces is "
        "within 1e-12 of them; only slower"),
    (_NAV_KERNELS_MODULE, "large_turns += one if abs(w_row[b]) >= limit else zero", (1,),
        "-=: the count goes down instead of up, and is zero exactly when no turn is large"),
    (_NAV_KERNELS_MODULE, "large_turns += one if abs(w_row[b]) >= limit else zero", (2,),
        "> limit: a turn of exactly TAYLOR_LIMIT takes the series, there within 2.5e-13 (0.1^8 / "
        "8!) of cos and sin"),
    (_KERNELS, "if not c <= big:  # NaN or +inf", (1,),
        "not c < big: a cost equal to the largest finite one is set to itself"),
    (_KERNELS, "elif c < -big:", (0,),
        "<= -big: a cost equal to minus the largest finite one is set to itself"),
    (_KERNELS, "num_blocks = (num_samples + block - 1) // block", (1,),
        "+ 1: one more block where M mod block is 0 or block - 1, which has no samples to draw"),
    (_KERNELS,
     "std_ln=np.asarray(std_ln, np.float32), low=-big, high=big, fold_low=-big, fold_high=big,",
     (0, 1),
        "standard_noise's low or fold_low +big: only the controls it throws away change; the "
        "perturbations it returns are the draws"),
    (_KERNELS,
     "clip=False, noise_free=False, control_constant=0.0, lambda_=1.0, block=int(block),", (0,),
        "clip=True in standard_noise: with U = 0 and unbounded controls, e = (0 + z) - 0 = z "
        "to the bit"),
    (_KERNELS,
     "clip=False, noise_free=False, control_constant=0.0, lambda_=1.0, block=int(block),",
     (2, 3),
        "standard_noise's control_constant or lambda_: sample_perturbations reads neither"),
    ("logmppi_gym/models/unicycle.py", "return (a + math.pi) % (2.0 * math.pi) - math.pi", (0,),
        "a - pi: a full turn from a + pi, the same wrapped angle (to an ulp of the sum)"),
    (_NAV_ENV,
     "metadata: ClassVar[dict[str, Any]] = "
     '{"render_modes": ["human", "rgb_array"], "render_fps": 50}',
     (4,), "render_fps 51: __init__ sets it from the step, round(1 / dt)"),
    (_NAV_ENV, "self.world: World | None = None", (0, 1),
        "the annotation is never evaluated (postponed annotations), and reset makes the world "
        "before anything reads it"),
    (_NAV_ENV,
     "collision = self.world.collides(self.pose[:2], self.robot.footprint_radius) or (", (0,),
        "pose[:3]: the footprint tests read the position's first two numbers only"),
    (_NAV_ENV,
     "and footprint_hits_circles(self.pose[:2], self.robot.footprint_radius, *moving)", (0,),
        "pose[:3]: the footprint tests read the position's first two numbers only"),
    (_NAV_ENV, "a = np.asarray(action, dtype=np.float64).reshape(-1)", (1,),
        "reshape(-2): numpy takes any negative size as the one to infer"),
    ("logmppi_gym/evaluation/records.py", 'return f.read(1) == b"\\n"', (0,),
        "read(2) one byte before the end: there is one byte left to read"),
    (_NAV_ENV,
     "or abs(wrap_angle(self.pose[2] - self._goal()[2])) <= m.heading_tolerance", (3,),
        "< tolerance: wrap_angle's result is -pi plus a multiple of pi's ulp (4.4e-16), which "
        "0.15 is not, so no heading error equals the tolerance (searched: 400 headings around "
        "it); the tests take it 1e-9 either side"),
    ("logmppi_gym/agents/base.py",
     "if episode_start is not None and bool(np.asarray(episode_start).reshape(-1)[0]):",
     (1, 2),
        "reshape(1) or reshape(-2) of a single observation's one flag: the same array (numpy "
        "takes any negative size as the one to infer)"),
    (_NAV_ENV, "self.plan: Any = None", (0,),
        "reset sets the plan to None before any frame is drawn"),
    (_SAMPLE_KERNELS, "big = _f32(mant > _f32(1.4142135))", (0,),
        ">=: only a mantissa equal to fl32(1.4142135) takes the other half of the range "
        "reduction, whose log agrees to float32 rounding"),
]  # fmt: skip
_EQUIVALENT_LINES += [
    (
        "logmppi_gym/envs/navigation/barn.py",
        "self.motion_step: int | None = None",
        (0,),
        "an annotation, not evaluated (from __future__ import annotations)",
    ),
    (
        "logmppi_gym/envs/navigation/barn_worlds.py",
        "return np.array(rows, dtype=np.float64).reshape(-1, 3)",
        (1,),
        "reshape(-2, 3): numpy infers any negative size",
    ),
    (
        "logmppi_gym/envs/navigation/barn_worlds.py",
        "cylinders = np.asarray(cylinders, dtype=np.float64).reshape(-1, 3)",
        (1,),
        "reshape(-2, 3): numpy infers any negative size",
    ),
    (
        "logmppi_gym/envs/navigation/barn_worlds.py",
        "if np.any(np.abs(cylinders[:, 2] - CYLINDER_RADIUS) > 1e-9):",
        (2,),
        ">= 1e-9: no radius read as a float lies exactly 1e-9 m from 0.075 m",
    ),
    (
        "logmppi_gym/envs/navigation/barn_worlds.py",
        "off = (np.abs(col - c) > 1e-6 / GRID_SPACING) | (np.abs(row - r) > 1e-6 / GRID_SPACING)",
        (1, 6),
        ">= for >: no centre read as a float lies exactly 1 um off a grid point",
    ),
]
EQUIVALENT = {(module, line, index): why for module, line, indices, why in _EQUIVALENT_LINES
              for index in indices}  # fmt: skip


def _left_out(filename: str, line: str, index: int) -> str | None:
    """``"message"`` or ``"equivalent"`` for a mutant the score leaves out, else ``None``."""
    line = line.strip()
    if line.startswith(_MESSAGE_STARTS) and not _NAME_ELEMENT.fullmatch(line):
        return "message"
    if (filename.replace("\\", "/"), line, index) in EQUIVALENT:
        return "equivalent"
    return None


def init() -> None:
    """mutmut 2.5.1 looks up which mutants to run by their line's text alone, so a mutant of
    the second of two identical lines takes the first one's status and is never run again
    (two ``self.key = iteration_key(...)`` lines in ``sampling.py``); look each up by its line
    number too, as mutmut's worker does."""
    import mutmut.cache

    def statuses(filename: str, mutations: list, hash_of_tests: str) -> dict:
        return {m: mutmut.cache.cached_mutation_status(filename, m, hash_of_tests)
                for m in mutations}  # fmt: skip

    mutmut.cache.get_cached_mutation_statuses = statuses


def pre_mutation(context) -> None:  # context: mutmut's Context
    """Pick the module's tests (the mutated function's own first, in a pytest run of their own,
    where ``FIRST_TESTS`` names them); skip mutants of message text and equivalent ones."""
    tests = TESTS.get(context.filename.replace("\\", "/"))
    if tests is None:
        raise ValueError(
            f"mutmut_config.TESTS has no tests for {context.filename!r}; add the module there "
            "or leave it out of [tool.mutmut] paths_to_mutate"
        )
    mutation = context.mutation_id
    if _left_out(context.filename, mutation.line, mutation.index):
        context.skip = True
        return
    filename = context.filename.replace("\\", "/")
    first = FIRST_TESTS.get(filename, {})
    if isinstance(first, dict):  # by function; else one list for every line of the module
        first = first.get(_enclosing_function(context.source, mutation.line_number), [])
    listed = " ".join(f"tests/{t}" for t in tests)
    if first:
        context.config.test_command = _TWO_STAGES.format(
            first=" ".join(f"tests/{t}" for t in first), tests=listed
        )
    else:
        context.config.test_command = _COMMAND.format(tests=listed)


# mutmut's statuses as the score counts them: a timeout or a slow failure is a caught mutant.
_TESTED = {"ok_killed": "killed", "bad_timeout": "killed", "ok_suspicious": "killed",
           "bad_survived": "survived"}  # fmt: skip


def _report(cache: str = ".mutmut-cache") -> None:
    """Print the score per module and the surviving mutants (mutmut's cache, read-only)."""
    import collections
    import difflib
    import sqlite3
    from pathlib import Path

    from mutmut import Context, RelativeMutationID, mutate

    db = sqlite3.connect(f"file:{cache}?mode=ro", uri=True)
    rows = db.execute(
        'select s.filename, l.line, l.line_number, m."index", m.status from Mutant m '
        "join Line l on m.line = l.id join SourceFile s on l.sourcefile = s.id"
    ).fetchall()
    counts: dict[str, collections.Counter] = collections.defaultdict(collections.Counter)
    survivors = []
    for filename, line, number, index, status in sorted(rows):
        mutation = RelativeMutationID(line, index, number)
        kind = _left_out(filename, line, index) or _TESTED.get(status, "untested")
        counts[filename][kind] += 1
        if kind == "survived":
            survivors.append((filename, mutation))
    print("| module | mutants | message text | equivalent | killed | survived | untested | score |")
    print("|---|---|---|---|---|---|---|---|")
    for filename, c in sorted(counts.items()):
        tested = c["killed"] + c["survived"]
        score = f"{100 * c['killed'] / tested:.0f} %" if tested else "-"
        print(f"| `{filename}` | {sum(c.values())} | {c['message']} | {c['equivalent']} | "
              f"{c['killed']} | {c['survived']} | {c['untested']} | {score} |")  # fmt: skip
    for filename, mutation in survivors:
        source = Path(filename).read_text()
        mutated, _ = mutate(Context(source=source, mutation_id=mutation, filename=filename))
        diff = difflib.unified_diff(source.splitlines(), mutated.splitlines(), lineterm="", n=0)
        print(f"\nsurvived: {filename}:{mutation.line_number + 1} (index {mutation.index})")
        print("\n".join(list(diff)[3:]))


if __name__ == "__main__":
    _report(*sys.argv[1:])
