#!/usr/bin/python3
"""Plots where each pulse of a cube lands on the ground (count-weighted return placed along the
receiver's optical axis at range c*t/2), coloured by flight line, over the platform track.
Usage: scripts/plot_scan_pattern.py CUBE.h5 OUT.png [title]"""
import sys
import h5py
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

C = 299792458.0


def rotate(q, v):
    """Rotates vectors v [n,3] by unit quaternions q [n,4] (w, x, y, z)."""
    w, u = q[:, :1], q[:, 1:]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def main():
    path, out = sys.argv[1], sys.argv[2]
    title = sys.argv[3] if len(sys.argv) > 3 else path
    f = h5py.File(path, "r")
    delta = f.attrs["gate_delta_s"]
    count = f["pulses/span_count"][:].astype(np.int64)
    first = f["cube/span_first_bin"][:].astype(np.int64)
    length = f["cube/span_length"][:].astype(np.int64)
    offset = f["cube/span_offset"][:].astype(np.int64)
    values = f["cube/values"][:].astype(np.float64)
    gate = f["pulses/gate_start_s"][:]
    # Bin index of every value, then count-weighted mean arrival per pulse.
    span_of_value = np.repeat(np.arange(len(length)), length)
    bin_of_value = first[span_of_value] + (np.arange(len(values)) - offset[span_of_value])
    pulse_of_span = np.repeat(np.arange(len(count)), count)
    pulse_of_value = pulse_of_span[span_of_value]
    w = np.bincount(pulse_of_value, values, len(count))
    wt = np.bincount(pulse_of_value, values * (bin_of_value + 0.5), len(count))
    ok = w > 0
    t = gate + np.where(ok, wt / np.maximum(w, 1e-300), 0.0) * delta
    rx = f["pulses/receiver_position_enu_m"][:]
    axis = rotate(f["pulses/receiver_q_enu_from_rx"][:], np.tile([0.0, 0.0, 1.0], (len(t), 1)))
    p = rx + (0.5 * C * t)[:, None] * axis
    line = f["pulses/flight_line"][:]
    plat = f["pulses/platform_position_enu_m"][:]
    fig, ax = plt.subplots(figsize=(7, 6))
    for k in np.unique(line):
        sel = ok & (line == k)
        ax.scatter(p[sel, 0], p[sel, 1], s=2, label=f"flight line {k}" if k >= 0 else "pulses")
        ax.plot(plat[line == k, 0], plat[line == k, 1], "k--", lw=0.8)
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_aspect("equal")
    ax.legend(loc="upper right", markerscale=4)
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(f"{out}: {ok.sum()} of {len(t)} pulses with returns")


if __name__ == "__main__":
    main()
