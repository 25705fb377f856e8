//! Linked-cell neighbour search with a skin (LAMMPS/LIGGGHTS `neighbor SKIN bin`): a half list
//! of sphere pairs of different bodies closer than r_i + r_j + skin, rebuilt only when a sphere
//! has moved more than half the skin. Each listed pair carries its tangential history.

use nalgebra::Vector3;

/// Half neighbour list in CSR form, with per-pair shear history.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct NeighborList {
    /// Skin distance (m).
    pub skin_m: f64,
    /// `start[i]..start[i+1]` indexes the partners of sphere i.
    pub start: Vec<usize>,
    /// Partner sphere j (> i) of each pair.
    pub partner: Vec<u32>,
    /// Tangential displacement history of each pair (m).
    pub shear: Vec<Vector3<f64>>,
    /// Positions at the last build.
    ref_pos: Vec<Vector3<f64>>,
    // Scratch, kept to avoid allocation at each rebuild.
    cell_start: Vec<u32>,
    cell_items: Vec<u32>,
    sphere_cell: Vec<u32>,
    new_start: Vec<usize>,
    new_partner: Vec<u32>,
    new_shear: Vec<Vector3<f64>>,
    /// Number of rebuilds so far.
    pub builds: u64,
}

/// The box the spheres live in: the pipe's bounding box.
#[derive(Debug, Clone, Copy)]
pub struct Domain {
    pub half_width_m: f64,
    pub length_m: f64,
}

impl NeighborList {
    pub fn new(skin_m: f64) -> Self {
        NeighborList {
            skin_m,
            ..Default::default()
        }
    }

    /// True when some sphere moved more than skin/2 since the last build (or none yet).
    pub fn needs_rebuild(&self, pos: &[Vector3<f64>]) -> bool {
        self.ref_pos.len() != pos.len() || self.moved_far(0, pos)
    }

    /// Whether one of spheres `first..first + pos.len()` (now at `pos`) moved more than
    /// skin/2 since the last build; false when that build did not list them.
    pub fn moved_far(&self, first: usize, pos: &[Vector3<f64>]) -> bool {
        let Some(ref_pos) = self.ref_pos.get(first..first + pos.len()) else {
            return false;
        };
        let lim2 = 0.25 * self.skin_m * self.skin_m;
        // The largest displacement, on eight independent running maxima without an early exit
        // (a branch per sphere kept `any` scalar; between rebuilds every sphere is read anyway).
        let mut worst = [0.0f64; 8];
        let (ps, rs) = (pos.chunks_exact(8), ref_pos.chunks_exact(8));
        let tail = ps
            .remainder()
            .iter()
            .zip(rs.remainder())
            .any(|(p, r)| (p - r).norm_squared() > lim2);
        for (p8, r8) in ps.zip(rs) {
            for l in 0..8 {
                let d2 = (p8[l] - r8[l]).norm_squared();
                worst[l] = if d2 > worst[l] { d2 } else { worst[l] };
            }
        }
        tail || worst.iter().any(|&d2| d2 > lim2)
    }

    /// Rebuilds the list, carrying over the shear history of pairs that stay listed.
    pub fn build(&mut self, pos: &[Vector3<f64>], radius: &[f64], body: &[u32], domain: Domain) {
        let n = pos.len();
        let r_max = radius.iter().cloned().fold(0.0, f64::max);
        let cut = 2.0 * r_max + self.skin_m;
        let w = 2.0 * domain.half_width_m;
        let nx = ((w / cut).floor() as usize).max(1);
        let nz = ((domain.length_m / cut).floor() as usize).max(1);
        let (cx, cz) = (w / nx as f64, domain.length_m / nz as f64);
        let cell_of = |p: &Vector3<f64>| -> (usize, usize, usize) {
            let ix = (((p.x + domain.half_width_m) / cx).floor().max(0.0) as usize).min(nx - 1);
            let iy = (((p.y + domain.half_width_m) / cx).floor().max(0.0) as usize).min(nx - 1);
            let iz = ((p.z / cz).floor().max(0.0) as usize).min(nz - 1);
            (ix, iy, iz)
        };
        let ncell = nx * nx * nz;
        // Counting sort of spheres into cells.
        self.cell_start.clear();
        self.cell_start.resize(ncell + 1, 0);
        self.sphere_cell.clear();
        for p in pos {
            let (ix, iy, iz) = cell_of(p);
            let c = (iz * nx + iy) * nx + ix;
            self.sphere_cell.push(c as u32);
            self.cell_start[c + 1] += 1;
        }
        for c in 0..ncell {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        self.cell_items.clear();
        self.cell_items.resize(n, 0);
        let mut fill: Vec<u32> = self.cell_start[..ncell].to_vec();
        for (i, &c) in self.sphere_cell.iter().enumerate() {
            self.cell_items[fill[c as usize] as usize] = i as u32;
            fill[c as usize] += 1;
        }
        // Pairs i < j from the 27 surrounding cells, in ascending j for each i.
        self.new_start.clear();
        self.new_partner.clear();
        self.new_shear.clear();
        let mut found: Vec<u32> = Vec::with_capacity(32);
        for i in 0..n {
            self.new_start.push(self.new_partner.len());
            let (ix, iy, iz) = cell_of(&pos[i]);
            found.clear();
            for dz in -1i64..=1 {
                let z = iz as i64 + dz;
                if z < 0 || z >= nz as i64 {
                    continue;
                }
                for dy in -1i64..=1 {
                    let y = iy as i64 + dy;
                    if y < 0 || y >= nx as i64 {
                        continue;
                    }
                    for dx in -1i64..=1 {
                        let x = ix as i64 + dx;
                        if x < 0 || x >= nx as i64 {
                            continue;
                        }
                        let c = ((z as usize * nx + y as usize) * nx) + x as usize;
                        let items = &self.cell_items
                            [self.cell_start[c] as usize..self.cell_start[c + 1] as usize];
                        for &j in items {
                            let j_us = j as usize;
                            if j_us <= i || body[j_us] == body[i] {
                                continue;
                            }
                            let lim = radius[i] + radius[j_us] + self.skin_m;
                            if (pos[j_us] - pos[i]).norm_squared() < lim * lim {
                                found.push(j);
                            }
                        }
                    }
                }
            }
            found.sort_unstable();
            for &j in &found {
                self.new_partner.push(j);
                self.new_shear.push(self.old_shear(i, j));
            }
        }
        self.new_start.push(self.new_partner.len());
        std::mem::swap(&mut self.start, &mut self.new_start);
        std::mem::swap(&mut self.partner, &mut self.new_partner);
        std::mem::swap(&mut self.shear, &mut self.new_shear);
        self.ref_pos.clear();
        self.ref_pos.extend_from_slice(pos);
        self.builds += 1;
    }

    fn old_shear(&self, i: usize, j: u32) -> Vector3<f64> {
        if i + 1 >= self.start.len() {
            return Vector3::zeros();
        }
        let (a, b) = (self.start[i], self.start[i + 1]);
        match self.partner[a..b].binary_search(&j) {
            Ok(k) => self.shear[a + k],
            Err(_) => Vector3::zeros(),
        }
    }

    /// Number of listed pairs.
    pub fn len(&self) -> usize {
        self.partner.len()
    }

    pub fn is_empty(&self) -> bool {
        self.partner.is_empty()
    }

    /// Whether the last build listed `n` spheres (else the list must be built again).
    pub fn lists(&self, n: usize) -> bool {
        self.ref_pos.len() == n
    }

    /// Forces a rebuild at the next check (after particles were moved by hand).
    pub fn invalidate(&mut self) {
        self.ref_pos.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_exactly_the_close_pairs_of_different_bodies() {
        let pos = vec![
            Vector3::new(0.0, 0.0, 0.01),
            Vector3::new(0.0048, 0.0, 0.01), // touches 0, other body
            Vector3::new(0.0, 0.0048, 0.01), // same body as 0: excluded
            Vector3::new(0.0, 0.0, 0.0155),  // 5.5 mm from 0: inside skin 0.6 mm? 5.5 < 5.4 no
            Vector3::new(0.0, 0.0, 0.05),
        ];
        let radius = vec![0.0024; 5];
        let body = vec![0, 1, 0, 2, 3];
        let mut nl = NeighborList::new(0.0006);
        let dom = Domain {
            half_width_m: 0.0127,
            length_m: 0.1,
        };
        nl.build(&pos, &radius, &body, dom);
        let pairs: Vec<(usize, u32)> = (0..5)
            .flat_map(|i| (nl.start[i]..nl.start[i + 1]).map(move |k| (i, k)))
            .map(|(i, k)| (i, nl.partner[k]))
            .collect();
        // Brute force reference.
        let mut brute = vec![];
        for i in 0..5 {
            for j in i + 1..5 {
                if body[i] != body[j] && (pos[i] - pos[j]).norm() < 0.0048 + 0.0006 {
                    brute.push((i, j as u32));
                }
            }
        }
        assert_eq!(pairs, brute);
    }

    /// Checked range by range (as the kick-drift's workers do), a sphere moved past half the
    /// skin is found in its range and only there, at any place in the eight-wide chunks.
    #[test]
    fn a_sphere_moved_past_half_the_skin_is_found_in_its_range() {
        let n = 37;
        let pos: Vec<Vector3<f64>> = (0..n)
            .map(|k| Vector3::new(0.0, 0.0, 0.005 * k as f64))
            .collect();
        let (radius, body) = (vec![0.0024; n], (0..n as u32).collect::<Vec<_>>());
        let dom = Domain {
            half_width_m: 0.0127,
            length_m: 0.2,
        };
        let mut nl = NeighborList::new(0.0006);
        assert!(nl.needs_rebuild(&pos) && !nl.lists(n));
        nl.build(&pos, &radius, &body, dom);
        assert!(nl.lists(n) && !nl.needs_rebuild(&pos));
        for moved in 0..n {
            for (step, far) in [(0.29e-3, false), (0.31e-3, true)] {
                let mut p = pos.clone();
                p[moved].x += step;
                assert_eq!(nl.needs_rebuild(&p), far);
                for (a, b) in [(0, 16), (16, 37), (0, 37), (9, 10)] {
                    let inside = (a..b).contains(&moved);
                    assert_eq!(
                        nl.moved_far(a, &p[a..b]),
                        far && inside,
                        "{moved} in {a}..{b}"
                    );
                }
            }
        }
    }

    #[test]
    fn history_survives_a_rebuild() {
        let pos = vec![
            Vector3::new(0.0, 0.0, 0.01),
            Vector3::new(0.0047, 0.0, 0.01),
        ];
        let radius = vec![0.0024; 2];
        let body = vec![0, 1];
        let dom = Domain {
            half_width_m: 0.0127,
            length_m: 0.1,
        };
        let mut nl = NeighborList::new(0.0006);
        nl.build(&pos, &radius, &body, dom);
        nl.shear[0] = Vector3::new(0.0, 1e-7, 0.0);
        nl.build(&pos, &radius, &body, dom);
        assert_eq!(nl.shear[0], Vector3::new(0.0, 1e-7, 0.0));
    }
}
