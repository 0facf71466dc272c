"""Vector building blocks of the compiled loop (:mod:`.kernel`): a small dense matrix-vector
product and a gather of scattered lanes emitted as LLVM vector code, and tanh and exp written
without calls so that LLVM vectorises them across lanes.

Why not plain numba loops: numba cannot tell LLVM that two arrays do not overlap, so a loop
that stores into one array and loads from another stays scalar (every store might change the
next load). :func:`matvec` loads every operand before it stores anything, so it needs no such
proof; it keeps the partial sums in vector registers. The C library's tanh and exp are calls
LLVM cannot vectorise (about 15 ns each here, 9 per control period); :func:`tanh` and
:func:`exp` are branch-free, so the lanes of a fixed-size loop go through them side by side.

Accuracy (tests/science/control/test_simd.py): exp and tanh within 2 ulp of numpy's over
their ranges, tanh exactly 0 at 0, +-1 beyond 22, and NaN passed through.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from llvmlite import ir
from numba.core import types
from numba.core.extending import intrinsic

from ddfs.science.errors import InvalidInput

__all__ = ["matvec", "gather", "exp", "exp_neg", "tanh", "tanh_without_exp", "tanh_needs_exp", "pow2", "EXP_NEG_ZERO"]

#: Widest vector chunk of :func:`matvec` (doubles); outputs are split into chunks of 8 and 4.
_CHUNKS = (8, 4)
_I64 = ir.IntType(64)
_I32 = ir.IntType(32)


def _literal(t) -> int | None:
    return t.literal_value if isinstance(t, types.IntegerLiteral) else None


@intrinsic
def matvec(typingctx, out, out0, M, v, v0, n_out, n_in, chains):
    """``out[out0 + i] = sum_j M[j, i] v[v0 + j]`` for i < n_out, j < n_in (all int arguments literal).

    ``M`` is C-contiguous with shape (n_in, n_out): each of its rows is the column of the
    matrix that multiplies ``v[v0 + j]``, so a row is one vector load. n_out must be a
    multiple of 4. The sum runs over j in order, split round-robin over ``chains``
    accumulators that are added at the end ((c0 + c1) + c2 ...): more chains shorten the
    dependency chain when all of ``v`` arrives at once; one chain lets the last inputs
    arrive last. Every load precedes every store, so ``out`` may be ``v`` (in place).
    """
    sizes = [_literal(t) for t in (out0, v0, n_out, n_in, chains)]
    if None in sizes or not isinstance(M, types.Array) or M.ndim != 2 or M.layout != "C":
        return None
    o0, i0, no, ni, nc = sizes
    if no % 4 or ni < 1 or not 1 <= nc <= ni:
        return None
    sig = types.void(out, out0, M, v, v0, n_out, n_in, chains)

    def codegen(context, builder, signature, args):
        a_out, _, a_M, a_v = (context.make_array(signature.args[i])(context, builder, args[i]) if i != 1 else None
                              for i in range(4))
        widths, start = [], 0
        while start < no:
            w = next(c for c in _CHUNKS if no - start >= c)
            widths.append((start, w))
            start += w

        xs = [builder.load(builder.gep(a_v.data, [ir.Constant(_I64, i0 + j)])) for j in range(ni)]
        acc = {}
        for j in range(ni):
            for start, w in widths:
                vt = ir.VectorType(ir.DoubleType(), w)
                b = builder.insert_element(ir.Constant(vt, ir.Undefined), xs[j], ir.Constant(_I32, 0))
                b = builder.shuffle_vector(b, ir.Constant(vt, ir.Undefined), ir.Constant(ir.VectorType(_I32, w), [0] * w))
                col = builder.load(_vptr(builder, a_M.data, j * no + start, w), align=8)
                key = (start, j % nc)
                if key not in acc:
                    acc[key] = builder.fmul(col, b)
                else:
                    fma = builder.module.declare_intrinsic(f"llvm.fma.v{w}f64", (), ir.FunctionType(vt, [vt, vt, vt]))
                    acc[key] = builder.call(fma, [col, b, acc[key]])
        for start, w in widths:
            total = acc[(start, 0)]
            for c in range(1, nc):
                total = builder.fadd(total, acc[(start, c)])
            builder.store(total, _vptr(builder, a_out.data, o0 + start, w), align=8)
        return context.get_dummy_value()

    return sig, codegen


def gather(indices: tuple[int, ...], scale: int | None = None):
    """An intrinsic ``g(out, out0, v)`` (out0 literal): ``out[out0 + i] = v[indices[i]]``, times
    ``v[scale + i]`` when ``scale`` is given, for i < len(indices) (a multiple of 4).

    It writes vectors of four: a later loop over ``out`` that LLVM vectorises by four then
    loads each vector from one store, which the processor forwards; from four scalar stores
    it cannot, and the load waits until they have reached the cache. Every load precedes
    every store, so ``out`` may be ``v``.
    """
    n = len(indices)
    if n % 4 or n == 0:
        raise InvalidInput(f"gather takes a multiple of 4 indices, got {n}")

    @intrinsic
    def g(typingctx, out, out0, v):
        o0 = _literal(out0)
        if o0 is None:
            return None

        def codegen(context, builder, signature, args):
            a_out, a_v = (context.make_array(signature.args[i])(context, builder, args[i]) for i in (0, 2))
            vt = ir.VectorType(ir.DoubleType(), 4)
            lanes = [builder.load(builder.gep(a_v.data, [ir.Constant(_I64, j)])) for j in indices]
            factors = [None if scale is None else builder.load(_vptr(builder, a_v.data, scale + c, 4), align=8)
                       for c in range(0, n, 4)]
            for c in range(0, n, 4):
                vec = ir.Constant(vt, ir.Undefined)
                for lane in range(4):
                    vec = builder.insert_element(vec, lanes[c + lane], ir.Constant(_I32, lane))
                if factors[c // 4] is not None:
                    vec = builder.fmul(vec, factors[c // 4])
                builder.store(vec, _vptr(builder, a_out.data, o0 + c, 4), align=8)
            return context.get_dummy_value()

        return types.void(out, out0, v), codegen

    return g


def _vptr(builder, base, offset, w):
    """Pointer to the vector of ``w`` doubles at ``base + offset``."""
    return builder.bitcast(builder.gep(base, [ir.Constant(_I64, offset)]), ir.VectorType(ir.DoubleType(), w).as_pointer())


@intrinsic
def pow2(typingctx, n):
    """2.0**n for an int64 n in [-1022, 1023], from the exponent bits (no call, vectorises)."""
    if not isinstance(n, types.Integer):
        return None

    def codegen(context, builder, signature, args):
        bits = builder.shl(builder.add(args[0], ir.Constant(_I64, 1023)), ir.Constant(_I64, 52))
        return builder.bitcast(bits, ir.DoubleType())

    return types.float64(types.int64), codegen


_LOG2E = 1.4426950408889634
_LN2_HI = 6.93147180369123816490e-01  # ln 2 split so that n * _LN2_HI is exact for |n| < 2^20
_LN2_LO = 1.90821492927058770002e-10
_C = tuple(1.0 / math.factorial(k) for k in range(14))  # Taylor coefficients of e^r to r^13
EXP_NEG_ZERO = 708.0  # e^y for y in [-708, 709] is a normal double: 2^n with n in [-1021, 1023]
TANH_RATIONAL = 0.625  # below: Cephes' rational approximation; above: 1 - 2 / (e^{2|x|} + 1)
TANH_ONE = 22.0  # tanh rounds to 1 beyond


@numba.njit(inline="always", error_model="numpy", fastmath={"contract"})
def exp(y):
    """e^y for y in [-708, 709] (callers clamp): y = n ln 2 + r with |r| <= ln 2 / 2, then
    e^r by its degree-13 Taylor polynomial in Estrin's form (4 dependent levels instead of
    13, the error 2e-17) and the power of two put into the exponent bits."""
    n = np.floor(y * _LOG2E + 0.5)
    r = (y - n * _LN2_HI) - n * _LN2_LO
    r2 = r * r
    r4 = r2 * r2
    r8 = r4 * r4
    p01, p23 = _C[0] + _C[1] * r, _C[2] + _C[3] * r
    p45, p67 = _C[4] + _C[5] * r, _C[6] + _C[7] * r
    p89, p1011 = _C[8] + _C[9] * r, _C[10] + _C[11] * r
    p1213 = _C[12] + _C[13] * r
    lo = (p01 + p23 * r2) + (p45 + p67 * r2) * r4
    hi = (p89 + p1011 * r2) + p1213 * r4
    return (lo + hi * r8) * pow2(np.int64(n))


@numba.njit(inline="always", error_model="numpy", fastmath={"contract"})
def _tanh_rational(x):
    """Cephes' rational approximation of tanh, accurate below |x| = 0.625 (no cancellation near 0)."""
    z = x * x
    num = (-9.64399179425052238628e-1 * z - 9.92877231001918586564e1) * z - 1.61468768441708447952e3
    den = ((z + 1.12811678491632931402e2) * z + 2.23548839060100448583e3) * z + 4.84406305325125486048e3
    return x + x * z * (num / den)


@numba.njit(inline="always", error_model="numpy", fastmath={"contract"})
def tanh(x):
    """tanh(x) within 2 ulp: the rational form below |x| = 0.625, 1 - 2 / (e^{2|x|} + 1) above,
    +-1 beyond 22; both branches are computed and one selected (so a vector of lanes needs no
    branch). NaN stays NaN."""
    a = abs(x)
    big = 1.0 - 2.0 / (exp(2.0 * min(a, TANH_ONE)) + 1.0)
    big = big if x >= 0.0 else -big
    return _tanh_rational(x) if a < TANH_RATIONAL else (big if a == a else x)


@numba.njit(inline="always", error_model="numpy", fastmath={"contract"})
def tanh_without_exp(x):
    """:func:`tanh` for an x that is below 0.625 or beyond 22 in magnitude (or NaN), where it
    needs no exponential: callers check :func:`tanh_needs_exp` over their lanes first."""
    return _tanh_rational(x) if not abs(x) >= TANH_ONE else (1.0 if x > 0.0 else -1.0)


@numba.njit(inline="always", error_model="numpy", fastmath={"contract"})
def tanh_needs_exp(x):
    """Whether :func:`tanh` of x goes through the exponential (0.625 <= |x| < 22)."""
    a = abs(x)
    return (a >= TANH_RATIONAL) & (a < TANH_ONE)


@numba.njit(inline="always", error_model="numpy", fastmath={"contract"})
def exp_neg(p):
    """e^-p for p >= 0, exactly 0 where e^-p is below the normal range (p > 708; the terms
    it multiplies then lose it to rounding anyway)."""
    e = exp(-min(p, EXP_NEG_ZERO))
    return e if p <= EXP_NEG_ZERO else 0.0
