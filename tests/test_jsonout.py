"""The JSON output rules (cdpr_sym.jsonout): exact round trip, noise, -0.0, NaN, layout."""

from __future__ import annotations

import json

import numpy as np

from cdpr_sym.jsonout import NOISE, dumps, error_document, to_jsonable


def test_floats_round_trip_exactly_and_rows_stay_on_one_line() -> None:
    rng = np.random.default_rng(0)
    m = rng.normal(size=(6, 6)) * 10.0 ** rng.integers(-3, 4, size=(6, 6))
    text = dumps({"robot": "x", "M": m, "v": m[0]})
    back = json.loads(text)
    np.testing.assert_array_equal(np.array(back["M"]), m)  # bit for bit: shortest repr
    lines = text.splitlines()
    assert len(lines) == 1 + 1 + 1 + 6 + 1 + 1 + 1  # {, robot, M: [, 6 rows, ], v, }
    assert sum(line.count("[") for line in lines) == 1 + 6 + 1


def test_noise_is_relative_to_each_array_and_only_where_asked() -> None:
    doc = to_jsonable(
        {
            "a": np.array([1.0, 0.5 * NOISE, -0.0, 2 * NOISE]),
            "b": np.array([1e-13, 2e-13]),  # a small array is not noise: its own scale
            "s": 3.9968e-13,  # scalars are results: kept
        },
        noise=True,
    )
    assert doc["a"] == [1.0, 0.0, 0.0, 2 * NOISE]
    assert doc["b"] == [1e-13, 2e-13]
    assert doc["s"] == 3.9968e-13
    # without noise removal (the default) a badly scaled matrix keeps its small entries
    kept = json.loads(dumps({"P": np.array([[1e10, 1e-6], [1e-6, 1e-15]])}))
    assert kept["P"] == [[1e10, 1e-6], [1e-6, 1e-15]]
    cleaned = json.loads(dumps({"R": np.array([1.0, 6.1e-17])}, clean={"R"}))
    assert cleaned["R"] == [1.0, 0.0]
    assert str(to_jsonable(np.array([-0.0, 1.0]))[0]) == "0.0"
    assert str(to_jsonable(-0.0)) == "0.0"


def test_non_finite_become_null_and_integers_stay_integers() -> None:
    doc = to_jsonable({"x": np.array([np.nan, 1.0, np.inf]), "n": np.int64(3), "b": np.bool_(True)})
    assert doc == {"x": [None, 1.0, None], "n": 3, "b": True}
    assert type(doc["n"]) is int
    json.dumps(doc, allow_nan=False)


def test_error_document() -> None:
    assert error_document(2, "robot.toml: mass: expected a number > 0", "show") == {
        "status": "error",
        "exit": 2,
        "message": "robot.toml: mass: expected a number > 0",
        "command": "show",
    }
