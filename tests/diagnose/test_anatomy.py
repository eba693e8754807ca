"""gandi.diagnose.anatomy: success by budget from the searches' needs."""

from __future__ import annotations

from gandi.diagnose.anatomy import success_by_budget


def test_success_by_budget_counts_the_last_expansion():
    rows = success_by_budget([3, 9, None, 10], [1, 7, 8, 100], k=3)
    assert [r["successes"] for r in rows] == [1, 2, 3, 3]
