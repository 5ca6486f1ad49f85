"""The paper's experiment sets (Figs. 9-12): what they run, that runs are independent of the
number of worker processes, and that every figure plots."""

from __future__ import annotations

import numpy as np
import pytest

from reactive_stepping.errors import UnknownNameError
from reactive_stepping.experiments.paper_figures import (
    FIG9_FORCES_N,
    figure_spec,
    run_figure,
    with_sim_time,
)
from reactive_stepping.sim.disturbances import seeded_box_throws
from reactive_stepping.viz.paper_figures import plot_figure, swing_paths

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_figure_specs_hold_the_papers_runs():
    fig9 = figure_spec(9)
    forces = [run.scenario.pushes[0].force_n for run in fig9.runs]
    assert forces == list(FIG9_FORCES_N) and forces[-1] == 170.0
    assert all(run.scenario.pushes[0].direction_deg == 0.0 for run in fig9.runs)
    fig10 = figure_spec(10)
    assert {run.scenario.pushes[0].direction_deg for run in fig10.runs} == {45.0}
    avoidance = [r.scenario.config_overrides["stepping.collision_avoidance"] for r in fig10.runs]
    assert sorted(avoidance) == [False, False, True, True]
    fig11 = figure_spec(11)
    assert len(fig11.runs[0].scenario.boxes) == 10
    assert fig11.runs[0].scenario.boxes == seeded_box_throws(10, 0)
    assert figure_spec(12).runs[0].scenario.pushes[0].force_n == 170.0


def test_overrides_reach_every_run():
    spec = figure_spec(9, {"stepping.alpha_stance_widths": 0.05})
    assert all(
        run.scenario.config_overrides["stepping.alpha_stance_widths"] == 0.05 for run in spec.runs
    )


def test_unknown_figure_is_named():
    with pytest.raises(UnknownNameError, match="8"):
        figure_spec(8)


def test_seeded_boxes_are_reproducible_and_vary_with_the_seed():
    assert seeded_box_throws(3, 7) == seeded_box_throws(3, 7)
    assert seeded_box_throws(3, 7) != seeded_box_throws(3, 8)
    directions = [box.direction_deg for box in seeded_box_throws(10, 0)]
    assert np.ptp(directions) > 180.0  # from all around


def test_results_do_not_depend_on_the_number_of_workers():
    spec = with_sim_time(figure_spec(10), 0.55)  # the push (from 0.5 s) inside the run
    one = run_figure(spec, workers=1)
    two = run_figure(spec, workers=2)
    for a, b in zip(one.outcomes, two.outcomes, strict=True):
        np.testing.assert_array_equal(a.log.array("torques_nm"), b.log.array("torques_nm"))
    assert [s["label"] for s in one.summaries] == [run.label for run in spec.runs]


@pytest.mark.parametrize("number", [9, 10, 11, 12])
def test_every_figure_plots(number, tmp_path):
    spec = with_sim_time(figure_spec(number), 0.55)  # pushes and boxes start at 0.5 s
    result = run_figure(spec, workers=2)
    path = tmp_path / f"fig{number}.png"
    plot_figure(result, path)
    assert path.read_bytes()[:8] == PNG_MAGIC


def test_swing_paths_follow_each_step():
    spec = with_sim_time(figure_spec(12), 1.2)
    result = run_figure(spec, workers=1)
    paths = swing_paths(result.outcomes[0])
    assert paths, "170 N forward must lift a foot within 1.2 s"
    foot, path = paths[0]
    assert foot in ("left", "right")
    assert path[-1, 0] - path[0, 0] > 0.1  # the first swing goes forward
