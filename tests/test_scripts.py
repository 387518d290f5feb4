"""The benchmark scripts run and print what their docstrings promise (tiny settings; no timing)."""

from __future__ import annotations

import json
import subprocess
import sys

from conftest import SCRIPTS_DIR


def _json_lines(args: list[str]) -> list[dict]:
    res = subprocess.run([sys.executable, *args], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr
    return [json.loads(line) for line in res.stdout.splitlines() if line.startswith("{")]


def test_bench_scale_prints_one_json_line_per_setting():
    rows = _json_lines([str(SCRIPTS_DIR / "bench_scale.py"), "--sweeps", "observers",
                        "--observers", "40", "1728", "--repeats", "1", "--observer-tile", "512"])
    assert [r["observers"] for r in rows] == [40, 1728]
    for r in rows:
        assert "error" not in r, r
        assert {"observers", "population", "evals_per_s", "peak_rss_mb", "ns_per_pair"} <= set(r)
        assert r["population"] == 256 and r["segments"] == 200
        assert r["evals_per_s"] > 0 and r["peak_rss_mb"] > 0 and r["ns_per_pair"] > 0


def test_bench_optimize_runs_the_configured_ga():
    (row,) = _json_lines([str(SCRIPTS_DIR / "bench_optimize.py"), "--population-size", "8",
                          "--restarts", "2", "--generations", "1", "--repeats", "1",
                          "parameterization.nodes=21", "optimizer.survival=plus"])
    assert row["evaluations_per_generation"] == 16 and row["survival"] == "plus"
    assert row["variation"] == "differential" and row["generations_per_s"] > 0
