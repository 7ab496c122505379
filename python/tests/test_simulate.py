"""Runs from Python equal the command line's to the bit, for the same model and options."""

from __future__ import annotations

import pickle
import threading
import time

import numpy as np
import pytest

import clutchwork as cw
from conftest import BAD, GOOD, MODELS, cli, cli_simulate, same_bits


def assert_same(result: cw.SimResult, native: dict) -> None:
    """`result` is the command line's `results.json`, value for value and bit for bit."""
    assert result.variables == native["variables"]
    assert same_bits(result.time, native["time"])
    for name, column in zip(native["variables"], native["columns"]):
        assert same_bits(result[name], column), name
    assert len(result.events) == len(native["events"])
    for e, n in zip(result.events, native["events"]):
        assert same_bits(e.time, n["time"])
        assert e.kind == n["kind"].lower()
        assert list(e.causes) == n["causes"]
        assert [(t.component, t.transition, t.from_mode, t.to_mode) for t in e.transitions] == [
            (t["component"], t["transition"], t["from"], t["to"]) for t in n["transitions"]
        ]
        assert e.impulses == dict(n["impulses"])
        assert same_bits(e.energy_lost, n["energy_lost"])
    assert result.stats == native["stats"]
    ledger = native["energy"]
    assert list(result.energy.components) == [c["component"] for c in ledger["components"]]
    for c in ledger["components"]:
        for key, value in c.items():
            mine = getattr(result.energy.components[c["component"]], key)
            assert mine == value if key == "component" else same_bits(mine, value), key
    assert same_bits(result.energy.throughput, ledger["throughput"])
    assert same_bits(result.energy.residual, ledger["residual"])


@pytest.mark.parametrize(
    "path",
    [
        GOOD / "lockup.toml",
        GOOD / "lockup.json",
        GOOD / "nested.toml",
        MODELS / "vehicle_clutch.toml",
    ],
)
@pytest.mark.filterwarnings("ignore::clutchwork.ModelWarning")
def test_a_file_runs_as_on_the_command_line(path, out):
    assert_same(cw.simulate(cw.load(path)), cli_simulate(path, out))


def test_warnings_are_the_command_lines(out):
    printed = cli("simulate", GOOD / "nested.toml", "--out", out).stderr
    with pytest.warns(cw.ModelWarning) as caught:
        cw.load(GOOD / "nested.toml")
    assert len(caught) == 2
    assert "\n".join(f"warning: {w.message}" for w in caught) == printed.rstrip("\n")


@pytest.mark.parametrize(
    "name, text",
    [
        (
            "aliased.toml",
            "[components]\nwave = { type = \"Sine\", frequency = \"60 Hz\" }\n"
            "drive = { type = \"TorqueSource\" }\nload = { type = \"Inertia\" }\n"
            "[connections]\n\"wave.y\" = \"drive.tau\"\n\"drive.flange\" = \"load.flange_a\"\n"
            "[simulation]\nstop = 1\ninterval = \"10 ms\"\nrecord = [\"load.w\"]\n",
        ),
        (
            # BDF stops on L/R = 5e-13 s and ESDIRK34 completes the run.
            "retried.toml",
            (BAD / "inductance_out_of_scale.toml").read_text().replace("L = 1e-30", "L = 1e-12"),
        ),
    ],
)
def test_a_run_warns_as_the_command_line_does(name, text, tmp_path, out):
    path = tmp_path / name
    path.write_text(text)
    printed = cli("simulate", path, "--out", out).stderr
    assert printed.startswith("warning: ")
    with pytest.warns(cw.SimulationWarning) as caught:
        result = cw.simulate(cw.load(path))
    assert "\n".join(f"warning: {w.message}" for w in caught) == printed.rstrip("\n")
    assert result.warnings == [str(w.message) for w in caught]


def test_options_given_from_python_run_as_the_same_options_in_the_file(tmp_path, out):
    text = (MODELS / "vehicle_clutch.toml").read_text()
    assert "rtol = 1e-6" in text and 'stop = "20 s"' in text
    changed = tmp_path / "vehicle.toml"
    changed.write_text(
        text.replace("rtol = 1e-6", "rtol = 1e-9").replace('stop = "20 s"', 'stop = "5 s"')
    )
    result = cw.simulate(cw.load(MODELS / "vehicle_clutch.toml"), rtol=1e-9, stop=5.0)
    assert_same(result, cli_simulate(changed, out))
    # The file's own options are not changed by a run that overrides them.
    assert_same(
        cw.simulate(cw.load(MODELS / "vehicle_clutch.toml")),
        cli_simulate(MODELS / "vehicle_clutch.toml", out),
    )


def test_parameters_set_for_a_run_equal_the_command_lines_set(out):
    path = MODELS / "vehicle_clutch.toml"
    w0 = 40 * np.pi / 30
    model = cw.load(path)
    result = cw.simulate(model, params={"motor.rotor.w0": w0, "supply.k": 1.0115180827618238 * w0})
    assert_same(
        result,
        cli_simulate(path, out, f"motor.rotor.w0={w0!r}", f"supply.k={1.0115180827618238 * w0!r}"),
    )
    # And as keys of the file, loaded with `set`.
    assert_same(
        cw.simulate(cw.load(path, set={"motor.rotor.w0": w0, "supply.k": 1.0115180827618238 * w0})),
        cli_simulate(path, out, f"motor.rotor.w0={w0!r}", f"supply.k={1.0115180827618238 * w0!r}"),
    )


def test_keys_set_with_units_equal_the_command_lines(out):
    path = GOOD / "lockup.toml"
    result = cw.simulate(cw.load(path, set={"motor.w0": "45 rpm", "clutch.capacity": "20 N.m"}))
    assert_same(result, cli_simulate(path, out, "motor.w0=45 rpm", "clutch.capacity=20 N.m"))


def test_a_model_composed_in_python_runs_as_its_file():
    m = cw.Model("lockup")
    m.add("motor", "Inertia", J=0.5, w0="30 rpm")
    m.add("clutch", "IdealClutch")
    m.add("command", "BooleanSchedule", times=["1 s"])
    m.add("wheel", "Inertia", J=np.float64(90.0))
    m.connect("motor.flange_b", "clutch.flange_a").connect("clutch.flange_b", "wheel.flange_a")
    m.connect("command.y", "clutch.engaged")
    m.expose("shaft", "wheel.flange_b")
    m.simulation(stop="2 s", interval="10 ms", record=["motor.w", "wheel.w"])
    from_file = cw.simulate(cw.load(GOOD / "lockup.toml"))
    composed = cw.simulate(m)
    assert composed.variables == from_file.variables
    assert same_bits(composed.time, from_file.time)
    for v in from_file:
        assert same_bits(composed[v], from_file[v])
    assert composed.events == from_file.events
    # The JSON it is built from is a model file of its own.
    assert same_bits(
        cw.simulate(cw.loads(m.to_json(), format="json"))["wheel.w"], from_file["wheel.w"]
    )


def test_text_runs_as_its_file():
    path = GOOD / "lockup.toml"
    a, b = cw.simulate(cw.loads(path.read_text())), cw.simulate(cw.load(path))
    assert same_bits(a.time, b.time) and same_bits(a["wheel.w"], b["wheel.w"])


def test_result_carries_units_events_and_frames():
    model = cw.load(GOOD / "lockup.toml")
    r = cw.simulate(model)
    assert r.units == {v: model.unit(v) for v in r.variables}
    assert r.units["wheel.w"] == "rad/s"
    assert model.variables["wheel.w"] == "rad/s"
    lock = next(e for e in r.events if any(t.to_mode == "locked" for t in e.transitions))
    # The lock-up of eq. (12) dissipates J_e J_v (w_e - w_v)^2 / (2 (J_e + J_v)).
    w0 = np.pi
    assert lock.energy_lost == pytest.approx(0.5 * 90 * w0**2 / (2 * 90.5), rel=1e-9)
    assert lock.impulses and lock.kind == "time"
    df = r.to_pandas()
    assert list(df.columns) == ["time", *r.variables]
    assert same_bits(df["time"].to_numpy(), r.time)
    assert same_bits(df["wheel.w"].to_numpy(), r["wheel.w"])
    pl = r.to_polars()
    assert pl.columns == ["time", *r.variables]
    for v in r.variables:
        assert same_bits(pl[v].to_numpy(), r[v]), v
    assert r.stats["steps"] > 0
    with pytest.raises(KeyError, match="did not record 'wheel.ww'"):
        r["wheel.ww"]


def test_a_model_pickles_as_its_text_and_runs_the_same():
    model = cw.load(MODELS / "vehicle_clutch.toml", set={"clutch.capacity": "100 N.m"})
    again = pickle.loads(pickle.dumps(model))
    assert again.parameters == model.parameters
    a, b = cw.simulate(model), cw.simulate(again)
    assert same_bits(a.time, b.time) and same_bits(a["motor.la.i"], b["motor.la.i"])


def test_the_cache_budget_bounds_what_a_system_keeps_not_its_results():
    model = cw.load(MODELS / "vehicle_clutch.toml")
    assert model.cache_budget == 128 * 2**20
    kept = cw.simulate(model)
    bounded = cw.load(MODELS / "vehicle_clutch.toml")
    bounded.set_cache_budget(0)
    assert bounded.cache_budget == 0
    r = cw.simulate(bounded)
    assert same_bits(r.time, kept.time) and same_bits(r["motor.la.i"], kept["motor.la.i"])
    # Every mode the run met stays without a budget; with 0, only the last piece compiled.
    assert 0 < bounded.cached_bytes < model.cached_bytes
    assert pickle.loads(pickle.dumps(bounded)).cache_budget == 0
    with pytest.raises(cw.ArgumentError, match="at least 0, not -1"):
        bounded.set_cache_budget(-1)
    assert bounded.cache_budget == 0


def test_list_types_gives_the_command_lines_descriptions():
    printed = cli("list").stdout
    types = cw.list_types()
    heads = [
        line.split(" (")[0] for line in printed.splitlines() if line and not line.startswith(" ")
    ]
    assert list(types) == [h for h in heads if h in types]
    assert {"Inertia", "IdealClutch", "DcPmMachine", "GradeForce"} <= set(types)
    for name, description in types.items():
        assert description.startswith(f"{name} (")
        assert "\n  connectors: " in description
        assert f"{description}\n" in printed


def chain(n: int, stop: float) -> cw.Model:
    """n inertias coupled by spring-dampers, the first one turning: a run of many steps."""
    m = cw.Model("chain")
    for k in range(n):
        m.add(f"j{k}", "Inertia", J=1.0, w0=1.0 if k == 0 else 0.0)
    for k in range(n - 1):
        m.add(f"s{k}", "SpringDamper", c=1e4, d=1.0)
        m.connect(f"j{k}.flange_b", f"s{k}.flange_a").connect(f"s{k}.flange_b", f"j{k + 1}.flange_a")
    return m.simulation(stop=stop, record=[f"j{n - 1}.w"])


def longest_pause_while(call) -> tuple:
    """Runs `call` in another thread while this one ticks: the run's duration and the
    longest this thread waited between two ticks. A run that held the GIL would stop the
    ticks for as long as it ran."""
    done = threading.Event()
    took = []

    def run():
        clock = time.perf_counter()
        try:
            call()
        finally:
            took.append(time.perf_counter() - clock)
            done.set()

    worker = threading.Thread(target=run)
    ticks = [time.perf_counter()]
    worker.start()
    while not done.is_set():
        time.sleep(0.001)
        ticks.append(time.perf_counter())
    worker.join()
    return took[0], float(np.diff(ticks).max())


@pytest.mark.parametrize("entry", ["simulate", "sweep"])
def test_runs_release_the_gil(entry):
    system = chain(50, stop=4.0).build()
    if entry == "simulate":
        duration, pause = longest_pause_while(lambda: cw.simulate(system))
    else:
        duration, pause = longest_pause_while(
            lambda: cw.sweep(system, vary={"j0.J": [1.0, 1.5]}, threads=1)
        )
    assert duration > 0.2, "the run is too short to tell"
    assert pause < duration / 4, f"Python stopped for {pause:.3f} s of a {duration:.3f} s run"
