"""numba intrinsics for threads that share ``int64`` control words: full fences, compare-exchange,
atomic add, the spin-wait hint, ``sched_yield`` and the Linux futex, all usable without the GIL.

The kernel team (:mod:`logmppi_gym.agents.fused.team`) coordinates the caller and its helper
thread with them. Each side orders its accesses to shared words and buffers with full fences
(``fence seq_cst``, which is also a compiler barrier, so a read after one is made anew). A futex
waits on and wakes the low 32 bits of a word (x86-64 is little-endian), which is all it
compares. Linux on x86-64 only (:func:`available`).
"""

from __future__ import annotations

import sys

import numba
from llvmlite import ir
from numba.core import cgutils, types
from numba.extending import intrinsic

from logmppi_gym.numba_cache import follow_sources

_SYS_SCHED_YIELD = 24  # x86-64
_SYS_FUTEX = 202
FUTEX_WAIT = 128  # FUTEX_WAIT | FUTEX_PRIVATE_FLAG
FUTEX_WAKE = 129  # FUTEX_WAKE | FUTEX_PRIVATE_FLAG


def available() -> bool:
    """Whether these intrinsics work here: x86-64 Linux (the futex's syscall number, the
    ``pause`` instruction)."""
    import platform

    return sys.platform.startswith("linux") and platform.machine() in ("x86_64", "AMD64")


@intrinsic
def futex(typingctx, address, op, value):
    """``syscall(SYS_futex, address, op, value, NULL, NULL, 0)`` on the 32-bit word at
    ``address``; returns its result."""
    sig = types.int64(types.intp, types.int64, types.int64)

    def codegen(context, builder, signature, args):
        i64 = ir.IntType(64)
        fnty = ir.FunctionType(i64, [i64], var_arg=True)
        fn = cgutils.get_or_insert_function(builder.module, fnty, "syscall")
        zero = ir.Constant(i64, 0)
        address_, op_, value_ = args
        builder.fence("seq_cst")
        result = builder.call(fn, [ir.Constant(i64, _SYS_FUTEX), address_, op_, value_, zero,
                                   zero, zero])  # fmt: skip
        builder.fence("seq_cst")
        return result

    return sig, codegen


@intrinsic
def yield_cpu(typingctx):
    """``sched_yield()``: let another thread that waits for this core run first."""
    sig = types.none()

    def codegen(context, builder, signature, args):
        i64 = ir.IntType(64)
        fnty = ir.FunctionType(i64, [i64], var_arg=True)
        fn = cgutils.get_or_insert_function(builder.module, fnty, "syscall")
        builder.call(fn, [ir.Constant(i64, _SYS_SCHED_YIELD)])
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def fence(typingctx):
    """A full memory fence, which is also a compiler barrier: reads after it are made anew."""
    sig = types.none()

    def codegen(context, builder, signature, args):
        builder.fence("seq_cst")
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def compare_exchange(typingctx, address, expected, desired):
    """Atomically: if the int64 at ``address`` is ``expected``, make it ``desired``; returns
    whether it did."""
    sig = types.boolean(types.intp, types.int64, types.int64)

    def codegen(context, builder, signature, args):
        address_, expected_, desired_ = args
        pointer = builder.inttoptr(address_, ir.IntType(64).as_pointer())
        pair = builder.cmpxchg(pointer, expected_, desired_, "seq_cst", "seq_cst")
        return builder.extract_value(pair, 1)

    return sig, codegen


@intrinsic
def fetch_add(typingctx, address, value):
    """Atomically add ``value`` to the int64 at ``address``; returns the value before."""
    sig = types.int64(types.intp, types.int64)

    def codegen(context, builder, signature, args):
        address_, value_ = args
        pointer = builder.inttoptr(address_, ir.IntType(64).as_pointer())
        return builder.atomic_rmw("add", pointer, value_, "seq_cst")

    return sig, codegen


@intrinsic
def pause(typingctx):
    """The spin-wait hint (x86 ``pause``), a compiler barrier too."""
    sig = types.none()

    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(ir.VoidType(), [])
        builder.call(
            cgutils.get_or_insert_function(builder.module, fnty, "llvm.x86.sse2.pause"), []
        )
        builder.fence("seq_cst")
        return context.get_dummy_value()

    return sig, codegen


@numba.njit(cache=True, nogil=True)
def word_address(words, index):
    """The address of ``words[index]`` (an int64 array)."""
    return words.ctypes.data + 8 * index


follow_sources(__name__)
