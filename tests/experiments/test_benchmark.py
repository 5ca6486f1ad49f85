"""``reactive-stepping bench`` in its quick mode: every figure is there; no timing is asserted."""

from __future__ import annotations

import json

import pytest

from reactive_stepping.experiments.benchmark import (
    SWEEP_PUSHES,
    SWEEP_QUICK_PUSHES,
    SWEEP_WORKERS,
    benchmark,
    format_table,
    sweep_scenarios,
    sweep_throughput,
)


def test_sweep_batch_is_fixed_pushes_under_the_stepping_controller() -> None:
    full = sweep_scenarios("paper_humanoid")
    quick = sweep_scenarios("paper_humanoid", quick=True)
    assert len(full) == len(SWEEP_PUSHES) and len(quick) == SWEEP_QUICK_PUSHES
    for scenario in full + quick:
        assert scenario.controller == "stepping" and len(scenario.pushes) == 1
    assert [s.pushes[0].direction_deg for s in full] == [p[2] for p in SWEEP_PUSHES]
    assert quick[0].sim_time_s < full[0].sim_time_s


def test_sweep_throughput_one_worker() -> None:
    sweep = sweep_throughput("paper_humanoid", workers=1, quick=True)
    assert sweep["workers"] == 1 and sweep["pushes"] == SWEEP_QUICK_PUSHES
    assert sweep["pushes_per_minute"] > 0 and sweep["wall_time"] > 0
    assert sweep["simulated_s"] == pytest.approx(SWEEP_QUICK_PUSHES * sweep["sim_time_per_push"])


@pytest.fixture(scope="module")
def quick_result() -> dict:
    return benchmark("paper_humanoid", quick=True)


def test_quick_benchmark_reports_every_figure(quick_result: dict) -> None:
    result = json.loads(json.dumps(quick_result))  # JSON-ready
    for key in ("controller_tick_us_median", "controller_tick_us_p99", "real_time_factor"):
        assert result[key] > 0, key
    assert set(result["pushes_per_minute"]) == {str(w) for w in SWEEP_WORKERS}
    assert all(value > 0 for value in result["pushes_per_minute"].values())
    assert [s["workers"] for s in result["sweep"]] == list(SWEEP_WORKERS)
    for run in ("standing", "stepping"):
        assert result[run]["stages_us"]["solve"]["median"] > 0
    assert result["tick_to_physics_ratio"] > 0
    assert 0 < result["solver_share_of_tick"] < 1
    # The push run reaches the stepping phases; their ticks are also reported on their own.
    steps = result["stepping_phases"]
    assert 0 < steps["ticks"] < result["stepping"]["measured_ticks"]
    assert result["stepping_phase_tick_us_median"] == steps["controller_tick_us"]["median"] > 0
    assert steps["stages_us"]["torques"]["median"] > 0


def test_table_lists_the_sweep(quick_result: dict) -> None:
    table = format_table(quick_result)
    assert "pushes per minute" in table and "2 workers" in table
    assert "steps median" in table
    assert "× physics step" in table and "QP solver" in table and " %)" in table


def test_median_over_repeats_keeps_the_structure() -> None:
    from reactive_stepping.experiments.benchmark import _median_over

    results = [
        {"rtf": 3.0, "ticks": 10, "fell": False, "name": "a", "runs": [{"x": 1.0}], "n": 1},
        {"rtf": 5.0, "ticks": 10, "fell": True, "name": "b", "runs": [{"x": 3.0}], "n": 2},
        {"rtf": 4.5, "ticks": 10, "fell": False, "name": "c", "runs": [{"x": 2.0}], "n": 4},
    ]
    combined = _median_over(results)
    assert combined == {
        "rtf": 4.5,
        "ticks": 10,  # integers that agree stay integers
        "fell": True,  # a flag raised in any repeat
        "name": "a",
        "runs": [{"x": 2.0}],
        "n": 2.0,
    }
    assert type(combined["ticks"]) is int


@pytest.mark.parametrize("repeats", [0, -1, 1.5, True])
def test_bad_repeat_count_is_refused(repeats: object) -> None:
    from reactive_stepping.errors import InvalidInputError

    with pytest.raises(InvalidInputError, match="repeats must be an integer >= 1"):
        benchmark("paper_humanoid", quick=True, repeats=repeats)  # type: ignore[arg-type]


def test_repeated_quick_benchmark_reports_medians_and_ranges() -> None:
    result = benchmark("paper_humanoid", quick=True, repeats=2)
    assert result["repeats"] == 2
    for key, (low, high) in result["repeat_ranges"].items():
        assert 0 < low <= result[key] <= high, key
    assert result["standing"]["phases"] == {"postural": result["standing"]["ticks"]}
    assert "the median of 2 measurements" in format_table(result)
