//! Linking detections into tracks, frame by frame.
//!
//! Each active track predicts its next position with a constant velocity from its last two
//! positions (Kelley & Ouellette's predictive tracker; a one-point track predicts no motion).
//! Tracks and the new frame's detections are paired inside a gate of `max_disp_px` around each
//! prediction; the gated bipartite graph splits into connected components, and each component
//! is solved exactly as a linear assignment problem (Hungarian / Jonker–Volgenant shortest
//! augmenting paths, O(n³)) minimising the sum of squared prediction errors, with
//! "not linked" costing `max_disp_px²` on either side, as trackpy's null link. Dense packs give
//! large components but never a combinatorial explosion. A track that finds no detection is
//! kept for `memory` frames, predicted forward, before it ends; tracks shorter than
//! `min_length` are dropped.

/// Linking parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkParams {
    /// Gate: largest distance (px) between a prediction and its detection.
    pub max_disp_px: f64,
    /// Frames a track may go unseen and still be continued (0 = none).
    pub memory: usize,
    /// Shortest track kept (detections).
    pub min_length: usize,
}

impl LinkParams {
    /// Defaults for beads of `diameter_px`: gate half a diameter (a bead never comes nearer its
    /// neighbour's prediction than that in a dense bed), memory 2 frames, tracks of ≥ 7 points
    /// (the velocity kernel's span, as Kelley & Ouellette).
    pub fn new(diameter_px: f64) -> Self {
        LinkParams {
            max_disp_px: 0.5 * diameter_px,
            memory: 2,
            min_length: 7,
        }
    }
}

/// One detection to link: centre (px), quality `mass`, and the share of its disc seen (0–1;
/// the detector's template match fraction).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spot {
    pub x: f64,
    pub y: f64,
    pub mass: f64,
    pub visible: f64,
}

/// One point of a track.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackPoint {
    pub frame: usize,
    pub x: f64,
    pub y: f64,
    pub mass: f64,
    /// Share of the bead's disc seen (0–1).
    pub visible: f64,
}

impl TrackPoint {
    fn of(frame: usize, d: &Spot) -> Self {
        TrackPoint {
            frame,
            x: d.x,
            y: d.y,
            mass: d.mass,
            visible: d.visible,
        }
    }
}

/// A linked track: its points in frame order (frames may skip over occlusions).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Track {
    pub points: Vec<TrackPoint>,
}

impl Track {
    fn predict(&self, frame: usize) -> (f64, f64) {
        let n = self.points.len();
        let last = self.points[n - 1];
        if n < 2 {
            return (last.x, last.y);
        }
        let prev = self.points[n - 2];
        let dt = (last.frame - prev.frame) as f64;
        let ahead = (frame - last.frame) as f64;
        (
            last.x + (last.x - prev.x) / dt * ahead,
            last.y + (last.y - prev.y) / dt * ahead,
        )
    }
}

struct Active {
    track: Track,
    /// Frames pushed since the track was last seen.
    missed: usize,
}

/// Streaming linker: push each frame's detections in frame order, then [`Linker::finish`].
pub struct Linker {
    params: LinkParams,
    active: Vec<Active>,
    done: Vec<Track>,
    last_frame: Option<usize>,
    lap: Lap,
}

impl Linker {
    pub fn new(params: LinkParams) -> Self {
        Linker {
            params,
            active: Vec::new(),
            done: Vec::new(),
            last_frame: None,
            lap: Lap::default(),
        }
    }

    /// Links the detections of `frame` (frames must increase; skipped frame numbers are gaps
    /// that do not count against `memory`).
    pub fn push(&mut self, frame: usize, dets: &[Spot]) {
        if self.last_frame.is_some_and(|f| frame <= f) {
            return;
        }
        self.last_frame = Some(frame);
        let gate = self.params.max_disp_px;
        let gate2 = gate * gate;
        let preds: Vec<(f64, f64)> = self.active.iter().map(|a| a.track.predict(frame)).collect();
        // Gated candidate pairs through a uniform grid over the detections.
        let grid = Grid::new(dets, gate);
        let mut edges: Vec<(usize, usize, f64)> = Vec::new();
        for (i, &(px, py)) in preds.iter().enumerate() {
            grid.for_near(px, py, |j| {
                let (dx, dy) = (dets[j].x - px, dets[j].y - py);
                let d2 = dx * dx + dy * dy;
                if d2 <= gate2 {
                    edges.push((i, j, d2));
                }
            });
        }
        let assign = self
            .lap
            .solve_components(preds.len(), dets.len(), &edges, gate2);
        let mut taken = vec![false; dets.len()];
        let mut still = Vec::with_capacity(self.active.len());
        for (i, mut a) in std::mem::take(&mut self.active).into_iter().enumerate() {
            match assign[i] {
                Some(j) => {
                    taken[j] = true;
                    a.missed = 0;
                    a.track.points.push(TrackPoint::of(frame, &dets[j]));
                    still.push(a);
                }
                None if a.missed < self.params.memory => {
                    a.missed += 1;
                    still.push(a);
                }
                None => self.close(a.track),
            }
        }
        for (j, d) in dets.iter().enumerate() {
            if !taken[j] {
                still.push(Active {
                    track: Track {
                        points: vec![TrackPoint::of(frame, d)],
                    },
                    missed: 0,
                });
            }
        }
        self.active = still;
    }

    fn close(&mut self, t: Track) {
        if t.points.len() >= self.params.min_length.max(1) {
            self.done.push(t);
        }
    }

    /// Ends every track; returns those at least `min_length` long, ordered by first frame,
    /// then position.
    pub fn finish(mut self) -> Vec<Track> {
        for a in std::mem::take(&mut self.active) {
            self.close(a.track);
        }
        let mut done = self.done;
        done.sort_by(|a, b| {
            let (p, q) = (a.points[0], b.points[0]);
            p.frame
                .cmp(&q.frame)
                .then(p.x.total_cmp(&q.x))
                .then(p.y.total_cmp(&q.y))
        });
        done
    }
}

/// Buckets of detection indices on a square grid of cell `cell`.
struct Grid {
    cell: f64,
    x0: f64,
    y0: f64,
    nx: usize,
    ny: usize,
    start: Vec<usize>,
    items: Vec<usize>,
}

impl Grid {
    fn new(pts: &[Spot], cell: f64) -> Self {
        let cell = cell.max(1e-6);
        let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for p in pts {
            x0 = x0.min(p.x);
            y0 = y0.min(p.y);
            x1 = x1.max(p.x);
            y1 = y1.max(p.y);
        }
        if pts.is_empty() {
            (x0, y0, x1, y1) = (0.0, 0.0, 0.0, 0.0);
        }
        let nx = ((x1 - x0) / cell) as usize + 1;
        let ny = ((y1 - y0) / cell) as usize + 1;
        let key = |p: &Spot| {
            let cx = (((p.x - x0) / cell) as usize).min(nx - 1);
            let cy = (((p.y - y0) / cell) as usize).min(ny - 1);
            cy * nx + cx
        };
        let mut count = vec![0usize; nx * ny + 1];
        for p in pts {
            count[key(p) + 1] += 1;
        }
        for i in 1..count.len() {
            count[i] += count[i - 1];
        }
        let mut fill = count.clone();
        let mut items = vec![0; pts.len()];
        for (j, p) in pts.iter().enumerate() {
            let k = key(p);
            items[fill[k]] = j;
            fill[k] += 1;
        }
        Grid {
            cell,
            x0,
            y0,
            nx,
            ny,
            start: count,
            items,
        }
    }

    fn for_near(&self, x: f64, y: f64, mut f: impl FnMut(usize)) {
        if self.items.is_empty() {
            return;
        }
        let fx = ((x - self.x0) / self.cell).floor();
        let fy = ((y - self.y0) / self.cell).floor();
        for cy in (fy as i64 - 1)..=(fy as i64 + 1) {
            for cx in (fx as i64 - 1)..=(fx as i64 + 1) {
                if cx < 0 || cy < 0 || cx >= self.nx as i64 || cy >= self.ny as i64 {
                    continue;
                }
                let k = cy as usize * self.nx + cx as usize;
                for &j in &self.items[self.start[k]..self.start[k + 1]] {
                    f(j);
                }
            }
        }
    }
}

/// Linear assignment on sparse gated edges, one connected component at a time.
#[derive(Default)]
struct Lap {
    parent: Vec<usize>,
}

impl Lap {
    fn find(&mut self, mut i: usize) -> usize {
        while self.parent[i] != i {
            self.parent[i] = self.parent[self.parent[i]];
            i = self.parent[i];
        }
        i
    }

    /// For each of `n` tracks, its detection (of `m`) or none; `null` is the cost of leaving a
    /// track or a detection unlinked.
    fn solve_components(
        &mut self,
        n: usize,
        m: usize,
        edges: &[(usize, usize, f64)],
        null: f64,
    ) -> Vec<Option<usize>> {
        let mut out = vec![None; n];
        // Union-find over tracks 0..n and detections n..n+m.
        self.parent = (0..n + m).collect();
        for &(i, j, _) in edges {
            let (a, b) = (self.find(i), self.find(n + j));
            if a != b {
                self.parent[a] = b;
            }
        }
        let mut comp: std::collections::HashMap<usize, Vec<usize>> =
            std::collections::HashMap::new();
        for (e, &(i, _, _)) in edges.iter().enumerate() {
            let r = self.find(i);
            comp.entry(r).or_default().push(e);
        }
        let mut roots: Vec<usize> = comp.keys().copied().collect();
        roots.sort_unstable();
        for root in roots {
            let es = &comp[&root];
            if es.len() == 1 {
                let (i, j, _) = edges[es[0]];
                out[i] = Some(j);
                continue;
            }
            let mut rows: Vec<usize> = es.iter().map(|&e| edges[e].0).collect();
            let mut cols: Vec<usize> = es.iter().map(|&e| edges[e].1).collect();
            rows.sort_unstable();
            rows.dedup();
            cols.sort_unstable();
            cols.dedup();
            let (nr, nc) = (rows.len(), cols.len());
            let size = nr + nc;
            // Square matrix: [links | track-unlinked] over [detection-unlinked | dummy].
            let big = 1e18;
            let mut cost = vec![big; size * size];
            for &e in es {
                let (i, j, c) = edges[e];
                let (Ok(r), Ok(k)) = (rows.binary_search(&i), cols.binary_search(&j)) else {
                    continue;
                };
                cost[r * size + k] = c;
            }
            for r in 0..nr {
                cost[r * size + nc + r] = null;
            }
            for k in 0..nc {
                cost[(nr + k) * size + k] = null;
                for r in 0..nr {
                    cost[(nr + k) * size + nc + r] = 0.0;
                }
            }
            let assignment = hungarian(&cost, size);
            for (r, &k) in assignment.iter().enumerate().take(nr) {
                if k < nc && cost[r * size + k] < big {
                    out[rows[r]] = Some(cols[k]);
                }
            }
        }
        out
    }
}

/// Minimum-cost perfect assignment of a dense square `n × n` cost matrix (row-major): for each
/// row, its column. Shortest augmenting paths with potentials (Hungarian / Jonker–Volgenant),
/// O(n³).
pub fn hungarian(cost: &[f64], n: usize) -> Vec<usize> {
    let inf = f64::INFINITY;
    // 1-based arrays as in the classical formulation; column 0 is the virtual start.
    let mut u = vec![0.0; n + 1];
    let mut v = vec![0.0; n + 1];
    let mut p = vec![0usize; n + 1];
    let mut way = vec![0usize; n + 1];
    let mut minv = vec![inf; n + 1];
    let mut used = vec![false; n + 1];
    for i in 1..=n {
        p[0] = i;
        let mut j0 = 0;
        minv.iter_mut().for_each(|x| *x = inf);
        used.iter_mut().for_each(|x| *x = false);
        loop {
            used[j0] = true;
            let i0 = p[j0];
            let mut delta = inf;
            let mut j1 = 0;
            for j in 1..=n {
                if used[j] {
                    continue;
                }
                let cur = cost[(i0 - 1) * n + (j - 1)] - u[i0] - v[j];
                if cur < minv[j] {
                    minv[j] = cur;
                    way[j] = j0;
                }
                if minv[j] < delta {
                    delta = minv[j];
                    j1 = j;
                }
            }
            for j in 0..=n {
                if used[j] {
                    u[p[j]] += delta;
                    v[j] -= delta;
                } else {
                    minv[j] -= delta;
                }
            }
            j0 = j1;
            if p[j0] == 0 {
                break;
            }
        }
        loop {
            let j1 = way[j0];
            p[j0] = p[j1];
            j0 = j1;
            if j0 == 0 {
                break;
            }
        }
    }
    let mut row_to_col = vec![0; n];
    for j in 1..=n {
        if p[j] > 0 {
            row_to_col[p[j] - 1] = j - 1;
        }
    }
    row_to_col
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fully seen spot of unit mass at (x, y).
    fn spot(x: f64, y: f64) -> Spot {
        Spot {
            x,
            y,
            mass: 1.0,
            visible: 1.0,
        }
    }

    fn brute(cost: &[f64], n: usize) -> f64 {
        fn rec(cost: &[f64], n: usize, row: usize, used: &mut Vec<bool>) -> f64 {
            if row == n {
                return 0.0;
            }
            let mut best = f64::INFINITY;
            for c in 0..n {
                if !used[c] {
                    used[c] = true;
                    best = best.min(cost[row * n + c] + rec(cost, n, row + 1, used));
                    used[c] = false;
                }
            }
            best
        }
        rec(cost, n, 0, &mut vec![false; n])
    }

    #[test]
    fn hungarian_is_optimal_on_random_matrices() {
        let mut s = 12345u64;
        let mut rnd = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s % 1000) as f64
        };
        for n in 1..=7 {
            for _ in 0..20 {
                let cost: Vec<f64> = (0..n * n).map(|_| rnd()).collect();
                let a = hungarian(&cost, n);
                let total: f64 = a.iter().enumerate().map(|(r, &c)| cost[r * n + c]).sum();
                let mut seen = a.clone();
                seen.sort_unstable();
                seen.dedup();
                assert_eq!(seen.len(), n);
                assert!((total - brute(&cost, n)).abs() < 1e-9, "n = {n}");
            }
        }
    }

    #[test]
    fn crossing_paths_follow_prediction() {
        // Two beads moving toward each other along x, passing 6 px apart in y.
        let mut l = Linker::new(LinkParams {
            max_disp_px: 10.0,
            memory: 0,
            min_length: 1,
        });
        for f in 0..12 {
            let t = f as f64;
            l.push(f, &[spot(10.0 + 4.0 * t, 50.0), spot(60.0 - 4.0 * t, 56.0)]);
        }
        let tracks = l.finish();
        assert_eq!(tracks.len(), 2);
        for t in &tracks {
            assert_eq!(t.points.len(), 12);
            let y0 = t.points[0].y;
            assert!(t.points.iter().all(|p| p.y == y0));
        }
    }

    #[test]
    fn memory_bridges_a_missed_detection() {
        let mut l = Linker::new(LinkParams {
            max_disp_px: 5.0,
            memory: 2,
            min_length: 1,
        });
        for f in 0..10 {
            let dets: Vec<Spot> = if f == 4 || f == 5 {
                vec![]
            } else {
                vec![spot(2.0 * f as f64, 0.0)]
            };
            l.push(f, &dets);
        }
        let tracks = l.finish();
        assert_eq!(tracks.len(), 1);
        assert_eq!(tracks[0].points.len(), 8);
    }

    #[test]
    fn dense_lattice_links_without_blowup() {
        // 40 × 6 lattice, spacing 10 px, all moving by (3, 1) px per frame.
        let mut l = Linker::new(LinkParams {
            max_disp_px: 5.0,
            memory: 0,
            min_length: 1,
        });
        for f in 0..6 {
            let t = f as f64;
            let dets: Vec<Spot> = (0..240)
                .map(|k| spot((k % 40) as f64 * 10.0 + 3.0 * t, (k / 40) as f64 * 10.0 + t))
                .collect();
            l.push(f, &dets);
        }
        let tracks = l.finish();
        assert_eq!(tracks.len(), 240);
        assert!(tracks.iter().all(|t| t.points.len() == 6));
    }
}
