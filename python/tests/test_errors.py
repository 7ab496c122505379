"""Errors are exceptions carrying the command line's messages, file:line:column first."""

from __future__ import annotations

import re

import pytest

import clutchwork as cw
from conftest import BAD, GOOD, MODELS, ROOT, cli

BAD_FILES = sorted(p.relative_to(ROOT) for p in BAD.iterdir() if p.suffix in (".toml", ".json"))


def python_error(path) -> "cw.Error | None":
    try:
        cw.simulate(cw.load(path))
    except cw.Error as e:
        return e
    return None


@pytest.mark.parametrize("path", BAD_FILES, ids=str)
def test_a_bad_file_raises_the_command_lines_message(path, tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    done = cli("simulate", path, "--out", tmp_path, check=False)
    error = python_error(path)
    if done.returncode == 0:
        assert error is None, str(error)
        return
    assert error is not None
    printed = done.stderr[done.stderr.index("error: ") + len("error: ") :].rstrip("\n")
    assert str(error) == printed
    assert isinstance(
        error, cw.ArgumentError if done.returncode == 2 else (cw.ModelError, cw.SimulationError)
    )
    place = re.match(r"(.+?):(\d+):(\d+): ", printed)
    if place:
        assert (error.file, error.line, error.column) == (place[1], int(place[2]), int(place[3]))


def test_every_bad_file_is_an_error():
    # The comparison above is only worth something if the files do fail.
    assert len(BAD_FILES) > 60
    assert all(python_error(ROOT / p) is not None for p in BAD_FILES)


CHATTER = """
name = "chatter"
[components]
motor = { type = "Inertia", J = 0.5, w0 = 3 }
clutch = { type = "IdealClutch" }
command = { type = "BooleanSchedule", times = [%s] }
wheel = { type = "Inertia", J = 90 }
[connections]
"motor.flange_b" = "clutch.flange_a"
"clutch.flange_b" = "wheel.flange_a"
"command.y" = "clutch.engaged"
[simulation]
stop = 2
"""


def test_a_failed_run_raises_with_the_command_lines_message(tmp_path):
    # The clutch is switched 40 times within 4e-7 s: the Zeno guard stops the run.
    path = tmp_path / "chatter.toml"
    path.write_text(CHATTER % ", ".join(repr(1 + k * 1e-8) for k in range(40)))
    done = cli("simulate", path, "--out", tmp_path / "out", check=False)
    assert done.returncode == 1
    with pytest.raises(cw.SimulationError) as caught:
        cw.simulate(cw.load(path))
    assert str(caught.value) == done.stderr.split("error: ", 1)[1].rstrip("\n")
    assert "the simulation failed" in str(caught.value) and "clutch" in str(caught.value)


def test_a_model_composed_in_python_names_the_part_at_fault():
    m = cw.Model("m").add("motor", "Inertai", J=0.5)
    with pytest.raises(cw.ModelError, match=r"did you mean 'Inertia'"):
        m.build()
    m = cw.Model("m").add("motor", "Inertia", J=-1)
    with pytest.raises(cw.ModelError) as caught:
        m.build()
    assert (
        caught.value.line == 4 and "motor" in str(caught.value) and '"J": -1' in str(caught.value)
    )
    m = (
        cw.Model("m")
        .add("motor", "Inertia")
        .add("wheel", "Inertia")
        .connect("motor.flange_b", "wheel.flange")
    )
    with pytest.raises(cw.ModelError, match=r"wheel\.flange"):
        cw.simulate(m)


def test_values_that_break_a_relation_between_parameters_are_refused():
    model = cw.load(MODELS / "vehicle_clutch.toml")
    message = (
        "road: parameter 'f_static' = 0.03 is invalid: it must be at least f_dynamic = 0.05"
    )
    with pytest.raises(cw.ArgumentError, match=re.escape(f"params: {message}")):
        cw.simulate(model, params={"road.f_dynamic": 0.05})
    with pytest.raises(cw.ArgumentError, match=re.escape(f"design row 1: {message}")):
        cw.sweep(model, vary={"road.f_dynamic": [0.02, 0.05]}, metrics=["final(body.v)"])
    # Both changed together, in order: the run goes.
    cw.simulate(model, params={"road.f_dynamic": 0.05, "road.f_static": 0.06}, stop=2.0)


def test_arguments_the_model_rejects_name_the_nearest():
    model = cw.load(GOOD / "lockup.toml")
    with pytest.raises(cw.ArgumentError, match=r"unknown option 'stpo' \(did you mean 'stop'\?\)"):
        cw.simulate(model, stpo=3)
    with pytest.raises(cw.ArgumentError, match=r"params\['wheel\.JJ'\].*'wheel\.J'"):
        cw.simulate(model, params={"wheel.JJ": 3})
    with pytest.raises(cw.ArgumentError, match=r"params\['wheel\.J'\]"):
        cw.simulate(model, params={"wheel.J": -3})
    with pytest.raises(cw.ArgumentError, match="stop time"):
        cw.simulate(model, stop=-1.0)
    with pytest.raises(cw.ArgumentError, match="wheel.ww"):
        cw.simulate(model, record=["wheel.ww"])
    with pytest.raises(cw.ArgumentError, match="unknown function 'maxx'"):
        cw.sweep(model, vary={"wheel.J": [1.0]}, metrics=["maxx(wheel.w)"])
    with pytest.raises(cw.ArgumentError, match="--set motor.JJ"):
        cw.load(GOOD / "lockup.toml", set={"motor.JJ": 1})
    with pytest.raises(cw.ModelError, match="cannot read the model file"):
        cw.load(GOOD / "missing.toml")
