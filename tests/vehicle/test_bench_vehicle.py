"""The vehicle benchmark runs (a smoke test; the speed floors are checked by running it)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_vehicle.py"


def test_bench_vehicle_measures_steps_per_second() -> None:
    spec = importlib.util.spec_from_file_location("bench_vehicle", BENCH)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    for batch in (1, 64):
        assert mod.steps_per_second(batch, 0.05) > 1000.0
