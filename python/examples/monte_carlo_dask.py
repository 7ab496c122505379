"""A Monte-Carlo of the vehicle's clutch start on a local Dask cluster: 10,000 starts with
the idle speed, the gross mass and the road's grade drawn at random, and how often the
start rolls back or overheats the motor.

    python python/examples/monte_carlo_dask.py [RUNS]

The vehicle is the paper's (models/data/models/vehicle_clutch.toml) composed in Python,
with a grade added: a force m·g·sin(θ) down the slope on the body, and the rolling
resistance's normal force reduced to m·g·cos(θ). The model is shipped once to each of
the two worker processes; the designs go out in batches and the metrics come back as one
DataFrame.
"""

from __future__ import annotations

import sys
import time

import numpy as np

import clutchwork as cw
import clutchwork.dask

K = 1.0115180827618238  # the motor constant (V·s/rad)
RATED_CURRENT = 56.0  # A


def vehicle_on_a_grade() -> cw.Model:
    """The paper's vehicle (Table 1), clutch start at 1 s, on a road of grade `grade.grade`."""
    m = cw.Model("vehicle_on_a_grade")
    m.add("supply", "Constant", k=K * np.pi)  # the idle voltage K·ω₀ at 30 r/min
    m.add("source", "VoltageSource")
    m.add("ground", "Ground")
    m.add("motor", "DcPmMachine", r_a="50 mOhm", l_a="5 mH", k=K, j_r="0.5 kg.m2", w0="30 rpm")
    m.add("gear", "IdealGear", ratio=1)
    m.add("clutch", "IdealClutch")
    m.add("command", "BooleanSchedule", times=["1 s"])
    m.add("wheel", "IdealWheel", radius="0.3 m")
    m.add("body", "Mass", m="1000 kg")
    m.add("road", "RollingResistance", mass="1000 kg", g=9.81, f_static=0.03, f_dynamic=0.01)
    m.add("slope", "GradeForce", mass="1000 kg", g=9.81)
    m.connect("supply.y", "source.v")
    m.connect("source.p", "motor.p")
    m.connect("source.n", "motor.n", "ground.p")
    m.connect("motor.flange", "clutch.flange_a")
    m.connect("clutch.flange_b", "gear.flange_a")
    m.connect("gear.flange_b", "wheel.flange_a")
    m.connect("command.y", "clutch.engaged")
    m.connect("wheel.flange_b", "body.flange_a")
    m.connect("body.flange_b", "road.flange", "slope.flange")
    m.simulation(stop="20 s", interval="10 ms", record=["motor.la.i", "wheel.flange_a.w"])
    return m


METRICS = [
    "max(abs(motor.la.i)) / 56",  # peak current (p.u.)
    "integral((motor.la.i / 56)^2)",  # armature heating Q* (p.u.·s)
    "min(wheel.flange_a.w)",  # < 0: the vehicle rolled back
    "final(wheel.flange_a.w) * 0.3",  # speed at 20 s (m/s)
]


def designs(runs: int, seed: int = 2017) -> dict:
    """Idle speed uniform in 10–60 r/min, gross mass 700–1300 kg, grade 0–4 %."""
    rng = np.random.default_rng(seed)
    w0 = rng.uniform(10, 60, runs) * np.pi / 30
    mass = rng.uniform(700, 1300, runs)
    grade = np.arctan(rng.uniform(0, 0.04, runs))
    return {
        "motor.rotor.w0": w0,
        "supply.k": K * w0,
        "body.m": mass,
        "road.mass": mass,
        "slope.mass": mass,
        "road.grade": grade,
        "slope.grade": grade,
    }


def main(runs: int = 10_000) -> None:
    from distributed import Client, LocalCluster

    model = vehicle_on_a_grade()
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None)
    with cluster, Client(cluster) as client:
        clock = time.perf_counter()
        df = cw.dask.sweep(client, model, designs(runs), METRICS)
        elapsed = time.perf_counter() - clock
    df["idle (r/min)"] = df["motor.rotor.w0"] * 30 / np.pi
    df["grade (%)"] = np.tan(df["road.grade"]) * 100
    failed = df["error"].notna().sum()
    print(f"{len(df)} clutch starts on 2 Dask workers in {elapsed:.1f} s; {failed} failed")
    print(df[["idle (r/min)", "body.m", "grade (%)", *METRICS]].describe().round(3).to_string())
    df["rolled back"] = df["min(wheel.flange_a.w)"] < -1e-6
    print(f"rolled back after the lock-up: {df['rolled back'].mean():.1%} of the starts")
    for low, high in [(10, 20), (20, 30), (30, 45), (45, 60)]:
        band = df[(df["idle (r/min)"] >= low) & (df["idle (r/min)"] < high)]
        print(
            f"  idle {low}-{high} r/min: rolled back {band['rolled back'].mean():6.1%}, "
            f"peak current {band[METRICS[0]].mean():.2f} p.u., "
            f"heating {band[METRICS[1]].mean():.2f}"
        )


if __name__ == "__main__":
    main(*map(int, sys.argv[1:]))
