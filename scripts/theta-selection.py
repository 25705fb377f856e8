#!/usr/bin/env python3
"""What the camera adds to θ: tracked θ against the run's wall layer, taken apart.

    python3 scripts/theta-selection.py RUN MOVIE TRACKS [--from S] [--bin-mm B]

RUN is a `fluidbed simulate` directory (spheres.csv), MOVIE a `fluidbed render` of it
(truth.csv), TRACKS `fluidbed track`'s tracks.csv of that movie. θ per frame and axial bin
as `fluidbed theta` computes it (Eq. 3, ensemble = the bin's beads in the frame), then the
mean 10 log θ over the frame-bins both sides have, for:

* the tracked beads (measured velocities), and the same beads with their true velocities
  (truth.csv's nearest bead): the difference is the tracker's own velocity error;
* the tracked beads that touch the wall (surface within 0.1 d, camera side) and those that
  do not, with the share of each;
* the direct wall layer (spheres.csv) with surface-to-wall gaps up to 0.1, 0.25, 0.5 d.

Needs pandas and scipy (installed with trackpy by scripts/setup.sh).
"""
import argparse

import numpy as np
import pandas as pd
from scipy.spatial import cKDTree

p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
p.add_argument("run")
p.add_argument("movie")
p.add_argument("tracks")
p.add_argument("--from", dest="t0", type=float, default=0.4, help="start time (s) [0.4]")
p.add_argument("--bin-mm", type=float, default=50.8, help="axial bin (mm) [50.8 = 2 D]")
p.add_argument("--tube-radius-m", type=float, default=0.0127, help="[0.0127]")
a = p.parse_args()

spheres = pd.read_csv(f"{a.run}/spheres.csv")
spheres["particle"] = spheres.element * 16 + spheres.sphere
d_m = 2 * spheres.r_m.iloc[0]
spheres["gap_d"] = (
    a.tube_radius_m - (np.hypot(spheres.x_m, spheres.y_m) + spheres.r_m)
) / d_m
spheres = spheres[spheres.time_s >= a.t0 - 1e-9]
truth = pd.read_csv(f"{a.movie}/truth.csv").merge(
    spheres[["frame", "particle", "y_m", "gap_d"]], on=["frame", "particle"]
)
tracks = pd.read_csv(a.tracks)
tracks = tracks[tracks.time_s >= a.t0 - 1e-9]

# Each detection takes the nearest truth bead of its frame.
parts = []
for frame, det in tracks.groupby("frame"):
    tru = truth[truth.frame == frame]
    if tru.empty:
        continue
    _, i = cKDTree(tru[["x", "y"]].values).query(det[["x", "y"]].values)
    det = det.copy()
    for col in ["gap_d", "y_m"]:
        det[col] = tru[col].values[i]
    det["true_u"] = tru.u_m_s.values[i]
    det["true_v"] = tru.v_m_s.values[i]
    parts.append(det)
found = pd.concat(parts)


def theta_db(table, axial_mm, u, v):
    """10 log θ per (time rounded to µs, bin)."""
    t = table.assign(
        key_t=(table.time_s * 1e6).round().astype(int),
        key_b=(table[axial_mm] // a.bin_mm).astype(int),
    )

    def theta(g):
        if len(g) < 2:
            return np.nan
        du, dv = g[u] - g[u].mean(), g[v] - g[v].mean()
        return 0.5 * (du * du + dv * dv).mean()

    th = t.groupby(["key_t", "key_b"])[[u, v]].apply(theta)
    return 10 * np.log10(th[th > 0])


spheres["axial_mm"] = spheres.z_m * 1e3
touching = (found.gap_d <= 0.1) & (found.y_m < 0)
sets = {
    "tracked": theta_db(found, "axial_mm", "u_m_s", "v_m_s"),
    "tracked beads, true velocities": theta_db(found, "axial_mm", "true_u", "true_v"),
    "tracked beads touching the wall": theta_db(found[touching], "axial_mm", "u_m_s", "v_m_s"),
    "tracked beads not touching": theta_db(found[~touching], "axial_mm", "u_m_s", "v_m_s"),
}
direct = {
    gap: theta_db(spheres[(spheres.gap_d <= gap) & (spheres.y_m < 0)], "axial_mm", "vz_m_s", "vx_m_s")
    for gap in [0.1, 0.25, 0.5]
}
print(f"tracked beads touching the wall (0.1 d, camera side): {touching.mean():.2f}")
print(f"{'set':34s} " + " ".join(f"{'- wall ≤ ' + str(g) + ' d':>14s}" for g in direct))
for name, s in sets.items():
    cells = []
    for d in direct.values():
        common = s.index.intersection(d.index)
        cells.append(f"{s[common].mean() - d[common].mean():+14.2f}")
    print(f"{name:34s} " + " ".join(cells))
