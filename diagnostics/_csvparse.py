"""Compiled one-pass parser of a delimited numeric table (the hot loop of the CSV reader).

The kernel reads raw bytes once, checks that every row has the same number of cells and
converts each cell with the Clinger fast path: a mantissa below 2^53 (up to 15 significant
digits) with |exponent| <= 22 gives the correctly rounded double; 16-19 digits or larger
exponents round two or three times and land within a few ulp (relative error < 1e-15); digits
beyond the 19th are dropped. It stops at the first fault and reports where it is; the Python
caller turns that into a one-line message. Cells may carry spaces around them; ``\\r`` before a
newline is ignored.
"""

from __future__ import annotations

import numpy as np
from numba import njit

OK, ERR_CELL, ERR_COLUMNS = 0, 1, 2

_POW10 = np.array([10.0 ** k for k in range(23)])  # exact doubles
_P10_LO = -325
_POW10_ALL = np.array([float(f"1e{k}") for k in range(_P10_LO, 309)])  # correctly rounded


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
                if ndig < 19:
                    mant = mant * 10 + (buf[pos] - 48)
                    if mant > 0:  # leading zeros are not significant digits
                        ndig += 1
                else:
                    exp10 += 1
                pos += 1
            if pos < n and buf[pos] == 46:
                pos += 1
                while pos < n and 48 <= buf[pos] <= 57:
                    if ndig < 19:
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
            v = float(mant)
            if mant == 0:
                v = 0.0
            elif exp10 >= 0:
                v = v * pow10[exp10] if exp10 <= 22 else (
                    v * pall[exp10 - _P10_LO] if exp10 <= 308 else np.inf)
            elif exp10 >= -22:
                v = v / pow10[-exp10]
            elif exp10 >= _P10_LO + 22:
                v = v / pow10[22] * pall[exp10 + 22 - _P10_LO]
            else:
                v = 0.0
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
