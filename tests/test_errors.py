"""pbd.errors.shorten: the value quoted in a one-line error message."""

from __future__ import annotations

import numpy as np
import pytest

from pbd.errors import shorten


@pytest.mark.parametrize("n", [0, 1, 77, 78, 79, 80, 81, 200, 20_000])
def test_shorten_cuts_long_strings_to_limit(n):
    value = "7" * n
    text = shorten(value)
    full = repr(value)
    if len(full) <= 80:
        assert text == full
    else:
        assert len(text) == 80
        assert text.endswith("…")
        assert text[:-1] == full[:79]


@pytest.mark.parametrize("limit", [2, 5, 10, 40, 120])
def test_shorten_respects_any_limit(limit):
    for value in ["y" * 500, list(range(300)), 10.0**300, b"\x00" * 400]:
        text = shorten(value, limit)
        assert len(text) <= limit
        assert "\n" not in text


def test_shorten_keeps_short_values_and_quotes_strings():
    assert shorten("x") == "'x'"
    assert shorten(-1.0) == "-1.0"
    assert shorten(3) == "3"
    assert shorten(None) == "None"
    assert shorten("a\nb") == "'a\\nb'"


def test_shorten_one_line_for_multiline_objects():
    text = shorten(np.arange(1000).reshape(100, 10))
    assert "\n" not in text
    assert len(text) == 80


def test_shorten_survives_a_failing_str():
    class Bad:
        def __str__(self):
            raise RuntimeError("boom")

    assert shorten(Bad()).startswith("<")
