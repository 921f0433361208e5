"""The state's slots: each NamedTuple of constants names every slot of its array once."""

import pytest

from mrta.core import build, state
from mrta.execution import ExecutionModel


@pytest.mark.parametrize("slots", [state.PARAM, state.CLOCK, state.COUNT])
def test_each_slot_has_its_own_index(slots):
    assert sorted(slots) == list(range(len(slots)))


def test_the_arrays_are_filled_by_slot_name():
    model = ExecutionModel(transfer_time=7.0, release="coalition")
    params = build.params(model)
    assert params[state.PARAM.transfer_time] == 7.0 and params[state.PARAM.coalition_release] == 1.0
    count = build.count_array(unfinished=3, num_free=2)
    assert (count[state.COUNT.unfinished], count[state.COUNT.num_free], count[state.COUNT.decisions]) == (3, 2, 0)
    assert build.clock_array(5.0)[state.CLOCK.time] == 5.0
