"""A sweep on a Dask cluster of two worker processes equals the local sweep."""

from __future__ import annotations

import pandas as pd
import pytest
from distributed import Client, LocalCluster, get_task_stream

import clutchwork as cw
import clutchwork.dask
from conftest import MODELS, same_bits
from test_sweep import vehicle_designs

METRICS = ["max(motor.la.i)", "final(wheel.flange_a.w)", "first_above(wheel.flange_a.w, 1)"]


@pytest.fixture(scope="module")
def client():
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        with Client(cluster) as c:
            yield c


def test_a_dask_sweep_equals_the_local_sweep(client):
    model = cw.load(MODELS / "vehicle_clutch.toml")
    designs = pd.DataFrame(vehicle_designs(40))
    local = cw.sweep(model, designs=designs, metrics=METRICS, threads=2).to_pandas()
    with get_task_stream(client) as tasks:
        distributed = cw.dask.sweep(client, model, designs, METRICS, batch_size=7)
    pd.testing.assert_frame_equal(distributed, local, check_exact=True)
    for column in designs.columns.tolist() + METRICS:
        assert same_bits(distributed[column], local[column]), column
    assert len({t["worker"] for t in tasks.data}) == 2, "both workers run batches"
    # Options reach the workers: a shorter run, as the same local sweep.
    shorter = cw.sweep(model, designs=designs, metrics=METRICS, stop=10.0).to_pandas()
    assert not same_bits(shorter[METRICS[1]], local[METRICS[1]])
    pd.testing.assert_frame_equal(
        cw.dask.sweep(client, model, designs, METRICS, stop=10.0), shorter, check_exact=True
    )


def test_a_model_composed_in_python_ships_to_the_workers(client):
    m = cw.Model("lockup")
    m.add("motor", "Inertia", J=0.5, w0="30 rpm").add("clutch", "IdealClutch")
    m.add("command", "BooleanSchedule", times=[1.0]).add("wheel", "Inertia", J=90)
    m.connect("motor.flange_b", "clutch.flange_a").connect("clutch.flange_b", "wheel.flange_a")
    m.connect("command.y", "clutch.engaged").simulation(stop=2)
    designs = cw.grid({"wheel.J": [30, 60, 90], "motor.J": [0.5, 1.0]})
    local = cw.sweep(m, designs=designs, metrics=["final(wheel.w)"]).to_pandas()
    pd.testing.assert_frame_equal(
        cw.dask.sweep(client, m, designs, ["final(wheel.w)"], batch_size=2), local, check_exact=True
    )


def test_arguments_are_checked_before_anything_is_sent(client):
    model = cw.load(MODELS / "vehicle_clutch.toml")
    with pytest.raises(cw.ArgumentError, match="unknown function"):
        cw.dask.sweep(client, model, {"body.m": [1000.0]}, ["maxx(motor.la.i)"])
    with pytest.raises(cw.ArgumentError, match="body.mm"):
        cw.dask.sweep(client, model, {"body.mm": [1000.0]}, ["max(motor.la.i)"])
