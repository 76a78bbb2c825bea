"""Compiled parsers of a delimited numeric table (the hot loops of the CSV reader).

The general kernel (`parse_table`) reads raw bytes once, checks that every row has the same
number of cells and converts each cell with the Clinger fast path: a mantissa below 2^53 (up
to 15 significant digits) with |exponent| <= 22 gives the correctly rounded double; 16-18
digits or larger exponents round two or three times and land within a few ulp (relative error
< 1e-15); digits beyond the 18th are dropped. It stops at the first fault and reports where it
is; the Python caller turns that into a one-line message. Cells may carry spaces around them;
``\\r`` before a newline is ignored. The fast kernels below it (`index_cells`, `convert_cells`,
`convert_shared`) take the common case with the same arithmetic, so the same doubles, and hand
anything else back to it.
"""

from __future__ import annotations

import platform

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.cpython.unsafe.numbers import trailing_zeros
from numba.extending import intrinsic

from diagnostics.validate import bits_float, float_bits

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


# --- fast path: cells found by byte masks, then converted independently ----------------------
# The common case (plain decimals of at most 18 digits, one delimiter between cells, no spaces,
# one kind of line end) takes two passes. `index_cells` finds every cell's end from 64-byte
# masks of the delimiter and line-end bytes, eight positions per block without a branch on the
# data (the simdjson "stage 1" layout: Langdale & Lemire, "Parsing gigabytes of JSON per
# second", VLDB J. 28 (2019)); it also refuses empty cells and mixed line ends. `convert_cells`
# then converts each cell on its own: a 32-byte mask of its non-digit and '.' bytes checks it
# and places the point, the fraction digits are read from the eight-byte words that end at the
# cell's end (so the loads wait only for the cell's end, not for the point) and converted with
# three multiplies per word (Lemire, "Number parsing at a gigabyte per second", Softw. Pract.
# Exper. 51 (2021)). No cell waits for its neighbour, so the CPU overlaps them. The masks are
# generic LLVM vector compares. A cell with an exponent, or long, is parsed by the scalar
# `_bounded_cell`. The value is formed with the arithmetic of ``parse_table``, term for term,
# so both kernels give the same doubles; anything else makes the fast kernels give up
# (``FALLBACK``) and the caller re-parses with ``parse_table``, which also words the errors.
# Output is column-major, so each channel comes out contiguous.
FALLBACK = 3
PAD = 64  # bytes the fast kernels may read after the body (zeros in the copied tail)
_IP10 = np.array([10 ** k for k in range(19)], dtype=np.uint64)  # exact up to 10^18
# a mantissa at or above _LIM[k] would pass 10^MAX_DIGITS after k more digits
_LIM = np.array([10 ** (MAX_DIGITS - k) for k in range(9)], dtype=np.uint64)
# _TOP[k]: the k most significant bytes of a little-endian word (the last k bytes read)
_TOP = np.array([0] + [2**64 - 2 ** (8 * (8 - k)) for k in range(1, 9)], dtype=np.uint64)
_BACK = 24  # bytes `convert_cells` reads before a cell's end (three words)


def _element_ptr(context, builder, signature, args):
    """Pointer to element ``args[1]`` of the array ``args[0]`` (codegen of the intrinsics)."""
    ary = context.make_array(signature.args[0])(context, builder, args[0])
    return builder.gep(ary.data, [args[1]])


def _llvm_function(builder, name, ret):
    """The LLVM intrinsic ``name`` (no arguments, returning ``ret``), declared once a module."""
    return builder.module.globals.get(name) or ir.Function(
        builder.module, ir.FunctionType(ret, []), name=name)


@intrinsic
def _load_u64(typingctx, arr, idx):  # pragma: no cover - compiled
    """Unaligned little-endian 64-bit load of ``arr[idx:idx + 8]`` (a uint8 array)."""
    sig = types.uint64(arr, idx)

    def codegen(context, builder, signature, args):
        ptr = _element_ptr(context, builder, signature, args)
        return builder.load(builder.bitcast(ptr, ir.IntType(64).as_pointer()), align=1)

    return sig, codegen


@intrinsic
def _at(typingctx, arr, idx):  # pragma: no cover - compiled
    """``arr[idx]`` for an index known to be in range (no negative-index wraparound)."""
    sig = arr.dtype(arr, idx)

    def codegen(context, builder, signature, args):
        return builder.load(_element_ptr(context, builder, signature, args))

    return sig, codegen


@intrinsic
def _popcount(typingctx, x):  # pragma: no cover - compiled
    """Number of set bits of the uint64 ``x``."""
    sig = types.int64(x)

    def codegen(context, builder, signature, args):
        return builder.ctpop(args[0])

    return sig, codegen


def _vector_load(context, builder, signature, args, n):
    vty = ir.VectorType(ir.IntType(8), n)
    return builder.load(builder.bitcast(_element_ptr(context, builder, signature, args),
                                        vty.as_pointer()), align=1)


@intrinsic
def _eq_mask(typingctx, arr, idx, byte):  # pragma: no cover - compiled
    """Bit i set where ``arr[idx + i]`` (i < 64) equals ``byte``."""
    sig = types.uint64(arr, idx, byte)

    def codegen(context, builder, signature, args):
        v = _vector_load(context, builder, signature, args, 64)
        vty = ir.VectorType(ir.IntType(8), 64)
        d = builder.insert_element(ir.Constant(vty, ir.Undefined),
                                   builder.trunc(args[2], ir.IntType(8)),
                                   ir.Constant(ir.IntType(32), 0))
        d = builder.shuffle_vector(d, ir.Constant(vty, ir.Undefined),
                                   ir.Constant(ir.VectorType(ir.IntType(32), 64), [0] * 64))
        return builder.bitcast(builder.icmp_unsigned("==", v, d), ir.IntType(64))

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
def _top_value(w):  # pragma: no cover - compiled
    """Value of the digit bytes of ``w`` (its low bytes zeroed are leading zeros): the low
    nibble of an ASCII digit is its value, combined pairwise with three multiplies."""
    w = ((w & np.uint64(0x0F0F0F0F0F0F0F0F)) * np.uint64(2561)) >> np.uint64(8)
    w = ((w & np.uint64(0x00FF00FF00FF00FF)) * np.uint64(6553601)) >> np.uint64(16)
    return ((w & np.uint64(0x0000FFFF0000FFFF)) * np.uint64(42949672960001)) >> np.uint64(32)


@njit(inline="always")
def _digits_value(v, k):  # pragma: no cover - compiled
    """Value of the first ``k`` (0-8) digit bytes of ``v``: moved to the top of the word (two
    shifts, as one shift by 64 is undefined) and read by `_top_value`."""
    sh = np.uint64(8 * (8 - k))
    return _top_value(v << (sh >> np.uint64(1)) << (sh - (sh >> np.uint64(1))))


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
    """Scalar parse of the cell ``buf[s:e]`` (exponents, long cells, spaces around the
    number): (ok, neg, mantissa, exp10); not ok for anything ``parse_table`` would treat
    differently."""
    while s < e and buf[s] == 32:
        s += 1
    while e > s and buf[e - 1] == 32:
        e -= 1
    if s == e:
        return False, False, np.uint64(0), 0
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
def index_cells(buf, start, stop, delim, crlf, idx):  # pragma: no cover - compiled
    """End offsets of the cells of ``buf[start:stop]`` into ``idx``; returns their number.

    A cell ends at the delimiter or at the line end (``\\n``, or the ``\\r`` of ``\\r\\n`` when
    ``crlf``); a last line without a line end ends at ``stop``; blank lines end nothing
    (`convert_cells` steps over them). ``start`` must be a line start, ``buf`` must hold
    ``PAD`` readable bytes after ``stop`` and ``idx`` room for ``(stop - start) // 2 + PAD``
    entries. Returns -1 (give up) on an empty cell (two delimiters in a row, a delimiter at a
    line's start or end) or a line end of the other kind.
    """
    one = np.uint64(1)
    full = ~np.uint64(0)
    p = 0
    carry = one  # the byte before `start` ended a line (or a cell)
    lf_carry = one  # ... and was a \n
    cr_carry = np.uint64(0)
    b = start
    while b < stop:
        keep = full if stop - b >= 64 else (one << np.uint64(stop - b)) - one
        m_cr = _eq_mask(buf, b, 13) & keep
        m_lf = _eq_mask(buf, b, 10) & keep
        after_lf = (m_lf << one) | lf_carry
        lf_carry = m_lf >> np.uint64(63)
        if crlf:
            if m_lf != ((m_cr << one) | cr_carry) & keep:
                return -1
            cr_carry = m_cr >> np.uint64(63)
            blank = m_cr & after_lf  # the \r of a blank line
            m = (_eq_mask(buf, b, delim) & keep) | (m_cr & ~blank)
            adj = m | m_lf | blank  # a cell starts after a \n
        else:
            if m_cr != 0:
                return -1
            blank = m_lf & after_lf  # the \n of a blank line
            m = (_eq_mask(buf, b, delim) & keep) | (m_lf & ~blank)
            adj = m | blank
        if m & ((adj << one) | carry) != 0:
            return -1
        carry = adj >> np.uint64(63)
        cnt = _popcount(m)
        for j in range(8):
            idx[p + j] = b + np.int64(trailing_zeros(m))
            m &= m - one
        for j in range(8, cnt):
            idx[p + j] = b + np.int64(trailing_zeros(m))
            m &= m - one
        p += cnt
        b += 64
    if stop > start:
        last = buf[stop - 1]
        if last == delim:
            return -1
        if last != 10 and not (crlf and last == 13):
            idx[p] = stop
            p += 1
    return p


@njit(cache=True, nogil=True)
def convert_cells(buf, s, crlf, delim, ncols, idx, c0, c1, out, rows, row0,  # pragma: no cover
                  off):
    """Convert cells ``c0:c1`` (ends in ``idx``, from `index_cells`) into ``out``.

    ``s`` is the first byte of cell ``c0``, which must start a row (blank lines before it and
    between rows are stepped over); cell ``c0`` is row ``row0``. Column j of row r goes to
    ``out[off[j] + r]`` (``off[j]`` = slot x ``rows``: a column-major array of the kept
    columns), or nowhere when ``off[j]`` < 0: such a cell is only checked, not converted.
    ``buf`` must hold ``PAD`` readable bytes after the last cell.
    Returns ``(status, cell)``: ``OK``, or ``FALLBACK`` and the cell that made it give up.
    """
    pow10 = _POW10
    pall = _POW10_ALL
    one = np.uint64(1)
    blank = 13 if crlf else 10  # the first byte of a blank line
    while _at(buf, s) == blank:
        s += 1 + crlf
    col = 0
    row = row0
    for i in range(c0, c1):
        e = np.int64(_at(idx, i))
        n = e - s
        t = _at(buf, e)
        k = _at(off, col)
        cm = _cell_mask(buf, s)
        end_bit = one << np.uint64(n & 63)
        lm = end_bit - one  # the cell's bytes
        dots = (cm >> np.uint64(32)) & lm
        c = _at(buf, s)
        sg = np.int64(c == 45) | np.int64(c == 43)
        stray = (cm & lm) ^ dots ^ np.uint64(sg)  # bytes neither digit, '.' nor leading sign
        dp = np.int64(trailing_zeros(dots | end_bit))  # the '.', or n if none
        nfrac = n - dp - 1 if dots != 0 else 0
        nint = dp - sg
        neg = c == 45
        if (stray == 0 and (dots & (dots - one)) == 0 and n <= 32 and e >= _BACK
                and np.uint64(nint + nfrac - 1) < np.uint64(MAX_DIGITS)):
            if k >= 0:
                if nint == 1:
                    ip = np.uint64(_at(buf, s + sg) - 48)
                elif nint == 0:
                    ip = np.uint64(0)
                else:
                    ip = _run_value(buf, s + sg, nint)
                if nfrac <= 8:
                    fp = _top_value(_load_u64(buf, e - 8) & _at(_TOP, nfrac))
                elif nfrac <= 16:
                    fp = (_top_value(_load_u64(buf, e - 16) & _at(_TOP, nfrac - 8)) * _IP10[8]
                          + _top_value(_load_u64(buf, e - 8)))
                else:
                    fp = ((_top_value(_load_u64(buf, e - 24) & _at(_TOP, nfrac - 16))
                           * _IP10[8] + _top_value(_load_u64(buf, e - 16))) * _IP10[8]
                          + _top_value(_load_u64(buf, e - 8)))
                mant = ip * _at(_IP10, nfrac) + fp
                x = float(np.int64(mant)) / _at(pow10, nfrac)  # _value(mant, -nfrac), m = 0 too
                out[k + row] = -x if neg else x
        else:
            ok, neg, mant, exp10 = _bounded_cell(buf, s, e)
            if not ok:
                return FALLBACK, i
            if k >= 0:
                x = _value(float(np.int64(mant)), exp10, pow10, pall)
                out[k + row] = -x if neg else x
        col += 1
        if col == ncols:
            if t == delim:
                return FALLBACK, i
            col = 0
            row += 1
            s = e + 1 + crlf
            while _at(buf, s) == blank:
                s += 1 + crlf
        else:
            if t != delim:
                return FALLBACK, i
            s = e + 1
    return OK, c1


# --- two threads on one body: rows handed out in chunks -------------------------------------
# After `index_cells`, the rows are cut into chunks that the calling thread and a helper thread
# take in turn from a shared counter (``ctl[NEXT]``, an atomic add), so neither waits on the
# other: a helper that wakes late just takes fewer chunks. The threads wait for each other in
# compiled code (`wait_at_least`), not by the OS: on the VMs seen, waking a sleeping thread
# costs 0.05-0.3 ms, as much as the work shared.
NEXT, DONE, FAILED, READY = 0, 1, 2, 3  # slots of the control array `ctl` (int64)


@intrinsic
def _atomic_add(typingctx, arr, i, v):  # pragma: no cover - compiled
    """``arr[i] += v`` as one atomic step (int64 array); returns the old value."""
    sig = types.int64(arr, i, v)

    def codegen(context, builder, signature, args):
        return builder.atomic_rmw("add", _element_ptr(context, builder, signature, args),
                                  args[2], "seq_cst")

    return sig, codegen


@intrinsic
def _atomic_load(typingctx, arr, i):  # pragma: no cover - compiled
    """``arr[i]`` read with acquire ordering (int64 array), never hoisted out of a loop."""
    sig = types.int64(arr, i)

    def codegen(context, builder, signature, args):
        return builder.load_atomic(_element_ptr(context, builder, signature, args), "acquire",
                                   8)

    return sig, codegen


_X86 = platform.machine().lower() in ("x86_64", "amd64", "i386", "i686")


@intrinsic
def _spin_pause(typingctx):  # pragma: no cover - compiled
    """A spin-wait hint (x86 ``pause``: the core's other hardware thread gets its cycles)."""
    sig = types.void()

    def codegen(context, builder, signature, args):
        if _X86:
            builder.call(_llvm_function(builder, "llvm.x86.sse2.pause", ir.VoidType()), [])
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def _cycles(typingctx):  # pragma: no cover - compiled
    """The CPU's cycle counter (``llvm.readcyclecounter``: the TSC on x86; 0 where none)."""
    sig = types.uint64()

    def codegen(context, builder, signature, args):
        return builder.call(_llvm_function(builder, "llvm.readcyclecounter", ir.IntType(64)), [])

    return sig, codegen


@njit(cache=True, nogil=True)
def wait_at_least(ctl, slot, value, cycles):  # pragma: no cover - compiled
    """Spin until ``ctl[slot] >= value`` or about ``cycles`` CPU cycles have passed (at most
    ``cycles // 16`` reads where the CPU has no cycle counter); returns the last read."""
    t0 = _cycles()
    reads = cycles // 16
    v = _atomic_load(ctl, slot)
    while v < value and reads > 0 and _cycles() - t0 < np.uint64(cycles):
        _spin_pause()
        reads -= 1
        v = _atomic_load(ctl, slot)
    return v


@njit(cache=True, nogil=True)
def convert_shared(buf, crlf, delim, ncols, idx, out, rows, off, chunk_rows,  # pragma: no cover
                   ctl):
    """Take chunks of ``chunk_rows`` rows of the cells in ``idx`` off ``ctl[NEXT]`` and convert
    them (`convert_cells`, same ``out``/``rows``/``off``) until none is left; counts each
    finished chunk in ``ctl[DONE]`` and a failed one in ``ctl[FAILED]``. Several threads may
    run it on the same arguments."""
    per = chunk_rows * ncols
    while True:
        c0 = _atomic_add(ctl, NEXT, 1) * per
        if c0 >= idx.size:
            return
        c1 = min(c0 + per, idx.size)
        s = 0 if c0 == 0 else np.int64(idx[c0 - 1]) + 1 + crlf
        if _atomic_load(ctl, FAILED) == 0:
            status, _ = convert_cells(buf, s, crlf, delim, ncols, idx, c0, c1, out, rows,
                                      c0 // ncols, off)
            if status != OK:
                _atomic_add(ctl, FAILED, 1)
        _atomic_add(ctl, DONE, 1)


@njit(cache=True, nogil=True)
def step_range(t):  # pragma: no cover - compiled
    """Smallest and largest of ``t[i+1] - t[i]``, exact when every step is >= +0 (the case the
    caller accepts); otherwise the smallest returned is <= 0 or NaN, so the caller's exact path
    runs. The steps are compared as bit patterns (integers), a reduction the compiler
    vectorises, where a float min/max with NaN semantics stays one element at a time."""
    lo = np.int64(2**63 - 1)
    hi = np.int64(-(2**63))
    for i in range(t.size - 1):
        b = float_bits(t[i + 1] - t[i])
        lo = min(lo, b)
        hi = max(hi, b)
    return bits_float(lo), bits_float(hi)
