"""The external-wrench observer (control/external_wrench.py) and the indicators' use of it."""

from __future__ import annotations

from types import SimpleNamespace
from typing import cast

import numpy as np
import pytest

from reactive_stepping.control.config import IndicatorGains
from reactive_stepping.control.external_wrench import (
    ExternalWrenchObserver,
    contact_wrench_about_com,
)
from reactive_stepping.control.geometry.desired_cop import desired_cop
from reactive_stepping.experiments.closed_loop import run_scenario
from reactive_stepping.experiments.scenario import Scenario
from reactive_stepping.model.dynamics import STANDARD_GRAVITY, DynamicsSnapshot
from reactive_stepping.model.state import FootSensing
from reactive_stepping.sim.disturbances import Push

MASS = 50.0
DT = 0.001


def _snapshot(com: np.ndarray, momentum: np.ndarray, sole: np.ndarray) -> DynamicsSnapshot:
    return cast(
        DynamicsSnapshot,
        SimpleNamespace(
            mass_kg=MASS,
            com_position_in_world_m=com,
            centroidal_momentum=momentum,
            feet={"foot": SimpleNamespace(position_in_world_m=sole)},
        ),
    )


def test_a_constant_push_on_a_point_mass_is_found_with_the_time_constant() -> None:
    """A mass on one sole carrying its weight, pushed by f_e at height z_a: h grows by the push
    alone, and ŵ follows 1 − e^{−t/T}."""
    f_e = np.array([30.0, -20.0, 0.0])
    com = np.array([0.0, 0.0, 0.8])
    z_a = 1.2
    tau_e = np.cross(np.array([0.0, 0.0, z_a]) - com, f_e)
    sole = np.zeros(3)
    weight = FootSensing(np.array([0.0, 0.0, MASS * STANDARD_GRAVITY]), np.zeros(3))
    observer = ExternalWrenchObserver(0.03)
    h = np.zeros(6)
    estimates = []
    for k in range(300):
        estimates.append(observer.update(k * DT, _snapshot(com, h.copy(), sole), {"foot": weight}))
        h[:3] += f_e * DT
        h[3:] += tau_e * DT
    expected = np.concatenate([f_e, tau_e])
    np.testing.assert_allclose(estimates[-1], expected, rtol=1e-3, atol=1e-6)
    # after one time constant: about 63 %
    assert estimates[30][0] / f_e[0] == pytest.approx(1.0 - np.exp(-1.0), abs=0.02)
    observer.reset()
    assert not observer.update(0.0, _snapshot(com, h, sole), {"foot": weight}).any()


def test_the_contact_wrench_is_moved_to_the_com() -> None:
    com = np.array([0.1, 0.0, 0.8])
    sole = np.array([0.0, 0.1, 0.0])
    reading = FootSensing(np.array([5.0, 0.0, 400.0]), np.array([1.0, 2.0, 3.0]))
    w = contact_wrench_about_com(_snapshot(com, np.zeros(6), sole), {"foot": reading})
    np.testing.assert_allclose(w[:3], reading.force_in_world_n)
    np.testing.assert_allclose(
        w[3:], reading.torque_at_sole_in_world_nm + np.cross(sole - com, reading.force_in_world_n)
    )


def test_the_indicator_holds_the_push_by_its_ground_moment() -> None:
    """Momenta at rest, a horizontal push f at height z_a: the desired CoP is z_a f / (m g) out,
    whatever the gains."""
    com = np.array([0.05, -0.02, 0.8])
    f = np.array([40.0, 25.0, 0.0])
    z_a = 1.1
    wrench = np.concatenate([f, np.cross(np.array([0.3, 0.0, z_a]) - com, f)])
    for gains in (IndicatorGains(1.14, 1.14), IndicatorGains(0.571, 7.13)):
        cop = desired_cop(com, np.zeros(6), MASS, gains, 3.5, wrench)
        np.testing.assert_allclose(cop[:2], com[:2] + z_a * f[:2] / (MASS * STANDARD_GRAVITY))
        np.testing.assert_array_equal(
            desired_cop(com, np.zeros(6), MASS, gains, 3.5), [*com[:2], 0]
        )


def test_in_the_closed_loop_the_estimate_is_the_push() -> None:
    """A 60 N push on the trunk, held 0.6 s under postural balance: the estimate's horizontal
    force is the push to a few percent by its end, and back near zero 0.3 s after it."""
    push = Push(60.0, 0.6, 30.0, 0.5)
    scenario = Scenario(
        controller="postural",
        sim_time_s=1.5,
        pushes=(push,),
    )
    outcome = run_scenario(scenario)
    times = np.array(outcome.log.time_s)
    estimates = np.array([r.external_wrench for r in outcome.log.records])
    during = estimates[np.argmin(np.abs(times - 1.09))]
    np.testing.assert_allclose(during[:2], push.force_in_world_n[:2], rtol=0.05, atol=2.0)
    after = estimates[np.argmin(np.abs(times - 1.4))]
    assert np.linalg.norm(after[:2]) < 3.0
    before = estimates[np.argmin(np.abs(times - 0.45))]
    assert np.linalg.norm(before[:3]) < 3.0
    # off, there is no estimate
    off = Scenario(
        controller="postural",
        sim_time_s=0.1,
        config_overrides={"indicators.external_wrench": False},
    )
    assert run_scenario(off).log.records[-1].external_wrench is None
