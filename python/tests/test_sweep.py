"""Sweeps equal the command line's sweeps and the single runs they are made of."""

from __future__ import annotations

import json

import numpy as np
import pytest

import clutchwork as cw
from conftest import GOOD, MODELS, cli, same_bits
from test_errors import CHATTER

METRICS = ["final(wheel.w)", "max(abs(der(motor.w)))", "integral(motor.w - wheel.w)"]


def test_a_sweep_equals_the_command_lines(out):
    path = GOOD / "lockup.toml"
    cli(
        "sweep",
        path,
        "--vary",
        "wheel.J=60:120:7.5",
        *[a for m in METRICS for a in ("--metric", m)],
        "--threads",
        "2",
        "--out",
        out,
    )
    native = json.loads((out / "sweep.json").read_text())
    values = [p["value"] for p in native["points"]]
    s = cw.sweep(cw.load(path), vary={"wheel.J": values}, metrics=METRICS, threads=2)
    assert s.metrics == METRICS and s.failed == 0 and len(s) == len(values) == 9
    assert same_bits(s["wheel.J"], values)
    for k, m in enumerate(METRICS):
        assert same_bits(s[m], [p["metrics"][k] for p in native["points"]]), m


def vehicle_designs(n: int) -> dict:
    rng = np.random.default_rng(7)
    w0 = rng.uniform(10, 60, n) * np.pi / 30
    return {
        "motor.rotor.w0": w0,
        "supply.k": 1.0115180827618238 * w0,
        "body.m": rng.uniform(700, 1300, n),
    }


def test_each_run_of_a_sweep_is_the_run_alone():
    model = cw.load(MODELS / "vehicle_clutch.toml")
    designs = vehicle_designs(6)
    s = cw.sweep(
        model,
        designs=designs,
        metrics=["final(motor.rotor.w)", "max(motor.la.i)", "argmax(motor.la.i)"],
    )
    for k in range(6):
        r = cw.simulate(model, params={p: v[k] for p, v in designs.items()})
        assert same_bits(s["final(motor.rotor.w)"][k], r["motor.rotor.w"][-1])
        assert same_bits(s["max(motor.la.i)"][k], r["motor.la.i"].max())
        assert same_bits(s["argmax(motor.la.i)"][k], r.time[np.argmax(r["motor.la.i"])])


def test_threads_do_not_change_the_results():
    model = cw.load(MODELS / "vehicle_clutch.toml")
    designs = vehicle_designs(8)
    one = cw.sweep(model, designs=designs, metrics=["max(motor.la.i)"], threads=1).to_pandas()
    two = cw.sweep(model, designs=designs, metrics=["max(motor.la.i)"], threads=2).to_pandas()
    assert same_bits(one["max(motor.la.i)"], two["max(motor.la.i)"])


def test_a_grid_runs_every_combination_first_parameter_slowest():
    model = cw.load(GOOD / "lockup.toml")
    s = cw.sweep(
        model,
        vary={"wheel.J": [60, 90], "motor.J": [0.5, 1, 2]},
        metrics=["final(wheel.w)"],
        stop=1.5,
    )
    assert list(s["wheel.J"]) == [60, 60, 60, 90, 90, 90]
    assert list(s["motor.J"]) == [0.5, 1, 2] * 2
    r = cw.simulate(model, params={"wheel.J": 90, "motor.J": 1}, stop=1.5)
    assert same_bits(s["final(wheel.w)"][4], r["wheel.w"][-1])
    df = s.to_pandas()
    assert list(df.columns) == ["wheel.J", "motor.J", "final(wheel.w)", "error"]
    assert df["error"].isna().all()
    pl = s.to_polars()
    assert pl.columns == list(df.columns)
    assert same_bits(pl["final(wheel.w)"].to_numpy(), s["final(wheel.w)"])
    assert pl["error"].null_count() == len(s)


def test_default_metrics_are_the_final_values_of_the_recorded_variables():
    s = cw.sweep(cw.load(GOOD / "lockup.toml"), vary={"wheel.J": [90]})
    assert s.metrics == ["final(motor.w)", "final(wheel.w)"]


def test_a_sweep_whose_every_run_fails_raises_the_command_lines_message(tmp_path):
    path = tmp_path / "chatter.toml"
    path.write_text(CHATTER % ", ".join(repr(1 + k * 1e-8) for k in range(40)))
    done = cli(
        "sweep",
        path,
        "--vary",
        "wheel.J=80:90:10",
        "--out",
        tmp_path / "out",
        "--metric",
        "final(wheel.w)",
        check=False,
    )
    assert done.returncode == 1
    with pytest.raises(cw.SimulationError) as caught:
        cw.sweep(cw.load(path), vary={"wheel.J": [80, 90]}, metrics=["final(wheel.w)"])
    assert str(caught.value) == done.stderr.split("error: ", 1)[1].rstrip("\n")


def test_design_values_are_checked_before_any_run():
    with pytest.raises(cw.ArgumentError, match="design row 1"):
        cw.sweep(
            cw.load(GOOD / "lockup.toml"), designs={"wheel.J": [90, -1]}, metrics=["final(wheel.w)"]
        )
    with pytest.raises(ValueError, match="differ in length"):
        cw.sweep(cw.load(GOOD / "lockup.toml"), designs={"wheel.J": [90, 1], "motor.J": [1]})
