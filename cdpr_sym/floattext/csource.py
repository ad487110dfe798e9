"""The C source of the number text library (:mod:`cdpr_sym.floattext`), with its tables.

Formatting (``ft_format_rows``): each double in its shortest round-trip form, the digits of
Python's ``repr`` (the shortest decimal that reads back as the same double; of two such, the
one nearer to it), by Schubfach (R. Giulietti, "The Schubfach way to render doubles", 2020: the
interval of decimals that round to v, computed with the 126-bit g(k) of
:func:`cdpr_sym.floattext.tables.g_table` rounded to odd). Layout as ``repr`` without its
trailing ``.0``: fixed notation when the decimal point falls 4 places before the first digit up
to 16 places after it, else ``d.ddde-XX`` / ``d.ddde+XX``; ``nan``, ``inf``, ``-inf``, ``-0``.

Parsing (``ft_parse_rows``): plain decimals ``[+-]digits[.digits][(e|E)[+-]digits]`` (a side
of the point may be empty, not both), correctly rounded, by the Eisel-Lemire step (D. Lemire,
"Number parsing at a gigabyte per second", 2021): the first 19 significant digits w, times the
128-bit truncation of 5^q (:func:`cdpr_sym.floattext.tables.pow5_table`). Truncating the table
and the product puts the exact value in [A, A + 2) units of the product's last kept bit, so the
rounding is decided unless the bits below the rounding bit are within 2 of the half-way point;
those fields, more than 19 significant digits, and results outside the normal range, are
returned as *slow* fields that the caller converts with Python's ``float``. Each column may go
to its own strided array and be checked against a bound on its magnitude. Any other text
(spaces, quotes, ``nan``, an empty field, a wrong field count) stops the parse: the caller
then uses its general reader.
"""

from __future__ import annotations

from cdpr_sym.floattext.tables import K_MAX, K_MIN, Q5_MAX, Q5_MIN, g_table, pow5_table

#: Bytes a status name may take in the formatter's name table.
STATUS_STRIDE = 16
#: Bytes of one formatted double at most (``-2.2250738585072014e-308``) plus its comma.
DOUBLE_BYTES = 25
#: Bytes of room the formatter needs past its text (it copies each number in one 32-byte move).
SLACK = 48

CODE = r"""
#include <stdint.h>
#include <string.h>

typedef unsigned __int128 u128;

/* ---- formatting: Schubfach ---------------------------------------------------------- */

#define FT_C_MIN (1ULL << 52)
#define FT_Q_MIN (-1074)

static inline int ft_flog10pow2(int e) { return (int)(((int64_t)e * 661971961083LL) >> 41); }
static inline int ft_flog10threequarterspow2(int e) {
  return (int)(((int64_t)e * 661971961083LL - 274743187321LL) >> 41);
}
static inline int ft_flog2pow10(int e) { return (int)(((int64_t)e * 913124641741LL) >> 38); }

/* cp g 2^-127 rounded to odd as in section 9.9 of the paper, g = g1 2^63 + g0: the low 64
   bits of g0 cp are dropped (g's own excess of < 1 lands there) */
static inline uint64_t ft_rop(uint64_t g1, uint64_t g0, uint64_t cp) {
  uint64_t x1 = (uint64_t)(((u128)g0 * cp) >> 64);
  u128 y = (u128)g1 * cp;
  uint64_t z = ((uint64_t)y >> 1) + x1;
  uint64_t vbp = (uint64_t)(y >> 64) + (z >> 63);
  return vbp | (((z & 0x7FFFFFFFFFFFFFFFULL) + 0x7FFFFFFFFFFFFFFFULL) >> 63);
}

/* the shortest decimal f 10^e of c 2^q (c 10^-dk 2^q for tiny subnormals) */
static uint64_t ft_shortest(int q, uint64_t c, int dk, int *e10) {
  uint64_t out = c & 1, cb = c << 2, cbr = cb + 2, cbl;
  int k;
  if (c != FT_C_MIN || q == FT_Q_MIN) {
    cbl = cb - 2;
    k = ft_flog10pow2(q);
  } else {
    cbl = cb - 1;
    k = ft_flog10threequarterspow2(q);
  }
  int h = q + ft_flog2pow10(-k) + 2;
  uint64_t g1 = FT_G[2 * (k - FT_K_MIN)], g0 = FT_G[2 * (k - FT_K_MIN) + 1];
  uint64_t vb = ft_rop(g1, g0, cb << h);
  uint64_t vbl = ft_rop(g1, g0, cbl << h);
  uint64_t vbr = ft_rop(g1, g0, cbr << h);
  uint64_t s = vb >> 2;
  if (s >= 100) {
    uint64_t sp10 = 10 * (s / 10), tp10 = sp10 + 10;
    int upin = vbl + out <= sp10 << 2, wpin = (tp10 << 2) + out <= vbr;
    if (upin != wpin) {
      *e10 = k;
      return upin ? sp10 : tp10;
    }
  }
  uint64_t t = s + 1;
  int uin = vbl + out <= s << 2, win = (t << 2) + out <= vbr;
  *e10 = k + dk;
  if (uin != win) return uin ? s : t;
  int64_t cmp = (int64_t)(vb - ((s + t) << 1));
  return (cmp < 0 || (cmp == 0 && (s & 1) == 0)) ? s : t;
}

static const char FT_PAIRS[201] =
  "00010203040506070809101112131415161718192021222324252627282930313233343536373839"
  "40414243444546474849505152535455565758596061626364656667686970717273747576777879"
  "8081828384858687888990919293949596979899";

static const uint64_t FT_P10[20] = {
  1ULL, 10ULL, 100ULL, 1000ULL, 10000ULL, 100000ULL, 1000000ULL, 10000000ULL, 100000000ULL,
  1000000000ULL, 10000000000ULL, 100000000000ULL, 1000000000000ULL, 10000000000000ULL,
  100000000000000ULL, 1000000000000000ULL, 10000000000000000ULL, 100000000000000000ULL,
  1000000000000000000ULL, 10000000000000000000ULL};

/* the last n (<= 8) decimal digits of x (with leading zeros) at r .. r + n - 1 */
static inline void ft_digits8(char *r, uint32_t x, int n) {
  r += n;
  for (; n >= 2; n -= 2) { uint32_t y = x % 100; x /= 100; r -= 2; memcpy(r, FT_PAIRS + 2 * y, 2); }
  if (n) r[-1] = (char)('0' + x % 10);
}

/* the last n (<= 20) decimal digits of f at r .. r + n - 1: in parts of 8 digits, which do not
   wait on each other */
static inline void ft_digits(char *r, uint64_t f, int n) {
  if (n > 16) {
    ft_digits8(r + n - 8, (uint32_t)(f % 100000000), 8);
    f /= 100000000;
    ft_digits8(r + n - 16, (uint32_t)(f % 100000000), 8);
    ft_digits8(r, (uint32_t)(f / 100000000), n - 16);
  } else if (n > 8) {
    ft_digits8(r + n - 8, (uint32_t)(f % 100000000), 8);
    ft_digits8(r, (uint32_t)(f / 100000000), n - 8);
  } else {
    ft_digits8(r, (uint32_t)f, n);
  }
}

/* f 10^e laid out as repr without its trailing ".0", written straight into p (which has SLACK
   bytes of room past the text: zeros are put down in fixed-size moves) */
static char *ft_layout(char *p, uint64_t f, int e) {
  while (f % 10 == 0) { f /= 10; e++; }
  int t = ((64 - __builtin_clzll(f)) * 1233) >> 12;
  int n = t + 1 - (f < FT_P10[t]), decpt = n + e;
  if (decpt > -4 && decpt <= 16) {
    if (decpt <= 0) {
      memcpy(p, "0.000000", 8);
      ft_digits(p + 2 - decpt, f, n);
      return p + 2 - decpt + n;
    }
    if (decpt < n) {
      uint64_t scale = FT_P10[n - decpt];
      ft_digits(p, f / scale, decpt);
      p[decpt] = '.';
      ft_digits(p + decpt + 1, f % scale, n - decpt);
      return p + n + 1;
    }
    memcpy(p + n, "0000000000000000", 16);
    ft_digits(p, f, n);
    return p + decpt;
  }
  uint64_t scale = FT_P10[n - 1];
  *p++ = (char)('0' + f / scale);
  if (n > 1) {
    *p++ = '.';
    ft_digits(p, f % scale, n - 1);
    p += n - 1;
  }
  int x = decpt - 1;
  memcpy(p, x < 0 ? "e-" : "e+", 2);
  p += 2;
  if (x < 0) x = -x;
  if (x >= 100) { *p++ = (char)('0' + x / 100); x %= 100; }
  memcpy(p, FT_PAIRS + 2 * x, 2);
  return p + 2;
}

char *ft_double(char *p, double v) {
  uint64_t bits;
  memcpy(&bits, &v, 8);
  uint64_t t = bits & (FT_C_MIN - 1);
  int bq = (int)(bits >> 52) & 0x7FF;
  if (bq == 0x7FF) {
    if (t) { memcpy(p, "nan", 3); return p + 3; }
    if (bits >> 63) *p++ = '-';
    memcpy(p, "inf", 3); return p + 3;
  }
  if (bits >> 63) *p++ = '-';
  uint64_t f;
  int e = 0;
  if (bq != 0) {
    int mq = -FT_Q_MIN + 1 - bq;
    uint64_t c = FT_C_MIN | t;
    if (0 < mq && mq < 53 && ((c >> mq) << mq) == c) f = c >> mq;
    else f = ft_shortest(-mq, c, 0, &e);
  } else if (t) {
    /* the two smallest subnormals, where Schubfach needs its 10 c form (section 8.4 of the
       paper, which gives two digits), take the one digit that also reads back */
    if (t == 1) { f = 5; e = -324; }
    else if (t == 2) { f = 1; e = -323; }
    else f = ft_shortest(FT_Q_MIN, t, 0, &e);
  } else {
    *p++ = '0'; return p;
  }
  return ft_layout(p, f, e);
}

/* Rows a..b-1 of ncols double columns as CSV lines, the status name of codes[i] as field
   number scol (none when scol < 0); names: FT_STRIDE bytes a name, name_len its length.
   Returns the bytes written to out. */
int64_t ft_format_rows(int64_t a, int64_t b, int ncols, const double *const *cols, int scol,
                       const int8_t *codes, const char *names, const int32_t *name_len,
                       char *out) {
  char *p = out;
  for (int64_t i = a; i < b; i++) {
    int field = 0;
    for (int j = 0; j < ncols; j++, field++) {
      if (field == scol) {
        int c = codes[i];
        memcpy(p, names + FT_STRIDE * c, (size_t)name_len[c]);
        p += name_len[c];
        *p++ = ',';
        field++;
      }
      p = ft_double(p, cols[j][i]);
      *p++ = ',';
    }
    if (field == scol) {
      int c = codes[i];
      memcpy(p, names + FT_STRIDE * c, (size_t)name_len[c]);
      p += name_len[c];
      *p++ = ',';
    }
    p[-1] = '\n';
  }
  return (int64_t)(p - out);
}

/* ---- parsing: Eisel-Lemire ---------------------------------------------------------- */

#define FT_OK 0
#define FT_SLOW 1

/* Eight digits at once (SWAR, as in Lemire's "Number parsing at a gigabyte per second"): whether
   the 8 bytes of v, loaded little-endian, are all ASCII digits, and their value. */
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
#define FT_SWAR 1
static inline int ft_eight_digits(uint64_t v) {
  return ((v & 0xF0F0F0F0F0F0F0F0ULL) |
          (((v + 0x0606060606060606ULL) & 0xF0F0F0F0F0F0F0F0ULL) >> 4)) == 0x3333333333333333ULL;
}
static inline uint64_t ft_eight_value(uint64_t v) {
  v -= 0x3030303030303030ULL;
  v = (v * 10) + (v >> 8); /* pairs of digits in bytes 0, 2, 4, 6 */
  v = (((v & 0x000000FF000000FFULL) * (100 + (1000000ULL << 32))) +
       (((v >> 16) & 0x000000FF000000FFULL) * (1 + (10000ULL << 32)))) >> 32;
  return v & 0xFFFFFFFFULL;
}
#else
#define FT_SWAR 0
#endif

/* Parse a plain decimal from p (not past end); the stop in *stop, the value in *out.
   Returns FT_OK, FT_SLOW (plain, for the caller's float()), or -1 (not a plain decimal). */
static int ft_parse(const char *p, const char *end, const char **stop, double *out) {
  int neg = 0, any = 0, many = 0, nd = 0;
  uint64_t w = 0;
  int64_t q = 0;
  if (p < end && (*p == '-' || *p == '+')) { neg = *p == '-'; p++; }
  while (p < end && *p == '0') { p++; any = 1; }
  while (p < end && (unsigned)(*p - '0') < 10) {
    if (nd < 19) { w = 10 * w + (uint64_t)(*p - '0'); nd++; } else { many = 1; q++; }
    p++; any = 1;
  }
  if (p < end && *p == '.') {
    p++;
    if (nd == 0) while (p < end && *p == '0') { p++; q--; any = 1; }
#if FT_SWAR
    while (nd <= 11 && end - p >= 8) { /* 8 more digits still fit in the 19 of w */
      uint64_t v;
      memcpy(&v, p, 8);
      if (!ft_eight_digits(v)) break;
      w = 100000000ULL * w + ft_eight_value(v);
      nd += 8; q -= 8; p += 8; any = 1;
    }
#endif
    while (p < end && (unsigned)(*p - '0') < 10) {
      if (nd < 19) { w = 10 * w + (uint64_t)(*p - '0'); nd++; q--; } else many = 1;
      p++; any = 1;
    }
  }
  if (!any) return -1;
  if (p < end && (*p == 'e' || *p == 'E')) {
    p++;
    int eneg = 0;
    if (p < end && (*p == '-' || *p == '+')) { eneg = *p == '-'; p++; }
    if (p == end || (unsigned)(*p - '0') >= 10) return -1;
    int64_t x = 0;
    while (p < end && (unsigned)(*p - '0') < 10) { if (x < 1000000) x = 10 * x + (*p - '0'); p++; }
    q += eneg ? -x : x;
  }
  *stop = p;
  if (many) return FT_SLOW;
  if (w == 0) { *out = neg ? -0.0 : 0.0; return FT_OK; }
  if (q < FT_Q5_MIN || q > FT_Q5_MAX) return FT_SLOW;
  int lz = __builtin_clzll(w), idx = (int)(q - FT_Q5_MIN);
  uint64_t wn = w << lz;
  u128 top = (u128)wn * FT_P5[2 * idx] + (((u128)wn * FT_P5[2 * idx + 1]) >> 64);
  uint64_t high = (uint64_t)(top >> 64), low = (uint64_t)top;
  int shift = 9 + (int)(high >> 63);
  uint64_t m54 = high >> shift, round = m54 & 1;
  u128 rest = ((u128)(high & ((1ULL << shift) - 1)) << 64) | low;
  u128 rmax = ((u128)1 << (shift + 64)) - 1;
  if (round ? rest <= 2 : rest >= rmax - 2) return FT_SLOW;  /* within the error of half-way */
  uint64_t m = (m54 >> 1) + round;
  int e2 = shift + 129 + (int)q + FT_P5E[idx] - lz;
  if (m == (1ULL << 53)) { m >>= 1; e2++; }
  int biased = e2 + 52 + 1023;
  if (biased <= 0 || biased >= 2047) return FT_SLOW;
  uint64_t bits = ((uint64_t)neg << 63) | ((uint64_t)biased << 52) | (m & (FT_C_MIN - 1));
  memcpy(out, &bits, 8);
  return FT_OK;
}

/* Parse at most max_rows lines of ncols comma-separated plain decimals from buf[0:len]: field
   j of row i into dest[j][i * stride[j]]. Lines end in \n or \r\n (the last one may end the
   buffer). bound (or NULL): field j must have |value| <= bound[j]. Slow fields: (start, stop,
   row * ncols + j) triples into slow, at most slow_cap; their count in *nslow (their bounds
   are the caller's to check). Returns the rows read, -1 on text that is not such a line, -2
   when slow is full, -3 on a value beyond its bound. */
int64_t ft_parse_rows(const char *buf, int64_t len, int ncols, int64_t max_rows,
                      double *const *dest, const int64_t *stride, const double *bound,
                      int64_t *slow, int64_t slow_cap, int64_t *nslow) {
  const char *p = buf, *end = buf + len;
  int64_t row = 0, ns = 0;
  while (p < end) {
    if (row >= max_rows) return -1;
    for (int j = 0; j < ncols; j++) {
      const char *stop = p;
      double v = 0.0;
      int r = ft_parse(p, end, &stop, &v);
      if (r < 0) return -1;
      if (r == FT_SLOW) {
        if (ns >= slow_cap) return -2;
        slow[3 * ns] = (int64_t)(p - buf);
        slow[3 * ns + 1] = (int64_t)(stop - buf);
        slow[3 * ns + 2] = row * ncols + j;
        ns++;
      } else if (bound && !((v < 0 ? -v : v) <= bound[j])) {
        return -3;
      }
      dest[j][row * stride[j]] = v;
      p = stop;
      if (j + 1 < ncols) {
        if (p == end || *p != ',') return -1;
        p++;
      } else if (p < end) {
        if (*p == '\r') { p++; if (p == end || *p != '\n') return -1; }
        else if (*p != '\n') return -1;
        p++;
      }
    }
    row++;
  }
  *nslow = ns;
  return row;
}
"""


def _rows(values: list[int], per_line: int = 4) -> str:
    items = [f"0x{v:016x}ULL" for v in values]
    return ",\n".join(
        "  " + ", ".join(items[i : i + per_line]) for i in range(0, len(items), per_line)
    )


def generate_source() -> str:
    """The library's C source: the tables as constants, then :data:`CODE`."""
    g = [v for pair in g_table() for v in pair]
    p5 = pow5_table()
    words = [v for hi, lo, _ in p5 for v in (hi, lo)]
    exps = ", ".join(str(e) for _, _, e in p5)
    head = (
        "/* Number text of cdpr-sym (cdpr_sym/floattext): shortest round-trip formatting and\n"
        "   correctly rounded parsing of doubles. Generated by cdpr_sym/floattext/csource.py. */\n"
        "#include <stdint.h>\n"
        f"#define FT_K_MIN ({K_MIN})\n#define FT_Q5_MIN ({Q5_MIN})\n#define FT_Q5_MAX ({Q5_MAX})\n"
        f"#define FT_STRIDE {STATUS_STRIDE}\n"
        f"static const uint64_t FT_G[{len(g)}] = {{\n{_rows(g)}\n}};\n"
        f"static const uint64_t FT_P5[{len(words)}] = {{\n{_rows(words)}\n}};\n"
        f"static const int16_t FT_P5E[{len(p5)}] = {{{exps}}};\n"
    )
    assert K_MAX - K_MIN + 1 == len(g) // 2
    assert Q5_MAX - Q5_MIN + 1 == len(p5)
    return head + CODE
