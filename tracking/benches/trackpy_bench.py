#!/usr/bin/env python3
"""trackpy on the benchmark frames written by track_vs_trackpy.rs.

Usage: trackpy_bench.py DIR DIAMETER_PX POLARITY [ROUNDS]

Loads DIR/frames/*.png into memory (not timed), then times trackpy's locate (tp.batch) and
link (tp.link) on them, and writes DIR/trackpy_tracks.csv (frame,particle,x,y) for the Rust
side to score with the same scorer as fluidbed. Prints one JSON line with the timings.

Parameters, as a careful user would set them for ~33 px touching beads:
- diameter: the odd integer just above the bead diameter (35 for 33 px);
- separation: 0.7 diameters (the default, diameter + 1, merges touching beads);
- minmass: a fifth of the median mass found with minmass = 0 on the first frame;
- invert for dark beads;
- link: search_range half a diameter, memory 2 (as fluidbed), default (non-predictive) linker.
Numba is warmed up on two frames before timing. Locate (with processes=1 and 'auto') and link
are timed ROUNDS times (default 3); the fastest of each counts, as on the Rust side.
"""
import glob
import json
import os
import sys
import time

import numpy as np
import pandas as pd
import trackpy as tp
from PIL import Image


def main():
    out_dir, diameter_px, polarity = sys.argv[1], float(sys.argv[2]), sys.argv[3]
    files = sorted(glob.glob(os.path.join(out_dir, "frames", "*.png")))
    frames = [np.asarray(Image.open(f), dtype=np.uint8) for f in files]
    tp.quiet()
    diameter = int(np.ceil(diameter_px)) | 1
    if diameter < diameter_px:
        diameter += 2
    separation = 0.7 * diameter_px
    invert = polarity == "dark"
    probe = tp.locate(frames[0], diameter, separation=separation, invert=invert, minmass=0)
    minmass = 0.2 * float(probe["mass"].median())
    kw = dict(diameter=diameter, separation=separation, invert=invert, minmass=minmass)
    tp.batch(frames[:2], processes=1, **kw)  # numba warm-up
    rounds = int(sys.argv[4]) if len(sys.argv) > 4 else 3
    results = {}
    for _ in range(rounds):
        for processes in (1, "auto"):
            t0 = time.perf_counter()
            f = tp.batch(frames, processes=processes, **kw)
            t1 = time.perf_counter()
            key = str(processes)
            if key not in results or t1 - t0 < results[key][0]:
                results[key] = (t1 - t0, f)
    best = min(results, key=lambda k: results[k][0])
    t_locate, f = results[best]
    t_link = float("inf")
    for _ in range(rounds):
        t0 = time.perf_counter()
        linked = tp.link(f, search_range=0.5 * diameter_px, memory=2)
        t_link = min(t_link, time.perf_counter() - t0)
    linked[["frame", "particle", "x", "y"]].to_csv(
        os.path.join(out_dir, "trackpy_tracks.csv"), index=False
    )
    n = len(frames)
    print(
        json.dumps(
            {
                "frames": n,
                "diameter": diameter,
                "separation": separation,
                "minmass": minmass,
                "processes": best,
                "locate_s": t_locate,
                "locate_s_by_processes": {k: v[0] for k, v in results.items()},
                "link_s": t_link,
                "rounds": rounds,
                "fps": n / (t_locate + t_link),
                "trackpy": tp.__version__,
                "pandas": pd.__version__,
            }
        )
    )


if __name__ == "__main__":
    main()
