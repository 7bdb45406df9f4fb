"""``--json`` output is strict JSON: non-finite numbers become null."""

from __future__ import annotations

import json
import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from fabkit.cli.output import strict_json

_leaf = st.one_of(st.floats(), st.integers(), st.booleans(), st.none(), st.text(max_size=5))
_tree = st.recursive(
    _leaf,
    lambda kids: st.one_of(
        st.lists(kids, max_size=4), st.dictionaries(st.text(max_size=4), kids, max_size=4)
    ),
    max_leaves=20,
)


def _refuse(name: str) -> None:
    raise AssertionError(f"{name} is not JSON")


@given(_tree)
def test_any_tree_encodes_as_strict_json_and_keeps_finite_values(tree):
    text = json.dumps(strict_json(tree), allow_nan=False)
    back = json.loads(text, parse_constant=_refuse)

    def same(a, b) -> bool:
        if isinstance(a, float) and not math.isfinite(a):
            return b is None
        if isinstance(a, list):
            return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
        if isinstance(a, dict):
            return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
        return a == b

    assert same(tree, back)


def test_numpy_values_and_tuples_become_plain_json():
    data = {"a": np.array([1.0, np.nan]), "b": (np.float32(2.5), np.int64(3)), "c": np.inf}
    assert strict_json(data) == {"a": [1.0, None], "b": [2.5, 3], "c": None}
