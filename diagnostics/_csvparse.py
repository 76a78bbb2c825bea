"""The compiled loop of the CSV reader: one pass over the bytes of a numeric table.

`parse_table` reads the body byte by byte, checks that every row has the same number of cells
and converts the cells of the columns asked for; the others are only checked. A cell is
converted to the double Python's ``float()`` gives for its text:

- a mantissa below 2^53 with |exponent| <= 22 by Clinger's fast path (one exact operation
  on two exact doubles: W. D. Clinger, "How to read floating point numbers accurately",
  PLDI 1990);
- any other mantissa of up to 18 digits by the Eisel-Lemire algorithm (a 128-bit product with
  a truncated power of ten; D. Lemire, "Number parsing at a gigabyte per second", Softw. Pract.
  Exper. 51 (2021)), which either rounds correctly or says it cannot;
- what neither takes (more than 18 significant digits, subnormal results, the rare cases
  Eisel-Lemire declines) is listed in ``slow`` and converted by the caller with
  ``float()``.

Cells may carry spaces around them; ``\\r`` before a newline and blank lines are ignored.
It stops at the first fault and reports where it is; the Python caller words the refusal.
Indices into ``buf`` are cast to unsigned (``buf[np.uint64(pos)]``): numba then emits no
negative-index check in the byte loop.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

OK, ERR_CELL, ERR_COLUMNS, ERR_ROWS, ERR_LINE = 0, 1, 2, 3, 4
MAX_DIGITS = 18  # significant digits an int64 mantissa holds (10^18 < 2^63)
FAST_MANTISSA = 2**53  # Clinger: below this a mantissa is an exact double
FAST_EXP = 22  # ... and 10^k is an exact double for k <= 22

_POW10 = np.array([10.0**k for k in range(FAST_EXP + 1)])  # exact doubles
# Eisel-Lemire's table: 10^q as a 128-bit mantissa (top bit set), rounded down, for q in
# [P10_MIN, P10_MAX]; outside it every mantissa of <= 18 digits gives 0 or inf.
P10_MIN, P10_MAX = -348, 347


def _pow10_128(q: int) -> int:
    """10^q scaled by a power of two to a 128-bit integer (top bit set), rounded down."""
    if q >= 0:
        v = 10**q
        bits = v.bit_length()
        return v >> (bits - 128) if bits > 128 else v << (128 - bits)
    d = 10**-q
    return (1 << (d.bit_length() + 127)) // d


_P10_HI = np.array([_pow10_128(q) >> 64 for q in range(P10_MIN, P10_MAX + 1)], dtype=np.uint64)
_P10_LO = np.array([_pow10_128(q) & (2**64 - 1) for q in range(P10_MIN, P10_MAX + 1)],
                   dtype=np.uint64)

_U32 = np.uint64(32)
_M32 = np.uint64(0xFFFFFFFF)
_M9 = np.uint64(0x1FF)
_ONE = np.uint64(1)
_ZERO = np.uint64(0)


@njit(inline="always")
def _mul128(a, b):  # pragma: no cover - compiled
    """``a * b`` of two uint64 as (high, low) uint64 words, from four 32-bit products."""
    a0, a1 = a & _M32, a >> _U32
    b0, b1 = b & _M32, b >> _U32
    p00, p01, p10, p11 = a0 * b0, a0 * b1, a1 * b0, a1 * b1
    mid = (p00 >> _U32) + (p10 & _M32) + (p01 & _M32)
    return p11 + (p10 >> _U32) + (p01 >> _U32) + (mid >> _U32), (mid << _U32) | (p00 & _M32)


@njit(inline="always")
def _leading_zeros(x):  # pragma: no cover - compiled
    """Leading zero bits of the uint64 ``x`` > 0 (a six-step binary search)."""
    n = 0
    for width in (32, 16, 8, 4, 2, 1):
        if x >> np.uint64(64 - width) == _ZERO:
            x <<= np.uint64(width)
            n += width
    return n


@njit(inline="always")
def _eisel_lemire(mant, exp10):  # pragma: no cover - compiled
    """``mant`` x 10^``exp10`` correctly rounded (``mant`` > 0, ``exp10`` in the table), as
    ``(True, value)``, or ``(False, 0.0)`` where the algorithm cannot decide or the result is
    subnormal."""
    man = np.uint64(mant)
    clz = _leading_zeros(man)
    man <<= np.uint64(clz)
    exp2 = ((217706 * exp10) >> 16) + 64 + 1023 - clz  # floor(exp10 log2 10) + bias
    i = exp10 - P10_MIN
    hi, lo = _mul128(man, _P10_HI[i])
    if hi & _M9 == _M9 and lo + man < man:  # the truncated table may matter: widen
        y_hi, y_lo = _mul128(man, _P10_LO[i])
        m_lo = lo + y_hi
        m_hi = hi + _ONE if m_lo < lo else hi
        if m_hi & _M9 == _M9 and m_lo + _ONE == _ZERO and y_lo + man < man:
            return False, 0.0
        hi, lo = m_hi, m_lo
    msb = hi >> np.uint64(63)
    m = hi >> (msb + np.uint64(9))
    exp2 -= 1 - np.int64(msb)
    if lo == _ZERO and hi & _M9 == _ZERO and m & np.uint64(3) == _ONE:
        return False, 0.0  # a tie that the truncated product cannot break
    m = (m + (m & _ONE)) >> _ONE
    if m >> np.uint64(53) != _ZERO:
        m >>= _ONE
        exp2 += 1
    if exp2 <= 0 or exp2 >= 0x7FF:
        return False, 0.0
    return True, math.ldexp(float(m), exp2 - 1075)


@njit(inline="always")
def _value(mant, exp10):  # pragma: no cover - compiled
    """``mant`` (int64 >= 0) x 10^``exp10`` as ``(exact, value)``; not exact only where the
    caller must use ``float()``."""
    if mant < FAST_MANTISSA and -FAST_EXP <= exp10 <= FAST_EXP:  # most cells: one operation
        if exp10 >= 0:
            return True, float(mant) * _POW10[np.uint64(exp10)]
        return True, float(mant) / _POW10[np.uint64(-exp10)]
    return _rare_value(mant, exp10)


@njit(cache=True, nogil=True)
def _rare_value(mant, exp10):  # pragma: no cover - compiled
    if mant == 0 or exp10 < P10_MIN:
        return True, 0.0
    if exp10 > P10_MAX:
        return True, np.inf
    return _eisel_lemire(mant, exp10)


@njit(cache=True, nogil=True)
def parse_table(buf, delim, ncols, slot, out, slow, max_line):  # pragma: no cover - compiled
    """Parse the table ``buf[:-1]`` (uint8 array; ``buf[-1]`` must be 0) of ``ncols`` columns.

    Parameters
    ----------
    buf : ndarray of uint8
        The body (rows of ``delim``-separated cells, ``\\n`` or ``\\r\\n`` line ends)
        and a 0 byte after it, which ends every loop without a bounds check.
    delim : int
        The delimiter byte.
    ncols : int
        Cells every row must have.
    slot : ndarray of int64, shape (ncols,)
        Row of ``out`` that column j goes to, or -1: the column is checked, not converted.
    out : ndarray of float64, shape (kept, max_rows)
        The kept columns; more rows than ``max_rows`` is the fault ``ERR_ROWS``.
    slow : ndarray of int64, shape (cap, 4)
        Filled with ``(start, end, slot, row)`` of the cells the caller converts with
        ``float()`` (text ``buf[start:end]``), for the first ``cap`` of them.
    max_line : int
        Longest row, bytes (``ERR_LINE`` beyond).

    Returns
    -------
    tuple of int
        ``(status, rows, line, bad_col, bad_offset, n_slow)``: ``line`` counts the ``\\n``
        before the fault (or all of them), ``bad_offset`` is where the faulty cell
        (``ERR_CELL``) or row (the other faults) starts; ``n_slow`` may exceed ``cap``.
    """
    n = buf.size - 1
    pos = 0
    row = 0
    line = 0  # \n bytes before pos
    nslow = 0
    max_rows = out.shape[1]
    cap = slow.shape[0]
    while pos < n:
        c = buf[np.uint64(pos)]
        if c == 10 or c == 13:  # a blank line
            line += c == 10
            pos += 1
            continue
        if row >= max_rows:
            return ERR_ROWS, row, line, 0, pos, nslow
        row_start = pos
        col = 0
        while True:
            cell_start = pos
            while buf[np.uint64(pos)] == 32:
                pos += 1
            num_start = pos
            c = buf[np.uint64(pos)]
            neg = c == 45
            pos += neg | (c == 43)  # no branch: signs are as random as the samples
            mant = 0  # wraps beyond MAX_DIGITS significant digits: then the cell is slow
            digits = pos
            c = buf[np.uint64(pos)]
            while 48 <= c <= 57:
                mant = mant * 10 + np.int64(c - 48)
                pos += 1
                c = buf[np.uint64(pos)]
            nd = pos - digits
            exp10 = 0
            if c == 46:
                pos += 1
                frac = pos
                c = buf[np.uint64(pos)]
                while 48 <= c <= 57:
                    mant = mant * 10 + np.int64(c - 48)
                    pos += 1
                    c = buf[np.uint64(pos)]
                exp10 = frac - pos
                nd += pos - frac
            seen = nd > 0
            exact = nd <= MAX_DIGITS
            if not exact:  # leading zeros are not significant: without them it may fit
                z = digits
                while buf[np.uint64(z)] == 48 or buf[np.uint64(z)] == 46:
                    nd -= buf[np.uint64(z)] == 48
                    z += 1
                exact = nd <= MAX_DIGITS
            if not seen:
                return ERR_CELL, row, line, col, cell_start, nslow
            if c == 101 or c == 69:
                pos += 1
                c = buf[np.uint64(pos)]
                eneg = c == 45
                if eneg or c == 43:
                    pos += 1
                    c = buf[np.uint64(pos)]
                e = 0
                edig = pos
                while 48 <= c <= 57:
                    if e < 100000:
                        e = e * 10 + np.int64(c - 48)
                    pos += 1
                    c = buf[np.uint64(pos)]
                if pos == edig:
                    return ERR_CELL, row, line, col, cell_start, nslow
                exp10 += -e if eneg else e
            num_end = pos
            while c == 32:
                pos += 1
                c = buf[np.uint64(pos)]
            k = slot[col]
            if k >= 0:
                ok, v = _value(mant, exp10)
                if ok and exact:
                    out[k, row] = -v if neg else v
                else:
                    if nslow < cap:
                        slow[nslow, 0] = num_start
                        slow[nslow, 1] = num_end
                        slow[nslow, 2] = k
                        slow[nslow, 3] = row
                    nslow += 1
            col += 1
            if c == delim:
                if col == ncols:  # a cell too many: no need to read the rest of the row
                    return ERR_COLUMNS, row, line, col, row_start, nslow
                pos += 1
                continue
            if c == 10 or c == 13 or pos >= n:
                break
            return ERR_CELL, row, line, col - 1, cell_start, nslow
        if col != ncols:
            return ERR_COLUMNS, row, line, col, row_start, nslow
        if pos - row_start > max_line:
            return ERR_LINE, row, line, col, row_start, nslow
        while buf[np.uint64(pos)] == 13:
            pos += 1
        if buf[np.uint64(pos)] == 10:
            pos += 1
            line += 1
        row += 1
    return OK, row, line, -1, -1, nslow
