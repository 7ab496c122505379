"""A sweep on a Dask cluster of two worker processes equals the local sweep."""

from __future__ import annotations

import pandas as pd
import pytest
from distributed import Client, LocalCluster, get_task_stream

import clutchwork as cw
import clutchwork.dask
from conftest import MODELS, cli, same_bits
from test_errors import CHATTER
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


def rebuilds(client) -> dict:
    """How many models each worker has unpickled so far."""
    return client.run(lambda: clutchwork._api.rebuilt)


def test_the_model_is_shipped_once_per_worker(client):
    model = cw.load(MODELS / "vehicle_clutch.toml")
    designs = vehicle_designs(24)
    before = rebuilds(client)
    with get_task_stream(client) as tasks:
        cw.dask.sweep(client, model, designs, METRICS, batch_size=2)
    after = rebuilds(client)
    per_worker = {}
    for t in tasks.data:
        per_worker[t["worker"]] = per_worker.get(t["worker"], 0) + 1
    # Twelve batches over two workers, several on each, and one model unpickled on each.
    assert len(per_worker) == 2 and min(per_worker.values()) >= 2, per_worker
    assert {w: after[w] - before[w] for w in after} == {w: 1 for w in after}


def test_a_distributed_sweep_whose_every_run_fails_raises_the_local_message(client, tmp_path):
    path = tmp_path / "chatter.toml"
    path.write_text(CHATTER % ", ".join(repr(1 + k * 1e-8) for k in range(40)))
    model = cw.load(path)
    designs = {"wheel.J": [80.0, 90.0, 100.0]}
    with pytest.raises(cw.SimulationError) as local:
        cw.sweep(model, designs=designs, metrics=["final(wheel.w)"])
    with pytest.raises(cw.SimulationError) as distributed:
        cw.dask.sweep(client, model, designs, ["final(wheel.w)"], batch_size=1)
    assert str(distributed.value) == str(local.value)
    done = cli(
        "sweep",
        path,
        "--vary",
        "wheel.J=80:100:10",
        "--metric",
        "final(wheel.w)",
        "--out",
        tmp_path / "out",
        check=False,
    )
    assert str(distributed.value) == done.stderr.split("error: ", 1)[1].rstrip("\n")
