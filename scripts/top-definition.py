#!/usr/bin/env python3
"""How the top's celerities depend on what "the top of the bed" is.

    python3 scripts/top-definition.py RUN FROM_S WAVES_DIR

RUN is a simulation run directory (reads spheres.csv, or spheres.csv.part of a run still
writing), FROM_S the first time analysed (s), WAVES_DIR the output of `fluidbed waves RUN`
over the same window (its height.csv is the simulator's half-bulk top). For each definition
of the top — the mean centre height of the five highest spheres, the 98th / 95th / 90th
percentile of the sphere centre heights, and the half-bulk top of `fluidbed waves` — it
prints c_up, c_down (in U_if of duo300, 0.104 m/s) and the swing (mean height gained per
rising leg, in D), cut into legs exactly as `fluidbed waves` does: a centred 0.05 s moving
average, then turning points with a hysteresis of d/2 = 2.4 mm. It also prints the share of
the unsmoothed top's fall made in steps faster than a lone grain settles (0.37 m/s) — jumps
of the definition, not motion — and c_up, c_down of the same legs without those steps.
Needs numpy and pandas.
"""
import sys

import numpy as np
import pandas as pd

D_M, U_IF_M_S, SMOOTH_S, SWING_M = 0.0254, 0.104, 0.05, 0.0024
# A lone sphere's settling speed in the paper pipe (docs/reproduction.md): no grain falls faster, so a top
# that does between two outputs has jumped (a thinning plug dropped out of the definition).
GRAIN_FALL_M_S = 0.37


def smooth(x, dt):
    """Centred moving average, narrowed symmetrically at the ends (`smooth_series`)."""
    half = max(0, round((SMOOTH_S / dt - 1.0) / 2.0))
    n = len(x)
    return np.array([x[i - h:i + h + 1].mean() for i in range(n) for h in [min(half, i, n - 1 - i)]])


def turning_points(x, swing):
    """Turning points with hysteresis `swing`, the first sample excluded (`turning_points`)."""
    lo = hi = 0
    direction, extreme, tp = 0, 0, []
    for i in range(1, len(x)):
        if direction == 0:
            hi = i if x[i] > x[hi] else hi
            lo = i if x[i] < x[lo] else lo
            if x[i] - x[lo] >= swing:
                tp, direction, extreme = [lo] if lo > 0 else [], 1, i
            elif x[hi] - x[i] >= swing:
                tp, direction, extreme = [hi] if hi > 0 else [], -1, i
        elif direction == 1:
            if x[i] > x[extreme]:
                extreme = i
            elif x[extreme] - x[i] >= swing:
                tp, direction, extreme = tp + [extreme], -1, i
        else:
            if x[i] < x[extreme]:
                extreme = i
            elif x[i] - x[extreme] >= swing:
                tp, direction, extreme = tp + [extreme], 1, i
    return tp


def main():
    run, t0, waves = sys.argv[1], float(sys.argv[2]), sys.argv[3]
    path = run + "/spheres.csv"
    try:
        open(path).close()
    except FileNotFoundError:
        path += ".part"
    df = pd.read_csv(path, usecols=["time_s", "z_m"], on_bad_lines="skip")
    df = df[df.time_s >= t0]
    counts = df.groupby("time_s").size()
    df = df[df.time_s.isin(counts[counts == counts.max()].index)]  # whole frames only
    frames = {t: np.sort(g.z_m.values) for t, g in df.groupby("time_s")}
    t = np.array(sorted(frames))
    half = pd.read_csv(waves + "/height.csv")
    t = t[(t >= half.time_s.min()) & (t <= half.time_s.max())]
    tops = {
        "top five spheres": np.array([frames[k][-5:].mean() for k in t]),
        "98th percentile": np.array([np.quantile(frames[k], 0.98) for k in t]),
        "95th percentile": np.array([np.quantile(frames[k], 0.95) for k in t]),
        "90th percentile": np.array([np.quantile(frames[k], 0.90) for k in t]),
        "half bulk (waves)": np.interp(t, half.time_s.values, half.bed_height_m.values),
    }
    dt = np.median(np.diff(t))
    for name, h in tops.items():
        s = smooth(h, dt)
        up = up_t = down = down_t = 0.0
        rises = falls = 0
        tp = turning_points(s, SWING_M)
        for a, b in zip(tp[:-1], tp[1:]):
            dh, span = s[b] - s[a], t[b] - t[a]
            if span <= 0:
                continue
            if dh > 0:
                up, up_t, rises = up + dh, up_t + span, rises + 1
            else:
                down, down_t, falls = down + dh, down_t + span, falls + 1
        c_up = up / up_t / U_IF_M_S if up_t else float("nan")
        c_down = down / down_t / U_IF_M_S if down_t else float("nan")
        swing = up / max(rises, 1) / D_M
        print(f"{name:>18}: mean {h.mean() / D_M:6.2f} D, c_up/U_if {c_up:5.2f}, "
              f"c_down/U_if {c_down:6.2f}, swing {swing:4.2f} D ({rises} rises, {falls} falls)")
        step = np.diff(h)
        slow = np.abs(step) <= GRAIN_FALL_M_S * dt
        fall = -step[step < 0].sum()
        jumped = -step[(step < 0) & ~slow].sum() / fall + 0.0 if fall > 0 else float("nan")
        up = up_t = down = down_t = 0.0
        for a, b in zip(tp[:-1], tp[1:]):
            keep = slow[a:b]
            if s[b] > s[a]:
                up, up_t = up + step[a:b][keep].sum(), up_t + dt * keep.sum()
            else:
                down, down_t = down + step[a:b][keep].sum(), down_t + dt * keep.sum()
        c_up = up / up_t / U_IF_M_S if up_t else float("nan")
        c_down = down / down_t / U_IF_M_S if down_t else float("nan")
        print(f"{'':>18}  fall in jumps > {GRAIN_FALL_M_S} m/s: {100 * jumped:3.0f} %; "
              f"without them c_up/U_if {c_up:5.2f}, c_down/U_if {c_down:6.2f}")


if __name__ == "__main__":
    main()
