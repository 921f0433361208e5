"""The warm-up: it compiles every path once per process and says so only where the cache is cold."""

from __future__ import annotations

import pytest

from mrta import warmup


@pytest.fixture
def cold_cache(tmp_path, monkeypatch):
    monkeypatch.setattr("mrta.core.cache_folder", lambda: tmp_path)
    monkeypatch.setattr(warmup, "_LOADED", False)
    calls = []
    monkeypatch.setattr(warmup, "compile_all", lambda: calls.append(1) or 12.0)
    return tmp_path, calls


def test_a_cold_cache_is_announced_once_and_compiled_once(cold_cache, capsys):
    folder, calls = cold_cache
    warmup.load(announce=True)
    err = capsys.readouterr().err
    assert "compiling the simulation core once" in err and "compiled in 12 s" in err
    assert (folder / "warm").exists()
    warmup.load(announce=True)
    assert calls == [1] and capsys.readouterr().err == ""


def test_a_warm_cache_loads_silently(cold_cache, capsys):
    folder, calls = cold_cache
    (folder / "warm").touch()
    warmup.load(announce=True)
    assert calls == [1] and capsys.readouterr().err == ""


def test_a_silent_load_still_marks_the_cache_warm(cold_cache, capsys):
    folder, _ = cold_cache
    warmup.load()
    assert (folder / "warm").exists() and capsys.readouterr().err == ""
