"""The C number text (cdpr_sym.floattext) against Python's own ``repr`` and ``float``.

Formatting must give ``repr``'s text (without its trailing ``.0``) for every double, and
parsing must give ``float``'s double, bit for bit, for every plain decimal. Both are checked on
random bit patterns (every exponent, subnormals included), on values of the magnitudes of
trajectories and tensions, on decimals of 1 to 24 digits with exponents from -345 to +345
(underflow and overflow included), and on the hard cases listed here (half-way points, the
edges of the subnormal and normal ranges). The default samples are 300,000 values per check;
``CDPR_SYM_FUZZ=full`` (as .ci/run) takes 3,000,000.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from cdpr_sym import floattext as ft

FULL = os.environ.get("CDPR_SYM_FUZZ", "").strip().lower() == "full"
N = 3_000_000 if FULL else 300_000

HARD_VALUES = [
    0.0, -0.0, 5e-324, -5e-324, 1e-323, 1.5e-323, 2.2250738585072009e-308,
    2.2250738585072014e-308, 1.7976931348623157e308, -1.7976931348623157e308, 1e16, 1e15,
    9999999999999998.0, 1e17, 9007199254740992.0, 9007199254740994.0, 0.1, 0.2, 0.3, 1e-4,
    1e-5, 0.00012345, 123456789012345678.0, 3.0, 100.0, 1e22, 1e23, 5e-310, 2**-1022,
    2**-1074 * 3, 1 / 3, 2 / 3, 123.456, 1e300, 1e-300, 4.35e-5, 0.5, 2.5, 1e21, 1.0e-7,
]  # fmt: skip
HARD_TEXTS = [
    "9007199254740993", "9007199254740995", "9007199254740993.0000000000001",
    "2.2250738585072011e-308", "2.2250738585072012e-308", "4.9406564584124654e-324",
    "2.4703282292062327e-324", "2.4703282292062328e-324", "1.7976931348623158e308",
    "1.7976931348623159e308", "8.988465674311579e307", "1e23", "1e-400", "1e400", "0e999",
    "0.000000000000000000000000000001", "123456789012345678901234567890", "1" + "0" * 400,
    "0." + "0" * 340 + "1", "7.2057594037927933e16", "1.00000000000000011102230246251565",
    "1.0000000000000001110223024625156", "0.1e1", "00000.5", "+1", ".5", "5.", "1E5", "-0",
    "-0.0e-5", "1e+0", "3.141592653589793238462643383279", "4.4501477170144023e-308",
    "6.6336e-05", "135.95681855719235", "4.9089226007692216e-13",
]  # fmt: skip


def expected_text(value: float) -> str:
    text = repr(float(value))
    return text[:-2] if text.endswith(".0") else text


def random_doubles(rng: np.random.Generator, n: int) -> np.ndarray:
    """n/2 random bit patterns (finite) and n/2 values of every-day magnitudes."""
    bits = rng.integers(0, 2**64, n // 2, dtype=np.uint64, endpoint=False)
    raw = bits.view(np.float64)
    everyday = rng.standard_normal(n - n // 2) * 10.0 ** rng.integers(-25, 25, n - n // 2)
    return np.concatenate([raw[np.isfinite(raw)], everyday, np.array(HARD_VALUES)])


def random_decimals(rng: np.random.Generator, n: int) -> list[str]:
    """Decimal texts of 1-24 digits, a point anywhere (or none), exponents of -345..345."""
    digits = rng.integers(1, 25, n)
    exps = rng.integers(-345, 346, n)
    point = rng.random(n)
    use_exp, minus = rng.random(n) < 0.6, rng.random(n) < 0.3
    alphabet = np.frombuffer(b"0123456789", dtype=np.uint8)
    pool = alphabet[rng.integers(0, 10, int(digits.sum()))].tobytes().decode()
    out, at = [], 0
    for d, e, p, x, neg in zip(digits, exps, point, use_exp, minus, strict=True):
        m = pool[at : at + d]
        at += d
        k = int(p * (d + 1))
        text = m[:k] + "." + m[k:] if p < 0.8 else m
        text += f"e{e}" if x else ""
        out.append("-" + text if neg else text)
    return out


def test_format_is_repr_on_random_and_hard_doubles() -> None:
    rng = np.random.default_rng(20261216)
    values = random_doubles(rng, N)
    text = bytes(ft.format_rows([values], 0, values.size)).decode("ascii")
    lines = text.split("\n")
    assert lines[-1] == ""
    got = lines[:-1]
    assert len(got) == values.size
    bad = [(v, g) for v, g in zip(values.tolist(), got, strict=True) if g != expected_text(v)]
    assert not bad, f"{len(bad)} of {values.size} differ from repr, e.g. {bad[:5]}"


def test_format_non_finite_and_layout_edges() -> None:
    values = np.array([np.nan, np.inf, -np.inf, 1e-5, 1e-4, 1e16, 1e17, 1.5e16, 123.0, 0.001])
    got = bytes(ft.format_rows([values], 0, values.size)).decode().split()
    assert got == ["nan", "inf", "-inf", "1e-05", "0.0001", "1e+16", "1e+17", "1.5e+16", "123",
                   "0.001"]  # fmt: skip


def test_format_rows_with_a_status_column_and_a_row_range() -> None:
    t = np.array([0.0, 0.001, 0.002])
    f = np.array([[1.5, np.nan], [2.0, 3.25], [np.nan, np.nan]])
    codes = np.array([0, 1, 2], dtype=np.int8)
    names = ["optimal", "infeasible", "not-converged"]
    cols = [t, f[:, 0], f[:, 1]]
    whole = bytes(ft.format_rows(cols, 0, 3, (1, codes, names))).decode()
    assert whole == "0,optimal,1.5,nan\n0.001,infeasible,2,3.25\n0.002,not-converged,nan,nan\n"
    tail = bytes(ft.format_rows(cols, 1, 3, (3, codes, names))).decode()
    assert tail == "0.001,2,3.25,infeasible\n0.002,nan,nan,not-converged\n"
    assert bytes(ft.format_rows(cols, 2, 2)) == b""


def test_parse_is_float_on_repr_texts_random_decimals_and_hard_cases() -> None:
    rng = np.random.default_rng(7)
    texts = [expected_text(v) for v in random_doubles(rng, N // 2).tolist()]
    texts += random_decimals(rng, N // 2) + HARD_TEXTS
    buf = ("\n".join(texts) + "\n").encode()
    got = ft.parse_rows(buf, 0, 1, len(texts), slow_capacity=len(texts))
    assert got is not None
    want = np.array([float(s) for s in texts])
    differ = np.flatnonzero(got.ravel().view(np.uint64) != want.view(np.uint64))
    examples = [(texts[i], got.ravel()[i], want[i]) for i in differ[:5]]
    assert differ.size == 0, f"{differ.size} of {len(texts)} differ from float, e.g. {examples}"


def test_parse_is_float_at_every_split_of_the_eight_digit_steps() -> None:
    """The parser takes 8 fraction digits at a time while they fit in its 19: integer parts of
    0-20 digits times fractions of 1-26 digits (runs of zeros and nines, a digit that stops a
    step midway, fields that end at the buffer's end or at a comma), each as float() reads it."""
    texts = []
    for whole in (
        "",
        "0",
        "7",
        "00012",
        "123",
        "1234",
        "123456789",
        "12345678901",
        "9" * 18,
        "2" * 20,
    ):
        for frac in range(1, 27):
            for pattern in ("1234567890", "0", "9", "0000000019"):
                digits = (pattern * 3)[:frac]
                texts.append(f"{whole}.{digits}")
                texts.append(f"-{whole}.{digits}e-3")
    row = ",".join(texts).encode()
    got = ft.parse_rows(row, 0, len(texts), 1, slow_capacity=len(texts))
    assert got is not None
    want = np.array([float(t) for t in texts])
    assert np.array_equal(got.ravel().view(np.uint64), want.view(np.uint64))
    for text in texts[:: len(texts) // 40]:  # the field ends the buffer, no line break
        assert ft.parse_rows(text.encode(), 0, 1, 1)[0, 0] == float(text), text


def test_parse_rows_several_columns_line_ends_and_an_offset() -> None:
    buf = b"header\n1,2.5,-3e-2\r\n.5,5.,+7\n0,-0,1E3"
    got = ft.parse_rows(buf, buf.index(b"\n") + 1, 3, 3)
    np.testing.assert_array_equal(got, [[1, 2.5, -0.03], [0.5, 5, 7], [0, 0, 1000]])
    assert np.signbit(got[2, 1]) and not np.signbit(got[2, 0])
    assert ft.parse_rows(buf, 7, 3, 2) is None  # more lines than rows
    assert ft.parse_rows(buf, 7, 3, 4) is None  # fewer
    first = ft.parse_rows(buf, 7, 3, 1, end=buf.index(b"\n", 7) + 1)
    np.testing.assert_array_equal(first, [[1, 2.5, -0.03]])


@pytest.mark.parametrize(
    "text",
    ' 1|1 ||nan|inf|-inf|1,2|1\n\n2|"1"|1_0|0x10|1e|e5|.|-|+|1\r2|1e+|--1|1.2.3|1,|,1|١'.split("|"),
)
def test_parse_rows_returns_none_on_anything_but_plain_decimals(text: str) -> None:
    buf = (text + "\n").encode()
    rows = max(1, buf.count(b"\n"))
    assert ft.parse_rows(buf, 0, 1, rows) is None


def test_parse_rows_gives_up_when_the_slow_fields_exceed_the_capacity() -> None:
    texts = ["0." + "3" * 25] * 5  # 25 digits: each one goes to float()
    buf = ("\n".join(texts) + "\n").encode()
    assert ft.parse_rows(buf, 0, 1, 5, slow_capacity=4) is None
    got = ft.parse_rows(buf, 0, 1, 5, slow_capacity=5)
    assert got.ravel().tolist() == [float(texts[0])] * 5


def test_docstring_examples_run() -> None:
    import doctest

    result = doctest.testmod(ft)
    assert result.failed == 0 and result.attempted >= 2, result


# -- the trajectory files through the C text ----------------------------------------------


def _solved(tmp_path):  # noqa: ANN202 - (spec, trajectory, TrajectoryResult)
    from cdpr_sym import motion
    from cdpr_sym.robot import load_robot
    from cdpr_sym.tension import TensionSolver
    from cdpr_sym.tension.trajectory import read_csv, solve_trajectory

    spec = load_robot("ipanema2")
    move = motion.figure_eight(spec.home, width=6.0, height=3.0, duration=3.0, rate=100.0)
    motion.write(move, str(tmp_path / "m.csv"))
    traj = read_csv(tmp_path / "m.csv")
    res = solve_trajectory(TensionSolver(spec, method="c"), traj.t, traj.q, traj.qd, traj.qdd)
    return spec, traj, res


def test_trajectory_csv_reads_the_same_by_c_and_by_pyarrow(tmp_path, monkeypatch) -> None:
    """A figure eight of cdpr_sym.motion (CSV of shortest reprs) and the same with 25-digit
    values and CRLF line ends: the C parser and the pyarrow reader give the same arrays, bit
    for bit, and the same as float() on each cell."""
    from cdpr_sym.tension.trajectory import read_csv

    _, traj, _ = _solved(tmp_path)
    lines = (tmp_path / "m.csv").read_text().splitlines()
    long = [lines[0]] + [",".join(f"{float(v):.24g}" for v in ln.split(",")) for ln in lines[1:]]
    (tmp_path / "long.csv").write_bytes(("\r\n".join(long) + "\r\n").encode())
    for name in ["m.csv", "long.csv"]:
        fast = read_csv(tmp_path / name)
        with monkeypatch.context() as patch:
            patch.setattr(ft, "available", lambda: False)
            slow = read_csv(tmp_path / name)
        for field in ["t", "q", "qd", "qdd", "lines"]:
            a, b = getattr(fast, field), getattr(slow, field)
            assert a.shape == b.shape and np.array_equal(a.view(np.uint64), b.view(np.uint64))
        rows = (tmp_path / name).read_text().splitlines()[1:]
        cells = np.array([[float(v) for v in row.split(",")] for row in rows])
        np.testing.assert_array_equal(fast.q, cells[:, 1:7])
    assert np.array_equal(read_csv(tmp_path / "long.csv").q, traj.q)  # 24 digits: the same


def test_tension_csv_by_c_is_repr_text_and_reads_back_as_pyarrow_writes_it(
    tmp_path, monkeypatch
) -> None:
    """write_tensions' C formatter: every cell is repr's text (no trailing .0; nan where not
    optimal), and the file reads back to the same statuses and bit-identical numbers as the
    file pyarrow writes (the writer without a C compiler)."""
    import csv

    from cdpr_sym.tension.problem import STATUS_NAMES
    from cdpr_sym.tension.trajectory import write_tensions

    _, _, res = _solved(tmp_path)
    status = np.asarray(res.result.status)
    assert {0, 1} <= set(status.tolist())  # optimal and infeasible rows both written
    write_tensions(tmp_path / "c.csv", res.t, res.result)
    with monkeypatch.context() as patch:
        patch.setattr(ft, "available", lambda: False)
        write_tensions(tmp_path / "p.csv", res.t, res.result)
    c_rows = list(csv.reader((tmp_path / "c.csv").open()))
    p_rows = list(csv.reader((tmp_path / "p.csv").open()))
    header = ["t", "status"] + [f"f{i}" for i in range(1, 9)] + ["residual"]
    assert c_rows[0] == p_rows[0] == header
    assert len(c_rows) == len(p_rows) == res.t.size + 1
    numbers = np.column_stack([res.t, res.result.tensions, res.result.residual])
    for k, (a, b) in enumerate(zip(c_rows[1:], p_rows[1:], strict=True)):
        assert a[1] == b[1] == STATUS_NAMES[status[k]]
        want = [expected_text(v) for v in numbers[k]]
        assert [a[0]] + a[2:] == want
        got = np.array([float(v) for v in [b[0]] + b[2:]])
        assert np.array_equal(got, numbers[k], equal_nan=True)


def test_parse_rows_into_strided_columns_with_bounds() -> None:
    """Each column into its own strided array (the columns of a (rows, 2) array, reversed);
    a value beyond its column's bound, parsed fast or by float(), gives None."""
    buf = b"1,2\n3,4.000000000000000000000001\n"
    target = np.zeros((2, 2))
    got = ft.parse_rows(buf, 0, 2, 2, out=[target[:, 1], target[:, 0]], bounds=[10.0, 5.0])
    assert isinstance(got, list)
    np.testing.assert_array_equal(target, [[2, 1], [4, 3]])
    assert ft.parse_rows(buf, 0, 2, 2, bounds=[10.0, 3.5]) is None  # 4.00..01 (slow) > 3.5
    assert ft.parse_rows(buf, 0, 2, 2, bounds=[2.5, 5.0]) is None  # 3 (fast) > 2.5
    assert ft.parse_rows(b"1e400\n", 0, 1, 1, bounds=[1e300]) is None  # inf
    with pytest.raises(ValueError, match="writable"):
        ft.parse_rows(buf, 0, 2, 2, out=[np.zeros(2), np.zeros(3)])
