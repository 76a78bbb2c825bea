"""Compiled one-pass parser of a delimited numeric table (the hot loop of the CSV reader).

The kernel reads raw bytes once, checks that every row has the same number of cells and
converts each cell with the Clinger fast path: a mantissa below 2^53 (up to 15 significant
digits) with |exponent| <= 22 gives the correctly rounded double; 16-18 digits or larger
exponents round two or three times and land within a few ulp (relative error < 1e-15); digits
beyond the 18th are dropped. It stops at the first fault and reports where it is; the Python
caller turns that into a one-line message. Cells may carry spaces around them; ``\\r`` before a
newline is ignored.
"""

from __future__ import annotations

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.cpython.unsafe.numbers import trailing_zeros
from numba.extending import intrinsic

OK, ERR_CELL, ERR_COLUMNS = 0, 1, 2
MAX_DIGITS = 18  # significant digits kept (10^18 < 2^63: the mantissa cannot overflow)

_POW10 = np.array([10.0 ** k for k in range(23)])  # exact doubles
_P10_LO = -325
_POW10_ALL = np.array([float(f"1e{k}") for k in range(_P10_LO, 309)])  # correctly rounded


@njit(inline="always")
def _value(m, exp10, pow10, pall):  # pragma: no cover - compiled
    """``m`` x 10^``exp10`` (``m`` >= 0 a whole number): the Clinger fast path within
    |exp10| <= 22, one or two roundings beyond; shared by both kernels."""
    if m == 0.0:
        return 0.0
    if exp10 >= 0:
        if exp10 <= 22:
            return m * pow10[exp10]
        return m * pall[exp10 - _P10_LO] if exp10 <= 308 else np.inf
    if exp10 >= -22:
        return m / pow10[-exp10]
    if exp10 >= _P10_LO + 22:
        return m / pow10[22] * pall[exp10 + 22 - _P10_LO]
    return 0.0


@njit(cache=True, nogil=True)
def parse_table(buf, delim, ncols, out):  # pragma: no cover - compiled
    """Parse ``buf`` (uint8 array) into ``out`` (float64, shape (rows, ncols)).

    Returns ``(status, rows_read, bad_row, bad_col, bad_offset)``; ``bad_offset`` is the byte
    offset of the start of the faulty cell (``ERR_CELL``) or of the faulty row (``ERR_COLUMNS``).
    """
    n = buf.size
    pos = 0
    row = 0
    pow10 = _POW10
    pall = _POW10_ALL
    maxrows = out.shape[0]
    while pos < n:
        # skip blank lines
        c = buf[pos]
        if c == 10 or c == 13:
            pos += 1
            continue
        if row >= maxrows:
            return ERR_COLUMNS, row, row, 0, pos
        row_start = pos
        col = 0
        while True:
            cell_start = pos
            while pos < n and buf[pos] == 32:
                pos += 1
            neg = False
            if pos < n and (buf[pos] == 45 or buf[pos] == 43):
                neg = buf[pos] == 45
                pos += 1
            mant = 0
            ndig = 0
            exp10 = 0
            seen = False
            while pos < n and 48 <= buf[pos] <= 57:
                seen = True
                if ndig < MAX_DIGITS:
                    mant = mant * 10 + (buf[pos] - 48)
                    if mant > 0:  # leading zeros are not significant digits
                        ndig += 1
                else:
                    exp10 += 1
                pos += 1
            if pos < n and buf[pos] == 46:
                pos += 1
                while pos < n and 48 <= buf[pos] <= 57:
                    if ndig < MAX_DIGITS:
                        mant = mant * 10 + (buf[pos] - 48)
                        if mant > 0:
                            ndig += 1
                        exp10 -= 1
                    pos += 1
                    seen = True
            if not seen:
                return ERR_CELL, row, row, col, cell_start
            if pos < n and (buf[pos] == 101 or buf[pos] == 69):
                pos += 1
                eneg = False
                if pos < n and (buf[pos] == 45 or buf[pos] == 43):
                    eneg = buf[pos] == 45
                    pos += 1
                e = 0
                edig = 0
                while pos < n and 48 <= buf[pos] <= 57:
                    if e < 100000:
                        e = e * 10 + (buf[pos] - 48)
                    edig += 1
                    pos += 1
                if edig == 0:
                    return ERR_CELL, row, row, col, cell_start
                exp10 += -e if eneg else e
            while pos < n and buf[pos] == 32:
                pos += 1
            v = _value(float(mant), exp10, pow10, pall)
            if col < ncols:
                out[row, col] = -v if neg else v
            col += 1
            if pos >= n or buf[pos] == 10 or buf[pos] == 13:
                break
            if buf[pos] == delim:
                pos += 1
                continue
            return ERR_CELL, row, row, col - 1, cell_start
        if col != ncols:
            return ERR_COLUMNS, row, row, col, row_start
        while pos < n and (buf[pos] == 13):
            pos += 1
        if pos < n and buf[pos] == 10:
            pos += 1
        row += 1
    return OK, row, -1, -1, -1


# --- fast path: cells found by byte masks, parsed independently -----------------------------
# The common case (plain decimals of at most 18 digits, one delimiter between cells, no spaces)
# takes two steps that do not wait on each other. A 64-byte mask of the delimiter and line-end
# bytes gives every cell's bounds without parsing it; each cell is then checked and converted
# on its own (a 32-byte mask of its non-digit and '.' bytes, and the SWAR conversion of eight
# digits with three multiplies: Lemire, "Number parsing at a gigabyte per second", Softw. Pract.
# Exper. 51 (2021)), so the CPU overlaps consecutive cells instead of waiting for each cell's
# end before starting the next. The masks are generic LLVM vector compares (one vector
# compare and move-mask per 16 or 32 bytes where the CPU has them). A cell with an exponent is
# parsed by the scalar `_bounded_cell`. The value is formed with the arithmetic of
# ``parse_table``, term for term, so both kernels give the same doubles; anything else makes
# the fast kernel give up (``FALLBACK``) and the caller re-parses with ``parse_table``, which
# also words the error reports.
FALLBACK = 3
PAD = 64  # bytes the fast kernel may read after the body (zeros in the copied tail)
_IP10 = np.array([10 ** k for k in range(19)], dtype=np.uint64)  # exact up to 10^18
# a mantissa at or above _LIM[k] would pass 10^MAX_DIGITS after k more digits
_LIM = np.array([10 ** (MAX_DIGITS - k) for k in range(9)], dtype=np.uint64)


@intrinsic
def _load_u64(typingctx, arr, idx):  # pragma: no cover - compiled
    """Unaligned little-endian 64-bit load of ``arr[idx:idx + 8]`` (a uint8 array)."""
    sig = types.uint64(arr, idx)

    def codegen(context, builder, signature, args):
        ary = context.make_array(signature.args[0])(context, builder, args[0])
        ptr = builder.gep(ary.data, [args[1]])
        return builder.load(builder.bitcast(ptr, ir.IntType(64).as_pointer()), align=1)

    return sig, codegen


def _vector_load(context, builder, signature, args, n):
    ary = context.make_array(signature.args[0])(context, builder, args[0])
    ptr = builder.gep(ary.data, [args[1]])
    vty = ir.VectorType(ir.IntType(8), n)
    return builder.load(builder.bitcast(ptr, vty.as_pointer()), align=1)


@intrinsic
def _bounds_mask(typingctx, arr, idx, delim):  # pragma: no cover - compiled
    """Bit i set where ``arr[idx + i]`` (i < 64) is the delimiter, ``\\n`` or ``\\r``."""
    sig = types.uint64(arr, idx, delim)

    def codegen(context, builder, signature, args):
        v = _vector_load(context, builder, signature, args, 64)
        vty = ir.VectorType(ir.IntType(8), 64)
        d = builder.insert_element(ir.Constant(vty, ir.Undefined),
                                   builder.trunc(args[2], ir.IntType(8)),
                                   ir.Constant(ir.IntType(32), 0))
        d = builder.shuffle_vector(d, ir.Constant(vty, ir.Undefined),
                                   ir.Constant(ir.VectorType(ir.IntType(32), 64), [0] * 64))
        m = builder.or_(builder.or_(builder.icmp_unsigned("==", v, d),
                                    builder.icmp_unsigned("==", v, ir.Constant(vty, [10] * 64))),
                        builder.icmp_unsigned("==", v, ir.Constant(vty, [13] * 64)))
        return builder.bitcast(m, ir.IntType(64))

    return sig, codegen


@intrinsic
def _cell_mask(typingctx, arr, idx):  # pragma: no cover - compiled
    """Of ``arr[idx:idx + 32]``: bits 0-31 mark the bytes that are not digits, 32-63 the '.'."""
    sig = types.uint64(arr, idx)

    def codegen(context, builder, signature, args):
        v = _vector_load(context, builder, signature, args, 32)
        vty = ir.VectorType(ir.IntType(8), 32)
        i64 = ir.IntType(64)
        other = builder.icmp_unsigned(">", builder.sub(v, ir.Constant(vty, [48] * 32)),
                                      ir.Constant(vty, [9] * 32))
        dot = builder.icmp_unsigned("==", v, ir.Constant(vty, [46] * 32))
        lo = builder.zext(builder.bitcast(other, ir.IntType(32)), i64)
        hi = builder.zext(builder.bitcast(dot, ir.IntType(32)), i64)
        return builder.or_(lo, builder.shl(hi, ir.Constant(i64, 32)))

    return sig, codegen


@njit(inline="always")
def _n_digits(v):  # pragma: no cover - compiled
    """Number of leading ASCII digits (0-8) among the eight bytes of ``v``."""
    hi = np.uint64(0xF0F0F0F0F0F0F0F0)
    b30 = np.uint64(0x3030303030303030)
    t = ((v & hi) ^ b30) | (((v + np.uint64(0x0606060606060606)) & hi) ^ b30)
    if t == 0:
        return 8
    return np.int64(trailing_zeros(t)) >> 3


@njit(inline="always")
def _digits_value(v, k):  # pragma: no cover - compiled
    """Value of the first ``k`` (0-8) digit bytes of ``v`` (SWAR, three multiplies)."""
    sh = np.uint64(8 * (8 - k))
    d = (v - np.uint64(0x3030303030303030)) << (sh >> np.uint64(1)) << (sh - (sh >> np.uint64(1)))
    d = ((d & np.uint64(0x0F0F0F0F0F0F0F0F)) * np.uint64(2561)) >> np.uint64(8)
    d = ((d & np.uint64(0x00FF00FF00FF00FF)) * np.uint64(6553601)) >> np.uint64(16)
    return ((d & np.uint64(0x0000FFFF0000FFFF)) * np.uint64(42949672960001)) >> np.uint64(32)


@njit(inline="always")
def _run_value(buf, a, n):  # pragma: no cover - compiled
    """Value of the ``n`` (0-18) digit bytes at ``buf[a:]``."""
    if n <= 8:
        return _digits_value(_load_u64(buf, a), n)
    if n <= 16:
        return (_digits_value(_load_u64(buf, a), 8) * _IP10[n - 8]
                + _digits_value(_load_u64(buf, a + 8), n - 8))
    return ((_digits_value(_load_u64(buf, a), 8) * _IP10[8]
             + _digits_value(_load_u64(buf, a + 8), 8)) * _IP10[n - 16]
            + _digits_value(_load_u64(buf, a + 16), n - 16))


@njit(nogil=True)
def _digit_run(buf, pos, mant):  # pragma: no cover - compiled
    """Read the digits at ``pos`` into ``mant``: (ok, mant, digits, new pos); not ok beyond
    MAX_DIGITS significant digits."""
    nd = 0
    while True:
        v = _load_u64(buf, pos)
        k = _n_digits(v)
        if mant >= _LIM[k]:
            return False, mant, nd, pos
        mant = mant * _IP10[k] + _digits_value(v, k)
        nd += k
        pos += k
        if k < 8:
            return True, mant, nd, pos


@njit(nogil=True)
def _bounded_cell(buf, s, e):  # pragma: no cover - compiled
    """Scalar parse of the cell ``buf[s:e]`` (exponents, long cells): (ok, neg, mantissa,
    exp10); not ok for anything ``parse_table`` would treat differently."""
    c = buf[s]
    neg = c == 45
    pos = s + 1 if (c == 45 or c == 43) else s
    ok, mant, nd, pos = _digit_run(buf, pos, np.uint64(0))
    exp10 = 0
    if ok and pos < e and buf[pos] == 46:
        ok, mant, nf, pos = _digit_run(buf, pos + 1, mant)
        nd += nf
        exp10 = -nf
    if not ok or nd == 0 or pos > e:
        return False, neg, mant, 0
    if pos < e:
        if buf[pos] != 101 and buf[pos] != 69:
            return False, neg, mant, 0
        pos += 1
        eneg = buf[pos] == 45
        if pos < e and (buf[pos] == 45 or buf[pos] == 43):
            pos += 1
        ee = 0
        ed = 0
        while pos < e and 48 <= buf[pos] <= 57 and ed < 4:
            ee = ee * 10 + (buf[pos] - 48)
            pos += 1
            ed += 1
        if ed == 0 or ed > 3 or pos != e:
            return False, neg, mant, 0
        exp10 += -ee if eneg else ee
    return True, neg, mant, exp10


@njit(cache=True, nogil=True)
def parse_table_fast(buf, start, stop, delim, ncols, out):  # pragma: no cover - compiled
    """Parse rows of ``buf[start:stop]`` into ``out`` (float64, shape (rows, ncols)).

    ``buf`` must hold ``PAD`` readable bytes after ``stop`` (zeros if ``stop`` is the end of
    the last line and that line has no line end); ``start`` must be the start of a line and
    ``stop`` the end of one. Returns ``(status, rows)``: ``OK`` or ``FALLBACK``.
    """
    pow10 = _POW10
    pall = _POW10_ALL
    maxrows = out.shape[0]
    one = np.uint64(1)
    row = 0
    col = 0
    s = start  # first byte of the current cell
    b = start  # first byte of the current 64-byte block
    while b < stop or s < stop:
        if b < stop:
            m = _bounds_mask(buf, b, delim)
            if stop - b < 64:
                m &= (one << np.uint64(stop - b)) - one
        else:  # the last line has no line end: its end is `stop`
            m = one
            b = stop
        while m != 0:
            e = b + np.int64(trailing_zeros(m))
            m &= m - one
            t = buf[e] if e < stop else 10
            n = e - s
            if n == 0 and col == 0 and t != delim:
                s = e + 1  # a blank line, or the \n of \r\n
                continue
            cm = _cell_mask(buf, s)
            end_bit = one << np.uint64(min(n, 63))
            lm = end_bit - one  # the cell's bytes
            dots = (cm >> np.uint64(32)) & lm
            c = buf[s]
            sg = 1 if (c == 45 or c == 43) else 0
            neg = c == 45
            stray = cm & lm & ~dots & ~np.uint64(sg)  # bytes neither digit, '.' nor sign
            dp = np.int64(trailing_zeros(dots | end_bit))  # the '.', or n if none
            nfrac = n - dp - 1 if dots != 0 else 0
            nint = dp - sg
            if (stray == 0 and (dots & (dots - one)) == 0 and n <= 32
                    and 0 < nint + nfrac <= MAX_DIGITS):
                ip = np.uint64(buf[s + sg] - 48) if nint == 1 else _run_value(buf, s + sg, nint)
                mant = ip * _IP10[nfrac] + _run_value(buf, s + dp + 1, nfrac)
                x = float(np.int64(mant)) / pow10[nfrac]  # _value(mant, -nfrac), m = 0 too
            else:
                ok, neg, mant, exp10 = _bounded_cell(buf, s, e)
                if not ok:
                    return FALLBACK, row
                x = _value(float(np.int64(mant)), exp10, pow10, pall)
            if row >= maxrows:
                return FALLBACK, row
            out[row, col] = -x if neg else x
            col += 1
            if t == delim:
                if col >= ncols:
                    return FALLBACK, row
            else:
                if col != ncols:
                    return FALLBACK, row
                col = 0
                row += 1
            s = e + 1
        b += 64
    if col != 0:
        return FALLBACK, row
    return OK, row


@njit(cache=True, nogil=True)
def step_range(t):  # pragma: no cover - compiled
    """Smallest and largest of ``t[i+1] - t[i]`` in one pass (no array of differences)."""
    lo = np.inf
    hi = -np.inf
    for i in range(t.size - 1):
        d = t[i + 1] - t[i]
        lo = min(lo, d)
        hi = max(hi, d)
    return lo, hi
