"""The oracle benchmark runs (a smoke test with a loose floor; the figures come from running it)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_oracle.py"


def test_bench_oracle_times_one_gradient() -> None:
    spec = importlib.util.spec_from_file_location("bench_oracle", BENCH)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    gradient, forward = mod.gradient_ms(10.0, repeats=3)
    # Tens of ms on a busy 2-core machine; a per-step Python loop would take seconds.
    assert 0.0 < forward < gradient < 500.0
