"""The constant tables of the C number text code, computed exactly with Python integers.

* :func:`pow5_table`: for each decimal exponent q in ``[Q5_MIN, Q5_MAX]`` the 128-bit
  truncation T of 5^q scaled into [2^127, 2^128), and E with 5^q = (T + delta) 2^E,
  0 <= delta < 1: the parser's Eisel-Lemire step (Lemire, "Number parsing at a gigabyte per
  second", Software: Practice and Experience 51(8), 2021). Truncation makes the error one-sided,
  which the parser's fallback test relies on (see :mod:`cdpr_sym.floattext.csource`).
* :func:`g_table`: Schubfach's g(k) = floor(10^-k 2^-r) + 1, r = floor(log2 10^-k) - 125, for
  k in ``[K_MIN, K_MAX]``, split into g1 = g >> 63 and g0 = g mod 2^63 (R. Giulietti, "The
  Schubfach way to render doubles", 2020, section 9).
* :func:`check_log_formulas`: the multiply-and-shift forms of floor(e log10 2),
  floor(e log10(3/4 2)) and floor(e log2 10) that the formatter uses, checked against exact
  integer arithmetic over the exponents it meets.
"""

from __future__ import annotations

Q5_MIN, Q5_MAX = -342, 308
K_MIN, K_MAX = -324, 292

#: floor(e log10 2) = (e * LOG10_2) >> 41, floor(log10(3/4 2^e)) = (e * LOG10_2 + LOG10_34)
#: >> 41, floor(e log2 10) = (e * LOG2_10) >> 38 (arithmetic shifts).
LOG10_2, LOG10_34, LOG2_10 = 661_971_961_083, -274_743_187_321, 913_124_641_741


def pow5_table() -> list[tuple[int, int, int]]:
    """(high 64 bits, low 64 bits, E) of 5^q for q = Q5_MIN..Q5_MAX (see the module
    docstring)."""
    rows = []
    for q in range(Q5_MIN, Q5_MAX + 1):
        if q >= 0:
            p = 5**q
            b = p.bit_length()
            t, e = (p << (128 - b), b - 128) if b <= 128 else (p >> (b - 128), b - 128)
        else:
            p = 5**-q
            shift = 127 + p.bit_length()
            t, e = (1 << shift) // p, -shift
        assert 1 << 127 <= t < 1 << 128
        rows.append((t >> 64, t & (2**64 - 1), e))
    return rows


def floor_log2_pow10(e: int) -> int:
    """floor(log2 10^e), exactly."""
    if e >= 0:
        return (10**e).bit_length() - 1
    d = 10**-e
    r = -d.bit_length()  # 2^r < 10^e < 2^(r+1) since 10^-e is not a power of 2
    return r


def g_table() -> list[tuple[int, int]]:
    """(g1, g0) of Schubfach's g(k) for k = K_MIN..K_MAX (see the module docstring)."""
    rows = []
    for k in range(K_MIN, K_MAX + 1):
        r = floor_log2_pow10(-k) - 125
        # floor(10^-k 2^-r): numerator / denominator of the exact rational
        num, den = 1, 1
        if -k >= 0:
            num *= 10**-k
        else:
            den *= 10**k
        if r >= 0:
            den <<= r
        else:
            num <<= -r
        g = num // den + 1
        assert 1 << 125 <= g < 1 << 126
        rows.append((g >> 63, g & (2**63 - 1)))
    return rows


def _floor_log10_pow2(e: int, three_quarters: bool = False) -> int:
    """floor(log10(2^e)) or floor(log10(3/4 2^e)), exactly."""
    num, den = (3, 4) if three_quarters else (1, 1)
    if e >= 0:
        num <<= e
    else:
        den <<= -e
    # largest k with 10^k <= num / den
    k = len(str(num // den)) - 1 if num >= den else -len(str(den // num))
    while 10 ** (k + 1) * den <= num if k + 1 >= 0 else num * 10 ** -(k + 1) >= den:
        k += 1
    while not (10**k * den <= num if k >= 0 else num * 10**-k >= den):
        k -= 1
    return k


def check_log_formulas() -> None:
    """Assert the multiply-and-shift forms against exact arithmetic (binary exponents
    -1100..1100, decimal -350..350)."""
    for e in range(-1100, 1101):
        assert (e * LOG10_2) >> 41 == _floor_log10_pow2(e), e
        assert (e * LOG10_2 + LOG10_34) >> 41 == _floor_log10_pow2(e, True), e
    for e in range(-350, 351):
        assert (e * LOG2_10) >> 38 == floor_log2_pow10(e), e
