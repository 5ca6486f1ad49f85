"""frozen_from_fields makes what the dataclass constructor makes, for the per-tick objects."""

from __future__ import annotations

import copy
import dataclasses
import pickle
from typing import Any

import numpy as np
import pytest

from reactive_stepping.control.momentum import ContactSolution
from reactive_stepping.control.momentum.contact import FootReaction
from reactive_stepping.control.momentum.inverse_dynamics import InverseDynamicsResult
from reactive_stepping.frozen import LazyFields, frozen_from_fields, frozen_with_lazy_fields
from reactive_stepping.model.description import load_robot
from reactive_stepping.model.dynamics import DynamicsSnapshot, FootKinematics, RobotModel


@pytest.mark.parametrize(
    "cls", [FootReaction, InverseDynamicsResult, ContactSolution], ids=lambda c: c.__name__
)
def test_same_object_as_the_constructor(cls: type) -> None:
    values = {f.name: np.full(3, float(i)) for i, f in enumerate(dataclasses.fields(cls))}
    fast: Any = frozen_from_fields(cls, dict(values))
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


@dataclasses.dataclass(frozen=True)
class _Logged(LazyFields):
    cheap: float
    costly: float
    also_costly: float


def test_lazy_fields_are_computed_once_on_first_read_and_then_plain() -> None:
    calls = []

    def compute(x: float) -> dict[str, float]:
        calls.append(x)
        return {"costly": 2.0 * x, "also_costly": 3.0 * x}

    lazy = frozenset(("costly", "also_costly"))
    record = frozen_with_lazy_fields(_Logged, {"cheap": 1.0}, lazy, compute, 5.0)
    assert calls == []
    assert record.cheap == 1.0 and calls == []
    assert record.costly == 10.0 and record.also_costly == 15.0 and calls == [5.0]
    assert record == _Logged(1.0, 10.0, 15.0)
    again = frozen_with_lazy_fields(_Logged, {"cheap": 1.0}, lazy, compute, 5.0)
    clone = pickle.loads(pickle.dumps(again))  # filled in before pickling
    assert vars(clone) == {"cheap": 1.0, "costly": 10.0, "also_costly": 15.0}
    with pytest.raises(dataclasses.FrozenInstanceError):
        record.costly = 0.0  # type: ignore[misc]
    with pytest.raises(AttributeError, match="no_such"):
        _ = record.no_such
