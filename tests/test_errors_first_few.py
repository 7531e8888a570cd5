"""How an error line names many things: the first five, then how many more."""

from __future__ import annotations

from uavnav.errors import first_few


def test_five_or_fewer_are_all_named() -> None:
    assert first_few([]) == ""
    assert first_few(["a"]) == "a"
    assert first_few(list("abcde")) == "a, b, c, d, e"


def test_beyond_five_the_rest_is_counted() -> None:
    assert first_few(list("abcdef")) == "a, b, c, d, e and 1 more"
    assert first_few([str(i) for i in range(10_000)], shown=2) == "0, 1 and 9998 more"
