"""frozen_from_fields makes what the dataclass constructor makes, for the per-tick objects."""

from __future__ import annotations

import copy
import dataclasses
import pickle

import numpy as np
import pytest

from reactive_stepping.control.contact_wrench import ContactWrenchSolution, FootReaction
from reactive_stepping.control.inverse_dynamics import InverseDynamicsResult
from reactive_stepping.frozen import frozen_from_fields
from reactive_stepping.model.description import load_robot
from reactive_stepping.model.dynamics import DynamicsSnapshot, FootKinematics, RobotModel


@pytest.mark.parametrize(
    "cls", [FootReaction, InverseDynamicsResult, ContactWrenchSolution], ids=lambda c: c.__name__
)
def test_same_object_as_the_constructor(cls: type) -> None:
    values = {f.name: np.full(3, float(i)) for i, f in enumerate(dataclasses.fields(cls))}
    fast = frozen_from_fields(cls, dict(values))
    slow = cls(**values)
    assert type(fast) is cls
    assert repr(fast) == repr(slow)
    assert {k: v.tolist() for k, v in vars(fast).items()} == {
        k: v.tolist() for k, v in vars(slow).items()
    }
    with pytest.raises(dataclasses.FrozenInstanceError):
        fast.__setattr__(dataclasses.fields(cls)[0].name, 0.0)
    again = pickle.loads(pickle.dumps(fast))
    assert repr(again) == repr(slow)
    assert repr(copy.deepcopy(fast)) == repr(slow)


def test_dynamics_snapshots_have_every_field() -> None:
    model = RobotModel(load_robot("paper_humanoid"))
    snapshot = model.compute(model.standing_configuration(), np.zeros(model.nv))
    assert set(vars(snapshot)) == {f.name for f in dataclasses.fields(DynamicsSnapshot)}
    for kin in snapshot.feet.values():
        assert set(vars(kin)) == {f.name for f in dataclasses.fields(FootKinematics)}
    assert dataclasses.asdict(snapshot)["mass_kg"] == pytest.approx(model.mass_kg)
