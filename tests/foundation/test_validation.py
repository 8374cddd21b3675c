"""The messages of the public boundary describe any value without failing."""

from __future__ import annotations

import numpy as np
import pytest

from ctxmem._validation import check_int, describe, must
from ctxmem.exceptions import ValidationError


def test_a_huge_integer_is_described_by_its_size() -> None:
    huge = 10**5000  # repr() of this raises ValueError past Python's digit limit
    assert describe(huge) == "an integer of about 5,001 digits"
    with pytest.raises(ValidationError, match="about 5,001 digits"):
        check_int(huge, "weeks", "the scenario", low=1, high=520)


def test_an_object_whose_repr_fails_is_described_by_its_type() -> None:
    class Broken:
        def __repr__(self) -> str:
            raise RuntimeError("no")

    assert describe(Broken()) == "an object of type Broken"


def test_long_values_are_shortened_and_arrays_summarised() -> None:
    assert describe("x" * 200).endswith("...") and len(describe("x" * 200)) == 80
    assert describe(np.zeros((2, 3))) == "an array of shape (2, 3) and dtype float64"
    assert must("day", "f", "an integer", -1) == (
        "The 'day' parameter of f must be an integer. Got -1 instead."
    )
