"""The footprint lookups of 16 lanes at once, from a 16 x 16 window of the occupancy mask held
in one AVX-512 register.

The navigation rollout (:mod:`~logmppi_gym.envs.navigation.kernels`) checks four footprint
points per sample and step against the occupancy mask. Looked up one by one, those are four
scalar loads a lane, the largest part of the rollout's time (the vector gathers of the AMD
EPYC host were slower than those loads).
But the samples of an iteration stay close together: in ForestNav-v0's episodes every group of
16 lanes had all of its 64 points within 16 x 16 cells of each other (at the paper's settings,
both schemes). So a group's points are looked up in a window whose corner is their lowest
column and row: the window's 16 columns, as 16-bit words of the mask's bits down each column
(:func:`column_bits`), fill one vector register, and each point takes its column's word by a
register permute and its bit by a shift. A group whose points spread wider is left to the
scalar lookups. The bits are the mask's, so the result is the same either way.

The mask's rows are a power of two cells long (:func:`row_length`), so that a cell's row and
column are the high and low bits of its flat index: two integer operations a point, where a
division in float32 took four, and the lowest row of a group is that of its lowest index.

With no AVX-512 on the target (the permute is an AVX-512 instruction), :func:`add_window_hits`
always answers "not in one window", and the scalar lookups do all the work.
"""

from __future__ import annotations

import numba
import numpy as np
from llvmlite import ir
from numba.core import cgutils, types
from numba.extending import intrinsic

from logmppi_gym.checks import is_int
from logmppi_gym.numba_cache import follow_sources
from logmppi_gym.numba_target import target_has

WINDOW = 16  # lanes per group, and the window's side [cells]
_BITS = np.uint32((1 << WINDOW) - 1)


@numba.njit(fastmath=True, error_model="numpy", cache=True)
def column_bits(mask: np.ndarray, width: int, out: np.ndarray) -> None:
    """``out[r * width + c]`` = bit ``k`` set where ``mask[(r + k) * width + c] > 0``, for
    ``k < 16`` (rows past the last are 0), from the flat row-major ``mask`` ``(H * width,)``
    into ``out`` ``(H * width + 16,)`` uint32 (the last 16 are 0: a window at the last cell
    reads them)."""
    size = mask.shape[0]
    for i in range(size, out.shape[0]):
        out[i] = 0
    if size == 0:
        return
    one, zero = np.uint32(1), mask[0] - mask[0]  # zero in the mask's type
    # From the bottom up: a column's word is the word below it shifted by one, with this row's
    # bit below. The words of a row in a buffer of their own, so that the loops vectorise (on
    # slices of ``out`` itself LLVM could not rule out an overlap, and did not; 10x slower).
    words = np.zeros(width, np.uint32)
    for r in range(size // width - 1, -1, -1):
        row = mask[r * width : (r + 1) * width]
        for c in range(row.shape[0]):
            words[c] = ((words[c] << one) | np.uint32(one if row[c] > zero else 0)) & _BITS
        at = out[r * width : (r + 1) * width]
        for c in range(at.shape[0]):
            at[c] = words[c]


def row_length(columns: int) -> int:
    """The row length [cells] of a mask of ``columns`` columns for the windows: the power of two
    at or above ``columns``."""
    if not (is_int(columns) and columns >= 1):
        raise ValueError(f"columns must be an integer >= 1, got {columns!r}")
    return 1 << (int(columns) - 1).bit_length()


def has_window_lookups() -> bool:
    """Whether the kernels compile for a target with AVX-512 here, so that
    :func:`add_window_hits` looks points up (else it always answers -1)."""
    return target_has("avx512f")


@intrinsic
def add_window_hits(typingctx, bits_addr, width, cells_addr, stride, crashes, first):
    """Count the occupancy of 16 lanes' 4 points each, looked up in one 16 x 16 window.

    Args:
        bits_addr: the address (``array.ctypes.data``) of the mask's :func:`column_bits`.
        width: the mask's row length [cells], a power of two (:func:`row_length`).
        cells_addr: the address of the points' cells, int32 flat indices ``row * width +
            column``: point ``q`` of the 16 lanes at ``cells_addr + q * stride``, ``q < 4``, 16
            in a row.
        stride: bytes from one point's 16 lanes to the next point's.
        crashes: the lanes' crash counts (float32 or float64); ``crashes[first + b]`` gets 1
            more where any of lane ``b``'s points is occupied.
        first: the first lane.

    Returns:
        0, or -1 when the points do not fit in one window, ``width`` is not a power of two or
        the target has no AVX-512 (``crashes`` is then unchanged: look them up one by one).
    """
    if not (isinstance(crashes, types.Array) and crashes.dtype in (types.float32, types.float64)):
        return None
    sig = types.int64(types.intp, types.int64, types.intp, types.int64, crashes, types.intp)

    def codegen(context, builder, signature, args):
        i32, i64 = ir.IntType(32), ir.IntType(64)
        if not target_has("avx512f", context):
            return ir.Constant(i64, -1)
        vec = ir.VectorType(i32, WINDOW)
        flags = ir.VectorType(ir.IntType(1), WINDOW)
        module = builder.module

        def declare(name, result, *params):
            return cgutils.get_or_insert_function(module, ir.FunctionType(result, params), name)

        permute = declare("llvm.x86.avx512.permvar.si.512", vec, vec, vec)
        lowest = declare("llvm.vector.reduce.smin.v16i32", i32, vec)
        smin = declare("llvm.smin.v16i32", vec, vec, vec)
        umax = declare("llvm.umax.v16i32", vec, vec, vec)
        any_of = declare("llvm.vector.reduce.or.v16i1", ir.IntType(1), flags)
        bits, width_, cells, stride_, crashes_, first_ = args

        def points(base):
            return [
                builder.load(
                    builder.inttoptr(
                        builder.add(base, builder.mul(stride_, ir.Constant(i64, q))),
                        vec.as_pointer(),
                    ),
                    align=4,
                )
                for q in range(4)
            ]

        def fold(fn, values):
            acc = values[0]
            for value in values[1:]:
                acc = builder.call(fn, [acc, value])
            return acc

        def splat(value):
            one = builder.insert_element(ir.Constant(vec, ir.Undefined), value,
                                         ir.Constant(i32, 0))  # fmt: skip
            return builder.shuffle_vector(one, ir.Constant(vec, ir.Undefined),
                                          ir.Constant(vec, [0] * WINDOW))  # fmt: skip

        # Row and column: the flat index's high and low bits. The lowest row is the lowest
        # index's.
        width_i = builder.trunc(width_, i32)
        zero = ir.Constant(i32, 0)
        low_bits = builder.sub(width_i, ir.Constant(i32, 1))  # the column's bits
        power_of_two = builder.and_(
            builder.icmp_unsigned("==", builder.and_(width_i, low_bits), zero),
            builder.icmp_unsigned("!=", width_i, zero),
        )
        shift = builder.call(declare("llvm.cttz.i32", i32, i32, ir.IntType(1)),
                             [width_i, ir.Constant(ir.IntType(1), 0)])  # fmt: skip
        index_q = points(cells)
        row_q = [builder.lshr(index, splat(shift)) for index in index_q]
        col_q = [builder.and_(index, splat(low_bits)) for index in index_q]
        col0 = builder.call(lowest, [fold(smin, col_q)])
        row0 = builder.lshr(builder.call(lowest, [fold(smin, index_q)]), shift)
        # Offsets in the window; unsigned, so that one compare bounds them on both sides.
        j_q = [builder.sub(c, splat(col0)) for c in col_q]
        i_q = [builder.sub(r, splat(row0)) for r in row_q]
        side = ir.Constant(vec, [WINDOW - 1] * WINDOW)
        outside = builder.or_(builder.icmp_unsigned(">", fold(umax, j_q), side),
                              builder.icmp_unsigned(">", fold(umax, i_q), side))  # fmt: skip
        result = cgutils.alloca_once_value(builder, ir.Constant(i64, -1))
        fits = builder.and_(builder.not_(builder.call(any_of, [outside])), power_of_two)
        with builder.if_then(fits, likely=True):
            corner = builder.add(builder.mul(row0, width_i), col0)
            address = builder.add(bits, builder.mul(builder.sext(corner, i64), ir.Constant(i64, 4)))
            window = builder.load(builder.inttoptr(address, vec.as_pointer()), align=4)
            hit = None
            for i, j in zip(i_q, j_q, strict=True):
                word = builder.call(permute, [window, j])  # column j's word, in each lane
                bit = builder.lshr(word, i)
                hit = bit if hit is None else builder.or_(hit, bit)
            hit = builder.and_(hit, ir.Constant(vec, [1] * WINDOW))
            lanes = ir.VectorType(context.get_value_type(crashes.dtype), WINDOW)
            array = context.make_array(crashes)(context, builder, value=crashes_)
            at = builder.bitcast(builder.gep(array.data, [first_]), lanes.as_pointer())
            total = builder.fadd(builder.load(at, align=4), builder.uitofp(hit, lanes))
            builder.store(total, at, align=4)
            builder.store(ir.Constant(i64, 0), result)
        return builder.load(result)

    return sig, codegen


follow_sources(__name__)
