"""The examples compute what they claim: Fig. 7 as the paper's study draws it, and the
Monte-Carlo's vehicle as the paper's."""

from __future__ import annotations

import importlib.util
import sys

import numpy as np
import pandas as pd

import clutchwork as cw
from conftest import MODELS, ROOT, cli


def example(name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / "python" / "examples" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def test_fig7_is_the_figure_of_the_command_line(tmp_path):
    fig7 = example("fig7")
    cli("figures", "--out", tmp_path)
    native = pd.read_csv(tmp_path / "fig7.csv")
    panels = sorted(native["panel"].unique())
    assert len(panels) == 3
    for engagement, values in fig7.fig7().items():
        for k, panel in enumerate(panels):
            curve = native[(native["panel"] == panel) & (native["series"] == engagement)]
            assert np.array_equal(curve["x"].to_numpy(), fig7.IDLE_RPM)
            np.testing.assert_allclose(
                values[:, k],
                curve["y"].to_numpy(),
                rtol=1e-6,
                atol=1e-9,
                err_msg=f"{engagement}: {panel}",
            )


def test_the_monte_carlo_vehicle_on_a_level_road_is_the_papers():
    mc = example("monte_carlo_dask")
    level = cw.simulate(mc.vehicle_on_a_grade())
    paper = cw.simulate(cw.load(MODELS / "vehicle_clutch.toml"))
    np.testing.assert_allclose(level.time, paper.time, rtol=0, atol=1e-12)
    for v in ["motor.la.i", "wheel.flange_a.w"]:
        np.testing.assert_allclose(level[v], paper[v], rtol=1e-9, atol=1e-9)
    # Its designs are in range and run.
    s = cw.sweep(mc.vehicle_on_a_grade(), designs=mc.designs(8), metrics=mc.METRICS)
    assert s.failed == 0 and len(s) == 8
