"""Benchmarks of the Python package (figures for docs/performance.md; not a test): build the wheel
with `--release` first (`pip install ./python`, or `maturin build --release`).

    python python/benchmarks/bench.py [RUNS]

1. The vehicle's clutch start (models/data/models/vehicle_clutch.toml: 20 s, rtol 1e-6,
   100 Hz output): the median of a `clutchwork.simulate` call against the median of the
   same run timed in Rust around `simulate_with` alone, in the same process, interleaved
   (1,001 of each).
2. A sweep of RUNS (10,000) clutch starts with the idle speed and the mass drawn at
   random: `clutchwork.sweep` on 2 threads against `clutchwork.dask.sweep` on a
   `LocalCluster` of 2 worker processes of 1 thread (the cluster started beforehand; the
   time includes shipping the model and compiling its modes on each worker). Medians of
   three, alternating.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import numpy as np

import clutchwork as cw
import clutchwork.dask

VEHICLE = Path(__file__).resolve().parents[2] / "models" / "data" / "models" / "vehicle_clutch.toml"
K = 1.0115180827618238
METRICS = ["max(abs(motor.la.i))", "integral(motor.la.i^2)", "final(wheel.flange_a.w)"]


def call_overhead(repeats: int = 1001) -> None:
    model = cw.load(VEHICLE)
    cw.simulate(model)  # compile the modes the run meets
    python, rust = [], []
    for k in range(repeats):
        if k % 2:  # alternate which comes first, so that neither gains from the order
            rust.extend(model._time_runs({}, {}, 1))
        clock = time.perf_counter()
        cw.simulate(model)
        python.append(time.perf_counter() - clock)
        if not k % 2:
            rust.extend(model._time_runs({}, {}, 1))
    p, r = statistics.median(python), statistics.median(rust)
    print(
        f"vehicle clutch start: Python call {p * 1e3:.3f} ms, Rust run {r * 1e3:.3f} ms: "
        f"overhead {100 * (p / r - 1):.1f} %"
    )


def designs(runs: int) -> dict:
    rng = np.random.default_rng(1)
    w0 = rng.uniform(10, 60, runs) * np.pi / 30
    mass = rng.uniform(700, 1300, runs)
    return {"motor.rotor.w0": w0, "supply.k": K * w0, "body.m": mass, "road.mass": mass}


def sweeps(runs: int = 10_000, rounds: int = 3) -> None:
    from distributed import Client, LocalCluster

    model = cw.load(VEHICLE)
    d = designs(runs)
    local, distributed = [], []
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None)
    with cluster, Client(cluster) as client:
        for _ in range(rounds):
            clock = time.perf_counter()
            a = cw.sweep(model, designs=d, metrics=METRICS, threads=2).to_pandas()
            local.append(time.perf_counter() - clock)
            clock = time.perf_counter()
            b = cw.dask.sweep(client, model, d, METRICS)
            distributed.append(time.perf_counter() - clock)
            assert a.equals(b)
    lo, di = statistics.median(local), statistics.median(distributed)
    print(
        f"{runs} clutch starts: local sweep on 2 threads {lo:.2f} s, "
        f"Dask on 2 workers {di:.2f} s: {di / lo:.2f}x"
    )


if __name__ == "__main__":
    call_overhead()
    sweeps(*map(int, sys.argv[1:]))
