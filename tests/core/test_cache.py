"""One memo per instance: derived once while the instance lives, gone with it, never shared by a reused id."""

from __future__ import annotations

import gc

from mrta.core import build, cache
from mrta.core.tables import nominal_tables
from mrta.execution import ExecutionModel
from mrta.generate import generate_instance


def test_what_the_core_derives_is_kept_once_per_live_instance_and_dropped_with_it():
    instance = generate_instance(3, 3, 0)
    model = ExecutionModel()
    assert build.graph(instance) is build.graph(instance)
    assert nominal_tables(instance, model.duration) is nominal_tables(instance, model.duration)
    assert build.rule_static(instance, model) is build.rule_static(instance, model)
    assert set(cache.memo(instance)) == {"graph", "nominal_tables", "rule_static"}
    key = id(instance)
    del instance
    gc.collect()
    assert key not in cache._MEMOS


def test_an_equal_instance_gets_its_own_memo():
    first, second = generate_instance(3, 3, 0), generate_instance(3, 3, 0)
    assert first == second and cache.memo(first) is not cache.memo(second)
