"""McNemar's exact test: the two-sided binomial test of the discordant pairs."""

from __future__ import annotations

import math
from fractions import Fraction

import pytest

from harness.metrics import mcnemar_exact


def test_the_worked_example_of_a_diagnostic_comparison() -> None:
    # Two tests on the same 161 patients (Wikipedia's McNemar example): 59 positive on both, 6
    # positive on the first only, 16 on the second only, 80 on neither. The chi-squared statistic
    # (6 - 16)^2 / 22 = 4.55 gives p = 0.033; the exact test: 2 P(X <= 6), X ~ Binomial(22, 1/2).
    exact = Fraction(2 * sum(math.comb(22, i) for i in range(7)), 2**22)
    assert exact == Fraction(13757, 262144)
    assert mcnemar_exact(6, 16) == pytest.approx(float(exact), rel=1e-12)
    assert round(mcnemar_exact(6, 16), 4) == 0.0525  # the exact test is more cautious than 0.033


@pytest.mark.parametrize(("b", "c", "p"), [
    (1, 9, 22 / 1024),          # 2 (1 + 10) / 2^10
    (0, 6, 2 / 64),             # all six discordant pairs one way
    (2, 12, 2 * (1 + 14 + 91) / 2**14),
    (5, 5, 1.0),                # balanced: no evidence either way
    (0, 0, 1.0),                # no discordant pair
    (0, 1, 1.0),                # 2 x 1/2, capped at 1
])
def test_small_counts_by_hand(b: int, c: int, p: float) -> None:
    assert mcnemar_exact(b, c) == pytest.approx(p, rel=1e-12)
    assert mcnemar_exact(c, b) == mcnemar_exact(b, c)  # two-sided


def test_negative_counts_are_refused() -> None:
    with pytest.raises(ValueError, match="non-negative"):
        mcnemar_exact(-1, 3)
