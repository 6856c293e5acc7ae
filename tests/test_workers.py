"""Where parallel work runs: in order, the shared object given to every call."""

from __future__ import annotations

import pytest

from reactionless_pin.errors import InputError
from reactionless_pin.workers import SchedulerUnreachable, map_ordered


def _scaled(shared: dict, item: int) -> tuple[int, int]:
    return item, shared["factor"] * item


@pytest.mark.parametrize("where", ["here", "pool"])
def test_results_come_in_the_items_order(where):
    items = list(range(7))
    workers = 1 if where == "here" else 2
    results = list(map_ordered(_scaled, {"factor": 3}, items, workers=workers))
    assert results == [(i, 3 * i) for i in items]


def test_results_come_in_order_from_dask(dask_address):
    results = list(map_ordered(_scaled, {"factor": 2}, list(range(9)), scheduler=dask_address))
    assert results == [(i, 2 * i) for i in range(9)]


def test_no_workers_is_refused():
    with pytest.raises(InputError, match="--workers must be >= 1, got 0"):
        list(map_ordered(_scaled, {"factor": 1}, [1], workers=0))


def test_an_unreachable_scheduler_is_bad_input():
    with pytest.raises(SchedulerUnreachable, match="127.0.0.1:9"):
        list(map_ordered(_scaled, {"factor": 1}, [1], scheduler="tcp://127.0.0.1:9", timeout=1))
