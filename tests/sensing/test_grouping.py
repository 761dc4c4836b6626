"""Per-key selections against numpy's stable sorts."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from preshape.sensing.grouping import first_per_key, least_per_key, stable_order

_KEYS = st.lists(st.integers(-5, 5), min_size=0, max_size=60)


@settings(deadline=None, derandomize=True, max_examples=40)
@given(_KEYS)
def test_stable_order_is_numpys_stable_argsort(keys: list[int]) -> None:
    key = np.array(keys, dtype=np.int64)
    np.testing.assert_array_equal(stable_order(key), np.argsort(key, kind="stable"))


def test_stable_order_of_keys_too_far_apart_for_one_sort_is_still_stable() -> None:
    key = np.array([2**61, -(2**61), 2**61, 0, -(2**61)], dtype=np.int64)
    np.testing.assert_array_equal(stable_order(key), [1, 4, 3, 0, 2])


@settings(deadline=None, derandomize=True, max_examples=40)
@given(_KEYS)
def test_first_per_key_is_uniques_first_index(keys: list[int]) -> None:
    key = np.array(keys, dtype=np.int64)
    _, first = np.unique(key, return_index=True)
    np.testing.assert_array_equal(first_per_key(key), first)


@settings(deadline=None, derandomize=True, max_examples=40)
@given(_KEYS, st.data())
def test_least_per_key_is_the_first_of_a_lexsort_of_value_within_key(
    keys: list[int], data: st.DataObject
) -> None:
    key = np.array(keys, dtype=np.int64)
    # Few distinct values, so that ties within a key are common.
    value = np.array(
        data.draw(
            st.lists(st.sampled_from([0.0, 0.5, 1.0, 2.5]), min_size=len(key), max_size=len(key))
        )
    )
    order = np.lexsort((value, key))
    start = np.ones(len(order), dtype=bool)
    start[1:] = key[order][1:] != key[order][:-1]
    np.testing.assert_array_equal(least_per_key(key, value), order[start])
