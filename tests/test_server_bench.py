"""The latency and soak benchmarks run and measure what they say (short runs; the
budgets are checked by running the benchmarks themselves on a quiet machine)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_latency.py"
SOAK = BENCH.with_name("bench_soak.py")


def test_latency_benchmark_runs_and_matches_every_message() -> None:
    done = subprocess.run(
        [sys.executable, str(BENCH), "--samples", "40", "--no-check", "--json"],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    result = json.loads(done.stdout.strip().splitlines()[-1])
    assert result["samples"] == 40
    # A message is missed when a newer one replaces it before a tick reads it: two
    # arriving within one tick, which takes a tick at least two periods after the one
    # before (the client waits 15..35 ms between sends), so a late one. Two are
    # allowed on a quiet machine; a loaded one excuses one per late tick it caused.
    allowed = max(2, result["late_ticks"])
    assert result["matched"] >= result["samples"] - allowed, (
        f"{result['matched']} of {result['samples']} matched, {result['late_ticks']} late ticks"
    )
    assert result["budget_ms"] == result["period_ms"] + 2.0
    assert all(0.0 <= ms < 1000.0 for ms in result["server_ms"])
    # The target can reach the backend no sooner than the message arrived, and at the
    # latest one period later, plus scheduling noise.
    assert min(result["server_ms"]) >= 0.0
    assert sorted(result["server_ms"])[len(result["server_ms"]) // 2] < 3 * result["period_ms"]


def test_soak_benchmark_runs_armjog_sim_and_reads_its_memory() -> None:
    done = subprocess.run(
        [sys.executable, str(SOAK), "--seconds", "3", "--no-check", "--json"],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    result = json.loads(done.stdout.strip().splitlines()[-1])
    assert 3.0 <= result["seconds"] < 10.0
    assert result["states"] >= 30  # 150 at 50 Hz; a loaded machine delays some
    assert 0.0 < result["longest_gap_ms"] < 3000.0
    samples = result["rss_mib"]
    assert len(samples) >= 2 and all(20.0 < mib < 2000.0 for _t, mib in samples)
    assert result["rss_last_mib"] == samples[-1][1]
