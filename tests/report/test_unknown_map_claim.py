"""The check on the map never seen: the best learned row against D* Lite, with the margin the
issue asks (≥ 5 points of success, or ≥ 5 % fewer steps over the oracle's at no lower success),
said either way with the numbers."""

from __future__ import annotations

from uavnav.records.summary_file import Interval, MeanEstimate, UnknownMapRow
from uavnav.report.paper_claims import UNKNOWN_MAP_CLAIM, unknown_map_claims


def _est(mean: float | None) -> MeanEstimate:
    return MeanEstimate(values=(mean,), mean=Interval(mean, mean, mean, 0 if mean is None else 1))


def _row(success: float, steps: float | None, collisions: float = 0.0, learned: bool = True):
    return UnknownMapRow(
        learned=learned,
        seeds=(0,),
        outcomes=("goal",),
        success=_est(success),
        steps_over_oracle=_est(steps),
        collisions=_est(collisions),
        replans=_est(0.0),
        decision_ms_mean=1.0,
        decision_ms_max=2.0,
    )


def _check(**rows: UnknownMapRow):
    (claim,) = unknown_map_claims({k.replace("_", "-"): v for k, v in rows.items()})
    assert claim.claim == UNKNOWN_MAP_CLAIM
    return claim


def test_three_points_more_does_not_beat_d_star_lite() -> None:
    c = _check(proposed=_row(0.50, 1.22), dstar_lite=_row(0.47, 1.19, 0.23, learned=False))
    assert c.verdict == "disagrees"
    assert "+3 points of success, +3 % steps" in c.text and "D* Lite is not beaten" in c.text


def test_the_best_learned_row_is_the_one_compared() -> None:
    c = _check(
        dqn=_row(0.10, 2.0),
        proposed_plus=_row(0.60, 1.30),
        dstar_lite=_row(0.47, 1.19, learned=False),
    )
    assert c.verdict == "agrees" and c.text.startswith("The best learned row: proposed-plus")
    assert "+13 points of success" in c.text and "beats D* Lite." in c.text


def test_fewer_steps_beat_only_at_no_lower_success() -> None:
    faster = _check(proposed=_row(0.5, 1.10), dstar_lite=_row(0.5, 1.19, learned=False))
    assert faster.verdict == "agrees" and "-8 % steps" in faster.text
    worse = _check(proposed=_row(0.45, 1.00), dstar_lite=_row(0.5, 1.19, learned=False))
    assert worse.verdict == "disagrees"
    barely = _check(proposed=_row(0.5, 1.15), dstar_lite=_row(0.5, 1.19, learned=False))
    assert barely.verdict == "disagrees"  # 3 % fewer steps: under the 5 % asked


def test_without_d_star_lite_or_a_learned_row() -> None:
    assert _check(proposed=_row(0.5, 1.2)).verdict == "inconclusive"
    assert unknown_map_claims({"dstar-lite": _row(0.5, 1.2, learned=False)}) == []
    assert unknown_map_claims({}) == []
