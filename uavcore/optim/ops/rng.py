"""The run's random generator inside compiled kernels.

Passing a :class:`numpy.random.Generator` to a Numba function costs ~10 µs per call (the
unboxing goes through the bit generator's ``ctypes`` interface in Python each time), as much
as a whole generation of the cost kernel at population 100. :func:`generator_handle` reads
that interface once per run into a small ``uint64`` array; :func:`generator_from_handle`
turns it back into a Numba ``Generator`` value inside compiled code. Draws then come from -
and advance - the run's own bit generator, exactly as ``rng.random()`` /
``rng.standard_normal()`` would in Python.
"""

from __future__ import annotations

import ctypes

import numba as nb
import numpy as np
from llvmlite import ir
from numba.core import cgutils
from numba.extending import intrinsic

__all__ = ["generator_from_handle", "generator_handle", "handle_random"]


_GENERATOR_T = nb.types.NumPyRandomGeneratorType("generator")


_BITGEN_T = nb.types.NumPyRandomBitGeneratorType("bit_generator")


def generator_handle(rng: np.random.Generator) -> np.ndarray:
    """A cheap-to-pass handle on ``rng``'s bit generator for the ``*_h`` kernels.

    The handle holds raw addresses (state, ``next_uint64/uint32/double``): it is valid only
    while ``rng`` is alive and must not be stored beyond the run that owns ``rng``.

    Args:
        rng: the run's generator.

    Returns:
        ``uint64[6]``: state address, state pointer, the three ``next_*`` function pointers
        and the bit generator pointer (the fields Numba's own unboxing reads).

    Raises:
        TypeError: ``rng`` is not a :class:`numpy.random.Generator`.
    """
    if not isinstance(rng, np.random.Generator):
        msg = f"generator_handle needs a numpy.random.Generator, got {type(rng).__name__}"
        raise TypeError(msg)
    ct = rng.bit_generator.ctypes

    def addr(fn: object) -> int:
        return int(ctypes.cast(fn, ctypes.c_void_p).value or 0)

    return np.array([ct.state_address, ct.state.value, addr(ct.next_uint64), addr(ct.next_uint32),
                     addr(ct.next_double), ct.bit_generator.value], dtype=np.uint64)


@intrinsic
def generator_from_handle(typingctx, handle):
    """Numba ``Generator`` value from a :func:`generator_handle` array (no Python object)."""
    if not (isinstance(handle, nb.types.Array) and handle.dtype == nb.types.uint64 and handle.ndim == 1):
        return None
    sig = _GENERATOR_T(handle)

    def codegen(context, builder, sig, args):
        arr = context.make_array(sig.args[0])(context, builder, args[0])
        uintp = context.get_value_type(nb.types.uintp)

        def load(i):
            v = builder.load(builder.gep(arr.data, [ir.Constant(ir.IntType(64), i)]))
            return v if v.type == uintp else builder.trunc(v, uintp)

        bg = cgutils.create_struct_proxy(_BITGEN_T)(context, builder)
        bg.parent = cgutils.get_null_value(bg.parent.type)
        bg.state_address = load(0)
        bg.state = load(1)
        bg.fnptr_next_uint64 = load(2)
        bg.fnptr_next_uint32 = load(3)
        bg.fnptr_next_double = load(4)
        bg.bit_generator = load(5)
        gen = cgutils.create_struct_proxy(_GENERATOR_T)(context, builder)
        gen.bit_generator = bg._getvalue()
        gen.meminfo = cgutils.get_null_value(gen.meminfo.type)  # borrowed: no reference held
        gen.parent = cgutils.get_null_value(gen.parent.type)
        return gen._getvalue()

    return sig, codegen


@nb.njit(cache=True)
def handle_random(h, n):
    """``n`` uniforms drawn through a handle (equal to ``rng.random(n)``; for tests)."""
    rng = generator_from_handle(h)
    return rng.random(n)
