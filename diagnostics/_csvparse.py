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


# --- fast path: eight bytes at a time ------------------------------------------------------
# The common case (plain decimals of at most 18 digits, exponents of at most three digits,
# one delimiter between cells, no spaces) is parsed eight bytes per step: an unaligned 64-bit
# load, a mask of the leading ASCII digits and the SWAR conversion of up to eight digits with
# three multiplies (Lemire, "Number parsing at a gigabyte per second", Softw. Pract. Exper. 51
# (2021)). The value is formed with the arithmetic of ``parse_table``, term for term, so both
# kernels give the same doubles; anything else makes the fast kernel give up (``FALLBACK``)
# and the caller re-parses with ``parse_table``, which also words the error reports.
FALLBACK = 3
PAD = 16  # bytes of zeros the fast kernel needs after the body
_IP10 = np.array([10 ** k for k in range(9)], dtype=np.uint64)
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


@njit(cache=True, nogil=True)
def parse_table_fast(buf, start, stop, delim, ncols, out):  # pragma: no cover - compiled
    """Parse rows of ``buf[start:stop]`` into ``out`` (float64, shape (rows, ncols)).

    ``buf`` must hold ``PAD`` zero bytes after the body; ``start`` must be the start of a
    line and ``stop`` the end of one. Returns ``(status, rows)``: ``OK`` or ``FALLBACK``.
    """
    pow10 = _POW10
    pall = _POW10_ALL
    ip10 = _IP10
    lim = _LIM
    maxrows = out.shape[0]
    pos = start
    row = 0
    col = 0
    while pos < stop:
        c = buf[pos]
        if col == 0 and (c == 10 or c == 13):
            pos += 1  # blank line or the \n of \r\n
            continue
        neg = c == 45
        if c == 45 or c == 43:
            pos += 1
        mant = np.uint64(0)
        nd = 0
        while True:
            v = _load_u64(buf, pos)
            k = _n_digits(v)
            if mant >= lim[k]:  # more than MAX_DIGITS significant digits
                return FALLBACK, row
            mant = mant * ip10[k] + _digits_value(v, k)
            nd += k
            pos += k
            if k < 8:
                break
        exp10 = 0
        if buf[pos] == 46:
            pos += 1
            while True:
                v = _load_u64(buf, pos)
                k = _n_digits(v)
                if mant >= lim[k]:
                    return FALLBACK, row
                mant = mant * ip10[k] + _digits_value(v, k)
                nd += k
                pos += k
                exp10 -= k
                if k < 8:
                    break
        if nd == 0 or mant >= _LIM[0]:
            return FALLBACK, row
        c = buf[pos]
        if c == 101 or c == 69:
            pos += 1
            eneg = buf[pos] == 45
            if buf[pos] == 45 or buf[pos] == 43:
                pos += 1
            e = 0
            ed = 0
            while 48 <= buf[pos] <= 57 and ed < 4:
                e = e * 10 + (buf[pos] - 48)
                pos += 1
                ed += 1
            if ed == 0 or ed > 3:
                return FALLBACK, row
            exp10 += -e if eneg else e
            c = buf[pos]
        if row >= maxrows:
            return FALLBACK, row
        x = _value(float(np.int64(mant)), exp10, pow10, pall)  # parse_table's arithmetic
        out[row, col] = -x if neg else x
        col += 1
        if c == delim and col < ncols:
            pos += 1
        elif (c == 10 or c == 13 or pos >= stop) and col == ncols:
            col = 0
            row += 1
            pos += 1
        else:
            return FALLBACK, row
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
