"""The paper's Fig. 7 from Python: the vehicle's clutch start swept over the idle speed,
with the paper's ideal (impulsive) clutch and with a finite engagement (a clutch that
slips under twice the rated torque), and three indices of each start: the armature
current just after lock-up, the largest jerk of the vehicle and the peak current.

    python python/examples/fig7.py [OUT.png]

The model is the paper's vehicle as the repository ships it
(models/data/models/vehicle_clutch.toml). The idle speed is two parameters of the built
model, the motor's initial speed and the idle voltage K·ω₀, so every run reuses the modes
compiled once. The indices follow models/src/metrics.rs: per unit of the rated current
(56 A) and of the recommended jerk limit (10 m/s³), jerk by backward second differences
of the wheel's linear speed resampled at 100 Hz.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import clutchwork as cw

VEHICLE = Path(__file__).resolve().parents[2] / "models" / "data" / "models" / "vehicle_clutch.toml"
K = 1.0115180827618238  # the motor constant (V·s/rad): (60 V − 56 A · 0.05 Ω) / 540 r/min
RATED_CURRENT = 56.0  # A
RADIUS = 0.3  # m
JERK_BASE = 10.0  # m/s³
START, STOP, H = 1.0, 20.0, 0.01  # the start, the end of the starting period, 100 Hz
IDLE_RPM = 10.0 + 2.5 * np.arange(25)  # the paper's idle speeds, 10 to 70 r/min
ENGAGEMENTS = {"ideal clutch": None, "finite engagement": 2 * K * RATED_CURRENT}


def resample(t: np.ndarray, y: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Linear between samples, the value after an event at an event instant."""
    k = np.clip(np.searchsorted(t, grid, side="right"), 1, len(t) - 1)
    t0, t1 = t[k - 1], t[k]
    return np.where(grid >= t[-1], y[-1], y[k - 1] + (y[k] - y[k - 1]) * (grid - t0) / (t1 - t0))


def indices(result: cw.SimResult) -> tuple:
    """Lock-up current (p.u.), max jerk (p.u. of 10 m/s³) and peak current (p.u.)."""
    t, i = result.time, result["motor.la.i"]
    locked = [
        e.time
        for e in result.events
        if e.time >= START
        and any(x.component == "clutch" and x.to_mode == "locked" for x in e.transitions)
    ]
    # At the event instant the later of its two rows: the current just after lock-up.
    lockup = i[np.flatnonzero(t == locked[0])[-1]] / RATED_CURRENT if locked else 0.0
    t0 = START - 0.1  # from before the start, so that a jump at the start itself is seen
    grid = t0 + H * np.arange(int((STOP - t0) / H + 1e-9) + 1)
    v = resample(t, result["wheel.flange_a.w"] * RADIUS, grid)
    jerk = np.zeros_like(v)
    jerk[2:] = ((v[2:] - v[1:-1]) / H - (v[1:-1] - v[:-2]) / H) / H
    after = t >= START
    return lockup, np.abs(jerk).max() / JERK_BASE, np.abs(i[after]).max() / RATED_CURRENT


def fig7() -> dict:
    """Each engagement's indices over IDLE_RPM: name -> array of shape (25, 3)."""
    data = {}
    for name, capacity in ENGAGEMENTS.items():
        model = cw.load(VEHICLE, set={} if capacity is None else {"clutch.capacity": capacity})
        rows = []
        for rpm in IDLE_RPM:
            w0 = rpm * np.pi / 30
            rows.append(
                indices(cw.simulate(model, params={"motor.rotor.w0": w0, "supply.k": K * w0}))
            )
        data[name] = np.array(rows)
    return data


def main(out: str = "fig7.png") -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = fig7()
    panels = ["(a) armature current at lock-up", "(b) max jerk", "(c) peak armature current"]
    units = ["i* (p.u.)", "jerk (p.u. of 10 m/s³)", "i* (p.u.)"]
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    for k, ax in enumerate(axes):
        for name, values in data.items():
            ax.plot(IDLE_RPM, values[:, k], marker="o", markersize=3, label=name)
        ax.set(title=panels[k], xlabel="idle speed (r/min)", ylabel=units[k])
        ax.grid(alpha=0.3)
        ax.legend()
    fig.suptitle("Fig. 7: current at lock-up and max jerk against the idle speed (vehicle)")
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    print(f"wrote {out}")


if __name__ == "__main__":
    main(*sys.argv[1:])
