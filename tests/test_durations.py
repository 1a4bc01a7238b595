"""Durations printed in the unit that reads best (micron_cov.durations)."""

from __future__ import annotations

import math

import pytest

from micron_cov.durations import duration_text, duration_unit


@pytest.mark.parametrize(
    "seconds, text",
    [
        (300.0, "5 min"),
        (7200.0, "2 hr"),
        (129600.0, "1.5 days"),
        (86400.0, "1 day"),
        (43200.0, "12 hr"),
        (45000.0, "12.5 hr"),
        (3600.0, "1 hr"),
        (60.0, "1 min"),
        (90.0, "1.5 min"),
        (30.0, "30 s"),
        (0.0625, "0.0625 s"),
        (0.0, "0 s"),
        (3844.0, "3844 s"),
        (260.0, "260 s"),
        (3844.5, "64.075 min"),
        (13740.5, "3.81681 hr"),
        (4.47 * 3.15576e7, "4.47 years"),
        (300.0 * (1 + 1e-12), "5 min"),
    ],
)
def test_a_duration_reads_in_its_best_unit(seconds, text):
    assert duration_text(seconds) == text


def test_an_estimate_shows_three_digits():
    assert duration_text(6490.0, digits=3) == "108 min"
    assert duration_text(1.46e6, digits=3) == "16.9 days"
    assert duration_text(119.0, digits=3) == "119 s"


def test_the_unit_of_a_column_follows_the_duration():
    assert duration_unit(300.0) == (60.0, "min")
    assert duration_unit(43200.0) == (3600.0, "hr")
    assert duration_unit(30.0) == (1.0, "s")
    assert duration_unit(5e5) == (86400.0, "days")


def test_a_value_that_is_not_finite_says_so():
    assert duration_text(math.inf) == "inf s"
