"""clutchwork's FMUs in a real importer, FMPy: each validates, and FMPy's runs match the
command line's own, for FMI 2.0 and 3.0; bad use is answered with fmiError and a message.

Run by scripts/test-fmi, which builds the command line and the FMU library and passes them
as CLUTCHWORK_CLI and CLUTCHWORK_FMI_LIBRARY."""

import csv
import os
import pathlib
import subprocess
import threading
from ctypes import byref

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
)
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

ROOT = pathlib.Path(__file__).resolve().parents[3]
MODELS = ROOT / "models" / "data" / "models"
CLI = os.environ["CLUTCHWORK_CLI"]
LIBRARY = os.environ["CLUTCHWORK_FMI_LIBRARY"]
# The tolerance of both runs: tight enough that the FMU's restarts at every communication
# point move the trajectories far less than the comparison's 1e-6 of each output's range.
RTOL, ATOL = 1e-9, 1e-11
VERSIONS = ["2", "3"]


def export(model, fmi, out_dir, *sets):
    fmu = out_dir / f"{pathlib.Path(model).stem}_{fmi}.fmu"
    args = [CLI, "fmu", str(model), "--out", str(fmu), "--fmi", fmi, "--library", LIBRARY]
    for s in sets:
        args += ["--set", s]
    subprocess.run(args, check=True, capture_output=True, text=True)
    return fmu


def native(model, out_dir, *sets, rtol=RTOL, row="later"):
    """The command line's run at `rtol` (its absolute tolerance scaled with it, as the FMU
    scales the file's): {name: (times, values)}, of an event's two rows the `row` one (the
    later one: the values after the event, as an FMU gives them after a step that ends at
    an event; the earlier one where FMPy samples before it sets an input at that time)."""
    out = out_dir / f"native_{pathlib.Path(model).stem}_{len(list(out_dir.iterdir()))}"
    atol = ATOL * rtol / RTOL
    args = [CLI, "simulate", str(model), "--out", str(out), "--rtol", str(rtol), "--atol", str(atol)]
    for s in sets:
        args += ["--set", s]
    subprocess.run(args, check=True, capture_output=True, text=True)
    with open(out / "results.csv") as f:
        rows = list(csv.reader(f))
    names, data = rows[0], np.array(rows[1:], dtype=float)
    if row == "later":
        keep = np.append(data[1:, 0] != data[:-1, 0], True)
    else:
        keep = np.insert(data[1:, 0] != data[:-1, 0], 0, True)
    data = data[keep]
    return {n: (data[:, 0], data[:, k]) for k, n in enumerate(names) if k > 0}


def assert_matches(result, reference, tolerance=1e-6, on_grid=0.9):
    """Every output of the FMU's `result` within `tolerance` of its range of the native
    run's, at the times both sampled (at least the fraction `on_grid` of the FMU's)."""
    for name, (times, values) in reference.items():
        assert name in result.dtype.names, name
        exact = np.isin(result["time"], times)
        assert exact.sum() >= on_grid * len(result), "the outputs are sampled on the native grid"
        at = values[np.searchsorted(times, result["time"][exact])]
        scale = max(values.max() - values.min(), 1e-12)
        error = np.abs(result[name][exact] - at).max() / scale
        assert error <= tolerance, f"{name}: {error:.3g} of its range"


@pytest.fixture(scope="module")
def out_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("fmu")


# The shipped model files, with the tolerance of both runs. The MSL vehicles' rolling force,
# regularised over 1 mm/s, multiplies the error of the speed by about 1e4 N/(m/s) near rest:
# at 1e-9 the command line's force is off by 6.8e-6 of its range (against a run at 1e-12; the
# FMU's, which stops at every 5 ms point, by 5.6e-8), at 1e-11 by less than 1e-6.
SHIPPED = [
    ("vehicle_clutch.toml", RTOL),
    ("vehicle_direct.toml", RTOL),
    ("rig_clutch.toml", RTOL),
    ("rig_direct.toml", RTOL),
    ("msl_backlash.toml", RTOL),
    ("msl_coupled_clutches.toml", RTOL),
    ("msl_dcpm_start.toml", RTOL),
    ("msl_simple_gear_shift.toml", RTOL),
    ("msl_dcee_start.toml", RTOL),
    ("msl_lossy_gear_demo1.toml", RTOL),
    ("msl_lossy_gear_demo2.toml", RTOL),
    ("msl_vehicle.toml", 1e-11),
    ("vehicle_drive.toml", RTOL),
]


@pytest.mark.parametrize("fmi", VERSIONS)
@pytest.mark.parametrize("model,rtol", SHIPPED)
def test_a_shipped_model_exports_validates_and_runs_as_natively(model, rtol, fmi, out_dir):
    fmu = export(MODELS / model, fmi, out_dir)
    assert validate_fmu(str(fmu)) == []
    description = read_model_description(str(fmu))
    step = float(description.defaultExperiment.stepSize)
    result = simulate_fmu(str(fmu), relative_tolerance=rtol, output_interval=step)
    assert_matches(result, native(MODELS / model, out_dir, rtol=rtol))


@pytest.mark.parametrize("fmi", VERSIONS)
def test_parameters_set_by_the_importer_are_those_of_the_command_line(fmi, out_dir):
    model = MODELS / "vehicle_clutch.toml"
    fmu = export(model, fmi, out_dir)
    # A parameter of the file (the model is rebuilt) and one of a component.
    start = {"w_idle": 0.0, "road.f_dynamic": 0.02}
    result = simulate_fmu(str(fmu), relative_tolerance=RTOL, output_interval=0.01, start_values=start)
    reference = native(model, out_dir, "w_idle=0", "road.f_dynamic=0.02")
    assert_matches(result, reference)
    assert result["motor.rotor.w"][0] == 0.0


@pytest.mark.parametrize("fmi", VERSIONS)
def test_the_lock_up_inside_a_long_step_and_a_step_over_the_whole_run(fmi, out_dir):
    model = MODELS / "vehicle_clutch.toml"
    fmu = export(model, fmi, out_dir)
    reference = native(model, out_dir)
    # The clutch locks at 1 s, inside the step from 0.9 to 1.2; then one step to the end.
    for interval in [0.3, 20.0]:
        result = simulate_fmu(str(fmu), relative_tolerance=RTOL, output_interval=interval)
        # FMPy's multiples of 0.3 are not all those of the native 0.01.
        assert_matches(result, reference, on_grid=0.5)
    times, w = reference["motor.rotor.w"]
    # Momentum at the lock-up (eq. 12): J_e·w_idle shared with the vehicle's inertia.
    assert w[np.searchsorted(times, 1.0)] == pytest.approx(0.5 * np.pi / (0.5 + 1000 * 0.3**2), rel=1e-9)


class Recorder:
    """An FMU's log: (status, category, message)."""

    def __init__(self):
        self.messages = []

    def fmi2(self):
        def log(env, name, status, category, message):
            self.messages.append((status, category.decode(), message.decode()))

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(log)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(lambda n, s: None)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(lambda p: None)
        from fmpy.logging import addLoggerProxy

        addLoggerProxy(byref(callbacks))
        return callbacks

    def fmi3(self, env, status, category, message):
        self.messages.append((status, category.decode(), message.decode()))

    def last(self):
        return self.messages[-1] if self.messages else None


def slave(fmu, fmi, log, name="instance", logging=False):
    """An instantiated FMU: (the slave, the value references by name)."""
    description = read_model_description(str(fmu))
    directory = extract(str(fmu))
    vrs = {v.name: v.valueReference for v in description.modelVariables}
    if fmi == "2":
        s = FMU2Slave(guid=description.guid, unzipDirectory=directory,
                      modelIdentifier=description.coSimulation.modelIdentifier, instanceName=name)
        s.instantiate(callbacks=log.fmi2(), loggingOn=logging)
    else:
        s = FMU3Slave(guid=description.guid, unzipDirectory=directory,
                      modelIdentifier=description.coSimulation.modelIdentifier, instanceName=name)
        s.instantiate(loggingOn=logging, logMessage=log.fmi3)
    return s, vrs


def initialise(s, fmi, start=0.0, stop=20.0, tolerance=RTOL):
    if fmi == "2":
        s.setupExperiment(tolerance=tolerance, startTime=start, stopTime=stop)
        s.enterInitializationMode()
    else:
        s.enterInitializationMode(tolerance=tolerance, startTime=start, stopTime=stop)
    s.exitInitializationMode()


def refused(call, log, words):
    with pytest.raises(FMICallException) as e:
        call()
    assert e.value.status == 3
    status, category, message = log.last()
    assert (status, category) == (3, "logStatusError")
    assert words in message, message


@pytest.mark.parametrize("fmi", VERSIONS)
def test_bad_use_is_an_error_with_a_message_and_the_fmu_lives_on(fmi, out_dir):
    fmu = export(MODELS / "vehicle_clutch.toml", fmi, out_dir)
    log = Recorder()
    s, vrs = slave(fmu, fmi, log)
    real = (lambda vr: s.getReal([vr])) if fmi == "2" else (lambda vr: s.getFloat64([vr]))
    set_real = (lambda vr, v: s.setReal([vr], [v])) if fmi == "2" else (lambda vr, v: s.setFloat64([vr], [v]))
    refused(lambda: s.doStep(0.0, 0.01), log, "DoStep is not allowed before initialisation")
    refused(lambda: real(vrs["motor.la.i"]), log, "not allowed before initialisation")
    refused(lambda: set_real(vrs["motor.la.i"], 1.0), log, "'motor.la.i' is an output: only parameters and inputs can be set")
    refused(lambda: set_real(vrs["road.f_dynamic"], -1.0), log, "road: parameter 'f_dynamic' = -1 is invalid")
    initialise(s, fmi)
    refused(lambda: real(999999), log, "value reference 999999 is not a variable of this FMU")
    refused(lambda: set_real(vrs["w_idle"], 1.0), log, "parameter 'w_idle' of the model file is fixed")
    refused(lambda: s.doStep(0.0, -0.01), log, "the communication step -0.01 must be positive")
    refused(lambda: s.doStep(0.0, 0.0), log, "the communication step 0 must be positive")
    s.doStep(0.0, 0.5)
    refused(lambda: s.doStep(0.2, 0.1), log, "cannot go back")
    refused(lambda: s.doStep(0.5, 30.0), log, "goes past the stop time 20")
    if fmi == "2":
        refused(lambda: s.getFMUstate(), log, "canGetAndSetFMUstate is false")
        refused(lambda: s.getBoolean([vrs["motor.la.i"]]), log, "'motor.la.i' is not a Boolean variable")
    else:
        refused(lambda: s.getFMUState(), log, "canGetAndSetFMUState is false")
        refused(lambda: s.getBoolean([vrs["motor.la.i"]]), log, "'motor.la.i' is not a Boolean variable")
        refused(lambda: s.enterEventMode(), log, "no event mode")
    # After all of it the run goes on as if nothing had happened.
    s.doStep(0.5, 0.7)
    times, w = native(MODELS / "vehicle_clutch.toml", out_dir)["motor.rotor.w"]
    assert real(vrs["motor.rotor.w"])[0] == pytest.approx(w[np.searchsorted(times, 1.2)], rel=1e-6)
    s.terminate()
    s.freeInstance()


@pytest.mark.parametrize("fmi", VERSIONS)
def test_a_wrong_token_or_model_exchange_is_refused_at_instantiation(fmi, out_dir):
    fmu = export(MODELS / "vehicle_clutch.toml", fmi, out_dir)
    description = read_model_description(str(fmu))
    directory = extract(str(fmu))
    identifier = description.coSimulation.modelIdentifier
    log = Recorder()
    if fmi == "2":
        s = FMU2Slave(guid="{00000000-0000-0000-0000-000000000000}", unzipDirectory=directory,
                      modelIdentifier=identifier, instanceName="wrong")
        with pytest.raises(Exception, match="Failed to instantiate"):
            s.instantiate(callbacks=log.fmi2())
    else:
        s = FMU3Slave(guid="{00000000-0000-0000-0000-000000000000}", unzipDirectory=directory,
                      modelIdentifier=identifier, instanceName="wrong")
        with pytest.raises(Exception):
            s.instantiate(logMessage=log.fmi3)
    assert "the description and the model disagree" in log.last()[2]


def run_steps(s, fmi, vrs, names, steps, h, start=0.0):
    get = s.getReal if fmi == "2" else s.getFloat64
    rows = []
    for k in range(steps):
        s.doStep(start + k * h, h)
        rows.append(get([vrs[n] for n in names]))
    return np.array(rows)


@pytest.mark.parametrize("fmi", VERSIONS)
def test_instances_interleaved_in_threads_and_reset_each_run_as_alone(fmi, out_dir):
    fmu = export(MODELS / "vehicle_clutch.toml", fmi, out_dir)
    names = ["motor.la.i", "motor.rotor.w"]
    set_real = "setReal" if fmi == "2" else "setFloat64"

    def one(w_idle):
        log = Recorder()
        s, vrs = slave(fmu, fmi, log, name=f"w{w_idle}")
        getattr(s, set_real)([vrs["w_idle"]], [w_idle])
        initialise(s, fmi, stop=3.0)
        rows = run_steps(s, fmi, vrs, names, 300, 0.01)
        return s, vrs, rows

    alone = {w: one(w) for w in [1.0, 5.0]}
    results = {}

    def worker(w):
        results[w] = one(w)[2]

    threads = [threading.Thread(target=worker, args=(w,)) for w in [1.0, 5.0]]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for w, (s, vrs, rows) in alone.items():
        np.testing.assert_array_equal(results[w], rows)
        # Reset: the defaults again, the run the same.
        s.reset()
        getattr(s, set_real)([vrs["w_idle"]], [w])
        initialise(s, fmi, stop=3.0)
        np.testing.assert_array_equal(run_steps(s, fmi, vrs, names, 300, 0.01), rows)
        s.terminate()
        s.freeInstance()
    assert not np.array_equal(results[1.0], results[5.0])


@pytest.mark.parametrize("fmi", VERSIONS)
def test_events_are_logged_when_asked(fmi, out_dir):
    fmu = export(MODELS / "vehicle_clutch.toml", fmi, out_dir)
    log = Recorder()
    s, vrs = slave(fmu, fmi, log, logging=True)
    initialise(s, fmi)
    s.doStep(0.0, 2.0)
    events = [m for st, c, m in log.messages if c == "logEvents"]
    lock = [m for m in events if m.startswith("t = 1 s: time event; clutch: open -> locked")]
    assert len(lock) == 1, events
    # What the lock-up loses: ½·J_e·J_v/(J_e + J_v)·w_idle², J_v = M·r_w² = 90 kg·m².
    lost = float(lock[0].split("; ")[-1].removesuffix(" J lost"))
    assert lost == pytest.approx(0.5 * 0.5 * 90 / 90.5 * np.pi**2, rel=1e-12)
    s.terminate()
    s.freeInstance()


DATA = ROOT / "fmi" / "tests" / "data"


def inputs(rows, names):
    """FMPy's input signals: a structured array of (time, values...)."""
    dtype = [("time", np.float64)] + [(n, np.float64 if n == "voltage" else np.bool_) for n in names]
    return np.array([tuple(r) for r in rows], dtype=dtype)


def renamed(reference, prefix):
    return {name[len(prefix):]: v for name, v in reference.items()}


@pytest.mark.parametrize("fmi", VERSIONS)
def test_an_input_stepped_by_the_importer_is_the_step_in_the_model(fmi, out_dir):
    fmu = export(DATA / "input_driven.toml", fmi, out_dir)
    assert validate_fmu(str(fmu)) == []
    description = read_model_description(str(fmu))
    real = "Real" if fmi == "2" else "Float64"
    assert [(v.name, v.type) for v in description.modelVariables if v.causality == "input"] == [
        ("voltage", real),
        ("engaged", "Boolean"),
    ]
    # 10 V from 0.5 s, the clutch engaged at 1 s: each an event at its communication point.
    signals = inputs(
        [(0, 0, False), (0.5, 0, False), (0.5, 10, False), (1, 10, False), (1, 10, True), (2, 10, True)],
        ["voltage", "engaged"],
    )
    result = simulate_fmu(str(fmu), relative_tolerance=RTOL, output_interval=0.01, input=signals)
    # FMPy samples the outputs at a communication point before it sets the inputs there.
    model = DATA / "input_driven_native.toml"
    assert_matches(result, renamed(native(model, out_dir, row="earlier"), "drive."))
    # The lock-up at 1 s conserved momentum: the motor's speed shared with the load, as
    # the next point shows (FMPy's row at 1 s is before the input).
    after = renamed(native(model, out_dir), "drive.")
    times, w = after["load.w"]
    k = np.searchsorted(times, 1.0)
    assert w[k] == pytest.approx(0.5 / 2.5 * result["motor.rotor.w"][100], rel=1e-6)
    assert result["load.w"][101] == pytest.approx(w[k + 1], rel=1e-6)


@pytest.mark.parametrize("fmi", VERSIONS)
def test_a_ramp_the_importer_holds_over_each_step_is_that_staircase_in_the_model(fmi, out_dir, tmp_path):
    fmu = export(DATA / "input_driven.toml", fmi, out_dir)
    # A ramp of the voltage from 0 at 0.2 s to 10 V at 1.2 s, sampled by FMPy at each
    # communication point and held over the step: natively, a table of that staircase.
    h = 0.01
    times = np.round(np.arange(0, 2 + h / 2, h), 10)
    ramp = np.clip((times - 0.2) / 1.0, 0, 1) * 10
    signals = inputs([(t, v, True) for t, v in zip(times, ramp)], ["voltage", "engaged"])
    result = simulate_fmu(str(fmu), relative_tolerance=RTOL, output_interval=h, input=signals)
    stairs_t, stairs_v = [0.0], [0.0]
    for t, v in zip(times[1:], ramp[1:]):
        if v != stairs_v[-1]:
            stairs_t += [t, t]
            stairs_v += [stairs_v[-1], v]
    twin = tmp_path / "staircase.toml"
    twin.write_text(f"""
name = "staircase"
[include.drive]
file = "{DATA / 'input_driven.toml'}"
[components]
voltage = {{ type = "TimeTable", times = {[float(t) for t in stairs_t]}, values = {[float(v) for v in stairs_v]} }}
command = {{ type = "BooleanSchedule", initial = true }}
[connections]
"voltage.y" = "drive.voltage"
"command.y" = "drive.engaged"
[simulation]
stop = "2 s"
interval = "10 ms"
record = ["drive.motor.la.i", "drive.motor.rotor.w", "drive.load.w"]
""")
    assert_matches(result, renamed(native(twin, out_dir, row="earlier"), "drive."))


@pytest.mark.parametrize("fmi", VERSIONS)
def test_a_tunable_parameter_set_between_steps_is_an_event_there(fmi, out_dir):
    fmu = export(MODELS / "vehicle_clutch.toml", fmi, out_dir)
    description = read_model_description(str(fmu))
    tunable = {v.name: v.variability for v in description.modelVariables if v.causality == "parameter"}
    assert (tunable["road.f_dynamic"], tunable["w_idle"]) == ("tunable", "fixed")
    names = ["motor.la.i", "motor.rotor.w"]
    runs = []
    for change in [False, True]:
        log = Recorder()
        s, vrs = slave(fmu, fmi, log, logging=True)
        initialise(s, fmi, stop=10.0)
        set_real = s.setReal if fmi == "2" else s.setFloat64
        rows = run_steps(s, fmi, vrs, names, 500, 0.01)
        if change:
            set_real([vrs["road.f_dynamic"]], [0.025])
        rows = np.vstack([rows, run_steps(s, fmi, vrs, names, 500, 0.01, start=5.0)])
        runs.append((rows, log))
        s.terminate()
        s.freeInstance()
    (same, _), (changed, log) = runs
    np.testing.assert_array_equal(same[:500], changed[:500])
    # More rolling resistance from 5 s: the vehicle is slower at 10 s.
    assert changed[-1, 1] < same[-1, 1] - 1e-3
    events = [m for st, c, m in log.messages if c == "logEvents"]
    assert any(m.startswith("t = 5 s: input event") for m in events), events

