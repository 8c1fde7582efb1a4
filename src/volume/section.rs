//! Cross-sections on the lattice: every cell of every slab is exterior, band (holds points: the
//! scanned surface) or interior (enclosed by the band). A photogrammetric cloud is a shell, so a
//! slab is a ring of band cells whose inside must be filled, as MATLAB's `boundary` fills every
//! hole.
//!
//! The solid fraction of a cell: interior 1, exterior 0, and for a band cell holding points the
//! share of the voxel on the inner side of the plane through its points' mean position, normal
//! to the gradient of the labels around it (outward = towards the exterior). A wall through a
//! cell's middle gives ½, a tier top at 30 % of the slab gives 0.3: outlines, caps and steps
//! are integrated to within the noise instead of to the nearest cell, and without the outward
//! bias of an outline drawn through the outermost points. Band cells without points (bridged
//! gaps, holes in a face) take the share of the nearest band cells with points.

use rayon::prelude::*;

use super::lattice::{Lattice, Voxel, Voxels};

const EXTERIOR: u8 = 0;
const BAND: u8 = 1;
const INTERIOR: u8 = 2;
/// Cells added to the longest chord for the lattice's discretisation of an opening.
const CHORD_SLACK: usize = 2;

/// Slabs on either side of a slab whose labels its cells' shares read (`weights`): a cell's
/// normal reads the slabs beside it, a face's mean and a roof's edge the normals there.
const SHARE_REACH: usize = 2;

/// Marks a band cell without points while weights are computed.
const NO_POINTS: f32 = -1.0;

/// A band cell with points and a normal, as `Sections::surface_shares` reads it.
struct Surface {
    c: usize,
    nrm: [f64; 3],
    /// Where its face passes (a face), or its points' mean.
    at: [f64; 3],
    /// 1 a face facing up, -1 down, 0 not a face.
    facing: i8,
}

/// Labels of every cell of every slab (2 bits per cell).
#[derive(Debug, Clone)]
pub struct Sections {
    lattice: Lattice,
    /// Per slab, whether its points are the noise of a surface in the slab next to it
    /// (`spills`): it is labelled empty.
    spill: Vec<bool>,
    /// Cells added by chords across openings (band without points).
    chord_cells: u64,
    words: usize,
    band: Vec<u64>,
    interior: Vec<u64>,
    /// Per slab, whether its outline stayed open (`is_open`): found once labelled (and again
    /// for a slab `update_slabs` changed), and asked for by every variant of the figure.
    open: Vec<bool>,
    /// Per slab, the solid shares the reference lent to band cells without points
    /// (`update_slabs`): where a section was closed along the reference, unseen surface is where
    /// the reference puts it, not where the shares of the scanned cells beside it would.
    lent: Vec<Vec<(usize, f32)>>,
}

/// What a change made by [`Sections::update_slabs`] to a slab added: solid cells (a band cell
/// as half of one), and shares lent to band cells without points.
pub(super) type SlabChange = (f64, Vec<(usize, f32)>);

/// Slabs' labels set aside by `Sections::update_slabs`.
#[derive(Debug, Default)]
pub struct Saved {
    slabs: Vec<SavedSlab>,
}

/// One slab's labels, set aside.
#[derive(Debug)]
struct SavedSlab {
    k: usize,
    band: Vec<u64>,
    interior: Vec<u64>,
    open: bool,
    lent: Vec<(usize, f32)>,
}

impl Sections {
    /// Labels the lattice of `v`: band = occupied cells, plus chords across the openings of up
    /// to `bridge_m` between ring ends (holes in the scan); exterior = flood-filled from the
    /// border through the band grown by `closing` cells; interior = the rest. Slabs whose ring
    /// stays open over at most `bridge_m` of height take the interior of the closed slabs
    /// around them (see `fill_open_runs`).
    pub fn new(v: &Voxels, closing: usize, bridge_m: f64) -> Sections {
        let l = v.lattice;
        // An opening of `bridge_m` between surfaces is up to a cell longer at either end
        // between the centres of the cells that hold them.
        let chord = if bridge_m > 0.0 {
            (bridge_m / l.cell).round() as usize + CHORD_SLACK
        } else {
            0
        };
        let words = l.plane().div_ceil(64);
        let spill: Vec<bool> = (0..l.nz).map(|k| spills(v, k)).collect();
        let mut band = vec![0u64; words * l.nz];
        let mut interior = vec![0u64; words * l.nz];
        let chord_cells = band
            .par_chunks_mut(words)
            .zip(interior.par_chunks_mut(words))
            .enumerate()
            .map_init(
                || (vec![0u8; l.plane()], vec![0u8; l.plane()], Vec::new()),
                |(grid, tmp, stack), (k, (b, inn))| {
                    if spill[k] {
                        return 0;
                    }
                    let added = label_slab(&l, v, k, (closing, chord), grid, tmp, stack);
                    for (c, lab) in grid.iter().enumerate() {
                        let bit = 1u64 << (c % 64);
                        match *lab {
                            BAND => b[c / 64] |= bit,
                            INTERIOR => inn[c / 64] |= bit,
                            _ => {}
                        }
                    }
                    added
                },
            )
            .sum();
        // Whether each ring closed by itself, before the slabs around fill a core in it.
        let own_closed: Vec<bool> = band
            .chunks(words)
            .zip(interior.chunks(words))
            .map(|(b, i)| closed(b, i))
            .collect();
        promote_enclosed(&band, &mut interior, words);
        if chord >= 2 {
            let reach = (bridge_m / l.slice).round().max(1.0) as usize;
            fill_open_runs(&l, &band, &mut interior, words, reach, &own_closed);
        }
        demote_unsupported(&mut band, &mut interior, words);
        let open = (0..l.nz)
            .into_par_iter()
            .map(|k| {
                let at = k * words..(k + 1) * words;
                slab_open(&l, &band[at.clone()], &interior[at])
            })
            .collect();
        Sections {
            lattice: l,
            spill,
            chord_cells,
            words,
            band,
            interior,
            open,
            lent: vec![Vec::new(); l.nz],
        }
    }

    /// Label of cell `c` in slab `k` (exterior outside the lattice's slabs).
    fn label(&self, k: isize, c: usize) -> u8 {
        if k < 0 || k as usize >= self.lattice.nz {
            return EXTERIOR;
        }
        let w = k as usize * self.words + c / 64;
        let bit = 1u64 << (c % 64);
        if self.band[w] & bit != 0 {
            BAND
        } else if self.interior[w] & bit != 0 {
            INTERIOR
        } else {
            EXTERIOR
        }
    }

    /// Whether cell `c` of slab `k` lies inside the solid: interior directly above and below it,
    /// and no exterior among its 8 neighbours in its slab (a cell the closing grew the band
    /// over, between a sparse ring's cells).
    fn inside_solid(&self, k: isize, c: usize) -> bool {
        let (nx, ny) = (self.lattice.nx, self.lattice.ny);
        let (i, j) = (c % nx, c / nx);
        [k - 1, k + 1]
            .iter()
            .all(|&kk| self.label(kk, c) == INTERIOR)
            && (j.saturating_sub(1)..=(j + 1).min(ny - 1)).all(|jj| {
                (i.saturating_sub(1)..=(i + 1).min(nx - 1))
                    .all(|ii| self.label(k, jj * nx + ii) != EXTERIOR)
            })
    }

    /// Solid fraction of every cell of slab `k`, written into `out` (one per cell); returns
    /// their sum (the section's area in cells).
    pub fn weights(&self, v: &Voxels, k: usize, out: &mut Vec<f32>) -> f64 {
        let l = &self.lattice;
        out.clear();
        out.resize(l.plane(), 0.0);
        let base = k * self.words;
        for w in 0..self.words {
            let inner = self.interior[base + w];
            let mut bits = inner;
            while bits != 0 {
                let c = w * 64 + bits.trailing_zeros() as usize;
                out[c] = 1.0;
                bits &= bits - 1;
            }
            let mut bits = self.band[base + w];
            while bits != 0 {
                let c = w * 64 + bits.trailing_zeros() as usize;
                out[c] = NO_POINTS;
                bits &= bits - 1;
            }
        }
        for &(c, w) in &self.lent[k] {
            if out[c] == NO_POINTS {
                out[c] = w;
            }
        }
        let faces = self.surface_shares(v, k, out);
        self.fill_unseen(k as isize, out, &faces);
        out.iter().map(|w| f64::from(*w)).sum()
    }

    /// The solid shares of slab `k`'s band cells with points, written into `out`: the share of
    /// the voxel on the inner side of a plane through the points' mean, normal to the gradient
    /// of the labels around it (to the plane through the faces around, for a face), or where a
    /// roof meets a wall, the share of both. Returns the face cells, in order. (What is kept
    /// per cell is kept for these cells only, sorted by cell and looked up by it: planes of it
    /// zeroed per slab were a third of the shares' time.)
    fn surface_shares(&self, v: &Voxels, k: usize, out: &mut [f32]) -> Vec<usize> {
        let l = &self.lattice;
        let plane = l.plane() as u64;
        let ki = k as isize;
        let size = [l.cell, l.cell, l.slice];
        // Per band cell with a normal: its normal, where its face passes (its points' mean,
        // with those across the slab's faces) or its points' mean, and which way it faces (1 up,
        // -1 down, 0 not a face).
        let mut cells: Vec<Surface> = Vec::new();
        for vox in v.slab(k) {
            let c = (vox.key % plane) as usize;
            if self.label(ki, c) != BAND {
                continue;
            }
            let Some(nrm) = self.normal(ki, c) else {
                out[c] = 0.5;
                continue;
            };
            let (at, facing) = if is_face(nrm) {
                let facing = if nrm[2] > 0.0 { 1 } else { -1 };
                (self.face_mean(v, k, vox, nrm), facing)
            } else {
                (vox.mean(), 0)
            };
            cells.push(Surface { c, nrm, at, facing });
        }
        cells.sort_by_key(|s| s.c);
        // The height of the roof through each roof cell, in slabs.
        let mut roof: Vec<(usize, f32)> = Vec::new();
        for s in &cells {
            let nrm = if s.facing != 0 {
                self.face_normal(s, &cells).unwrap_or(s.nrm)
            } else {
                s.nrm
            };
            let m = s.at;
            if s.facing == 1 {
                roof.push((s.c, (m[2] / l.slice).clamp(0.0, 1.0) as f32));
            }
            let along: f64 = (0..3).map(|a| nrm[a] * (m[a] - size[a] / 2.0)).sum();
            let width: f64 = (0..3).map(|a| nrm[a].abs() * size[a]).sum();
            out[s.c] = (0.5 + along / width).clamp(0.0, 1.0) as f32;
        }
        for vox in v.slab(k) {
            let c = (vox.key % plane) as usize;
            if self.label(ki, c) == BAND && out[c] != NO_POINTS {
                if let Some(w) = self.edge_share(v, ki, c, &roof) {
                    out[c] = w;
                }
            }
        }
        cells
            .iter()
            .filter(|s| s.facing != 0)
            .map(|s| s.c)
            .collect()
    }

    /// Outward unit normal of band cell `c` of slab `k`: against the gradient of the labels'
    /// solidity (interior 1, band ½, exterior 0) over its 3 × 3 × 3 neighbourhood, per unit
    /// length. `None` where the labels around are level.
    fn normal(&self, k: isize, c: usize) -> Option<[f64; 3]> {
        let l = &self.lattice;
        let (nx, ny, nz) = (l.nx as isize, l.ny as isize, l.nz as isize);
        let (i, j) = ((c % l.nx) as isize, (c / l.nx) as isize);
        let solidity = |kk: isize, i: isize, j: isize| -> f64 {
            if i < 0 || j < 0 || i >= nx || j >= ny || kk < 0 || kk >= nz {
                return 0.0;
            }
            match self.label(kk, (j * nx + i) as usize) {
                INTERIOR => 1.0,
                BAND => 0.5,
                _ => 0.0,
            }
        };
        let mut g = [0.0f64; 3];
        for dk in -1..=1isize {
            for dj in -1..=1isize {
                for di in -1..=1isize {
                    let s = solidity(k + dk, i + di, j + dj);
                    g[0] += s * di as f64;
                    g[1] += s * dj as f64;
                    g[2] += s * dk as f64;
                }
            }
        }
        let size = [l.cell, l.cell, l.slice];
        let nrm = [0, 1, 2].map(|a| -g[a] / size[a]);
        let len = nrm.iter().map(|x| x * x).sum::<f64>().sqrt();
        (len >= 1e-9).then(|| nrm.map(|x| x / len))
    }

    /// The solid share of band cell `c` of slab `k` where a roof meets a wall, if it does. One
    /// plane through the mean of a cell holding both cuts the corner off: at a roof's outer edge
    /// (the wall below, nothing solid above) the solid is what lies both inside the wall and under
    /// the roof, the wall's share in plan times the roof's height (`roof`: in slabs, from the
    /// roof cells beside it); at its inner edge (the next tier's wall above, solid below) it
    /// is what lies inside that wall or under the roof. The plane read the outer edges of
    /// stacked prisms ⅛ of a cell too solid and the inner ones ⅒ too empty.
    fn edge_share(&self, v: &Voxels, k: isize, c: usize, roof: &[(usize, f32)]) -> Option<f32> {
        let (nx, ny) = (self.lattice.nx, self.lattice.ny);
        let (i, j) = (c % nx, c / nx);
        let roof_at = |d: usize| {
            roof.binary_search_by_key(&d, |r| r.0)
                .ok()
                .map(|at| roof[at].1)
        };
        let (sum, n) = (j.saturating_sub(1)..=(j + 1).min(ny - 1))
            .flat_map(|jj| (i.saturating_sub(1)..=(i + 1).min(nx - 1)).map(move |ii| jj * nx + ii))
            .filter(|&d| d != c)
            .filter_map(roof_at)
            .filter(|h| !h.is_nan())
            .fold((0.0f32, 0u32), |(s, n), h| (s + h, n + 1));
        if n == 0 {
            return None;
        }
        let h = sum / n as f32;
        let (below, above) = (self.wall_share(v, k - 1, c), self.wall_share(v, k + 1, c));
        match (below, above) {
            (Some(a), _) if self.label(k + 1, c) != INTERIOR => Some(a * h),
            (None, Some(a)) if self.label(k - 1, c) == INTERIOR => Some(a + (1.0 - a) * h),
            _ => None,
        }
    }

    /// The share in plan of a wall cell (band with points, its surface running along the slab)
    /// `c` of slab `k` on the inner side of the wall.
    fn wall_share(&self, v: &Voxels, k: isize, c: usize) -> Option<f32> {
        if k < 0 || k as usize >= self.lattice.nz || self.label(k, c) != BAND {
            return None;
        }
        let vox = v.find(k as usize, c)?;
        let nrm = self.normal(k, c).filter(|&n| !is_face(n))?;
        let len = nrm[0].hypot(nrm[1]);
        let m = vox.mean();
        let cell = self.lattice.cell;
        let along = (nrm[0] * (m[0] - cell / 2.0) + nrm[1] * (m[1] - cell / 2.0)) / len;
        let width = (nrm[0].abs() + nrm[1].abs()) / len * cell;
        Some((0.5 + along / width).clamp(0.0, 1.0) as f32)
    }

    /// Outward unit normal of face cell `s` from where the faces facing its way pass in it and
    /// the 8 cells around (`cells`, sorted by cell): the least-squares plane through them. The labels'
    /// gradient tilts the normal of every roof cell next to a band cell that is not roof (a
    /// wall's top, the next tier's foot), and a tilted plane through a roof's points cuts a
    /// share nearer ½: a roof 0.3 of a slab up read 0.33 a cell in from its edge.
    fn face_normal(&self, s: &Surface, cells: &[Surface]) -> Option<[f64; 3]> {
        let (nx, ny, cell) = (self.lattice.nx, self.lattice.ny, self.lattice.cell);
        let c = s.c;
        let (i, j) = (c % nx, c / nx);
        let mut pts = Vec::with_capacity(9);
        for jj in j.saturating_sub(1)..=(j + 1).min(ny - 1) {
            for ii in i.saturating_sub(1)..=(i + 1).min(nx - 1) {
                let d = jj * nx + ii;
                let Ok(at) = cells.binary_search_by_key(&d, |o| o.c) else {
                    continue;
                };
                let o = &cells[at];
                if o.facing == s.facing {
                    let x = (ii as f64 - i as f64) * cell + o.at[0];
                    let y = (jj as f64 - j as f64) * cell + o.at[1];
                    pts.push([x, y, o.at[2]]);
                }
            }
        }
        let n = pts.len() as f64;
        let mean = [0, 1, 2].map(|a| pts.iter().map(|p| p[a]).sum::<f64>() / n);
        let (mut sxx, mut sxy, mut syy, mut sxz, mut syz) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for p in &pts {
            let (x, y, z) = (p[0] - mean[0], p[1] - mean[1], p[2] - mean[2]);
            sxx += x * x;
            sxy += x * y;
            syy += y * y;
            sxz += x * z;
            syz += y * z;
        }
        let det = sxx * syy - sxy * sxy;
        if pts.len() < 3 || det <= 1e-6 * (sxx + syy).powi(2) {
            return None;
        }
        let (a, b) = ((sxz * syy - syz * sxy) / det, (syz * sxx - sxz * sxy) / det);
        let up = f64::from(s.facing);
        let len = (a * a + b * b + 1.0).sqrt();
        Some([-a * up / len, -b * up / len, up / len])
    }

    /// Where a face (a roof or an underside) passes in voxel `vox` of slab `k`: the mean of its
    /// points together with those of the voxels directly above and below it that hold the same
    /// face (band with points, a normal pointing the same way up or down), in `vox`'s offsets.
    /// A face near a slab's boundary leaves its noise on both sides of it, and the mean of
    /// either side alone is drawn away from the face (by 0.8 σ where it lies on the boundary),
    /// the same way for the whole face: measured on stacked square prisms (2 cm noise, slab
    /// 0.2 m) a step 1 cm above a slab's bottom read 0.48 m³ low below it and 0.43 high above
    /// it.
    fn face_mean(&self, v: &Voxels, k: usize, vox: &Voxel, nrm: [f64; 3]) -> [f64; 3] {
        let l = &self.lattice;
        let c = (vox.key % l.plane() as u64) as usize;
        let (mut n, mut sum) = (f64::from(vox.n), vox.sum.map(f64::from));
        for dk in [-1isize, 1] {
            let kk = k as isize + dk;
            if kk < 0 || kk as usize >= l.nz || self.label(kk, c) != BAND {
                continue;
            }
            let Some(other) = v.find(kk as usize, c) else {
                continue;
            };
            let same = self
                .normal(kk, c)
                .is_some_and(|o| is_face(o) && o[2] * nrm[2] > 0.0);
            if same {
                let on = f64::from(other.n);
                n += on;
                sum[0] += f64::from(other.sum[0]);
                sum[1] += f64::from(other.sum[1]);
                sum[2] += f64::from(other.sum[2]) + on * dk as f64 * l.slice;
            }
        }
        sum.map(|s| s / n.max(1.0))
    }

    /// The solid share of slab `k`'s band cells without points (bridged gaps, holes in a face),
    /// marked `NO_POINTS` in `out`: solid where they lie inside the solid; beside band cells
    /// with points, the mean share of those; further in, that of the nearest faces (`face`: band
    /// cells with points whose surface runs more across the slab than along it), ring by ring
    /// inwards, so that a hole in a roof takes the roof's share. ½ where no face reaches: a
    /// wall's shares run from its outer cells to its inner ones and say nothing of a face
    /// (an open tube's end). Only the first ring took a share before, the rest ½: on a bulbous
    /// stupa at 600 000 points with holes, a slab across a holed roof read 9.57 m³ for 8.31.
    fn fill_unseen(&self, k: isize, out: &mut [f32], faces: &[usize]) {
        let (nx, ny) = (self.lattice.nx, self.lattice.ny);
        let with_points = |c: usize, out: &[f32]| out[c] != NO_POINTS && self.label(k, c) == BAND;
        let around = |c: usize| {
            let (i, j) = (c % nx, c / nx);
            (j.saturating_sub(1)..=(j + 1).min(ny - 1)).flat_map(move |jj| {
                (i.saturating_sub(1)..=(i + 1).min(nx - 1)).map(move |ii| jj * nx + ii)
            })
        };
        let mean = |cells: &mut dyn Iterator<Item = usize>, out: &[f32]| {
            let (sum, n) = cells.fold((0.0f32, 0u32), |(s, n), d| (s + out[d], n + 1));
            (n > 0).then(|| sum / n as f32)
        };
        let (solid, unseen): (Vec<usize>, Vec<usize>) = (0..out.len())
            .filter(|&c| out[c] == NO_POINTS)
            .partition(|&c| self.inside_solid(k, c));
        // The first ring, from every band cell with points beside it; it passes a face's share on.
        let mut known = vec![false; out.len()];
        for &c in faces {
            known[c] = with_points(c, out);
        }
        let first: Vec<(usize, Option<f32>, bool)> = unseen
            .iter()
            .map(|&c| {
                let w = mean(&mut around(c).filter(|&d| with_points(d, out)), out);
                (c, w, around(c).any(|d| known[d]))
            })
            .collect();
        let mut todo = Vec::new();
        for (c, w, by_face) in first {
            match w {
                Some(w) => {
                    out[c] = w;
                    known[c] = by_face;
                }
                None => todo.push(c),
            }
        }
        // Each ring's cells are those left with a known cell beside them, so after the first
        // ring only the cells beside the last ring are looked at (`todo` stays sorted).
        let mut next = todo.clone();
        loop {
            let ring: Vec<(usize, f32)> = next
                .iter()
                .filter_map(|&c| mean(&mut around(c).filter(|&d| known[d]), out).map(|w| (c, w)))
                .collect();
            if ring.is_empty() {
                break;
            }
            for &(c, w) in &ring {
                out[c] = w;
                known[c] = true;
            }
            todo.retain(|&c| !known[c]);
            next.clear();
            for &(c, _) in &ring {
                next.extend(around(c).filter(|d| todo.binary_search(d).is_ok()));
            }
            next.sort_unstable();
            next.dedup();
        }
        for c in todo {
            out[c] = 0.5;
        }
        for c in solid {
            out[c] = 1.0;
        }
    }

    /// Share of the surface not seen: cells the chords added against those holding points
    /// (calibrated on punched holes: 13.5 % of a pagoda's points removed in 30 patches read
    /// about as much).
    pub fn bridged_share(&self, v: &Voxels) -> f64 {
        let chords = self.chord_cells as f64;
        let seen = v.all().len() as f64;
        chords / (chords + seen).max(1.0)
    }

    /// Share of the slabs holding points whose band encloses no interior (open outlines).
    pub fn open_share(&self, v: &Voxels) -> f64 {
        let (mut occupied, mut open) = (0usize, 0usize);
        for k in 0..self.lattice.nz {
            if v.slab(k).is_empty() {
                continue;
            }
            occupied += 1;
            let words = &self.interior[k * self.words..(k + 1) * self.words];
            if words.iter().all(|w| *w == 0) {
                open += 1;
            }
        }
        open as f64 / occupied.max(1) as f64
    }

    /// Whether slab `k`'s points are the noise of a surface in the slab next to it (`spills`).
    pub fn is_spill(&self, k: usize) -> bool {
        self.spill[k]
    }

    /// Whether slab `k` holds surface whose outline stays open after the bridging and the
    /// borrowed footprints (its section fills under `OPEN_HULL_SHARE` of its surface's convex
    /// hull): an opening wider than the bridge, or a break that left no scanned fracture
    /// surface. Such a slab counts little more than its band, so it reads as mostly missing.
    pub fn is_open(&self, k: usize) -> bool {
        self.open[k]
    }

    /// Runs `f` on every slab (its index, band and interior masks, which `f` may change; it
    /// returns `None` when it changed nothing) and finds again whether each changed slab's
    /// outline is open; a changed slab's lent shares become those `f` gave. Returns the solid
    /// cells `f` added, 0 for the slabs it left alone, and the changed slabs' labels as they
    /// were.
    pub(super) fn update_slabs(
        &mut self,
        f: impl Fn(usize, &mut [u64], &mut [u64]) -> Option<SlabChange> + Sync,
    ) -> (Vec<f64>, Saved) {
        let l = self.lattice;
        let words = self.words;
        let out: Vec<Option<(SlabChange, bool, SavedSlab)>> = self
            .band
            .par_chunks_mut(words)
            .zip(self.interior.par_chunks_mut(words))
            .enumerate()
            .map(|(k, (b, inn))| {
                let (band, interior) = (b.to_vec(), inn.to_vec());
                let was = SavedSlab {
                    k,
                    band,
                    interior,
                    open: false,
                    lent: Vec::new(),
                };
                f(k, b, inn).map(|change| (change, slab_open(&l, b, inn), was))
            })
            .collect();
        let mut added = Vec::with_capacity(out.len());
        let mut saved = Saved::default();
        for (k, changed) in out.into_iter().enumerate() {
            let Some(((a, lent), open, was)) = changed else {
                added.push(0.0);
                continue;
            };
            added.push(a);
            saved.slabs.push(SavedSlab {
                open: self.open[k],
                lent: std::mem::replace(&mut self.lent[k], lent),
                ..was
            });
            self.open[k] = open;
        }
        (added, saved)
    }

    /// Swaps the labels of the slabs `saved` holds with its own: twice gives both back.
    fn swap(&mut self, saved: &mut Saved) {
        let words = self.words;
        for s in &mut saved.slabs {
            let at = s.k * words..(s.k + 1) * words;
            self.band[at.clone()].swap_with_slice(&mut s.band);
            self.interior[at].swap_with_slice(&mut s.interior);
            std::mem::swap(&mut self.open[s.k], &mut s.open);
            std::mem::swap(&mut self.lent[s.k], &mut s.lent);
        }
    }

    /// Section areas per slab (`areas`) with the labels `saved` holds (as they were before
    /// `update_slabs` changed them), given `now`, the areas with the labels as they are: a
    /// slab whose shares read no changed slab keeps its area.
    pub fn areas_before(&mut self, v: &Voxels, saved: &mut Saved, now: &[f64]) -> Vec<f64> {
        let nz = self.lattice.nz;
        let mut read = vec![false; nz];
        for k in saved.slabs.iter().map(|s| s.k) {
            read[k.saturating_sub(SHARE_REACH)..=(k + SHARE_REACH).min(nz - 1)].fill(true);
        }
        let cell2 = self.lattice.cell * self.lattice.cell;
        self.swap(saved);
        let before = (0..nz)
            .into_par_iter()
            .map_init(Vec::new, |buf, k| {
                if read[k] {
                    self.weights(v, k, buf) * cell2
                } else {
                    now[k]
                }
            })
            .collect();
        self.swap(saved);
        before
    }

    /// Section areas per slab (cloud units²).
    pub fn areas(&self, v: &Voxels) -> Vec<f64> {
        let cell2 = self.lattice.cell * self.lattice.cell;
        (0..self.lattice.nz)
            .into_par_iter()
            .map_init(Vec::new, |buf, k| self.weights(v, k, buf) * cell2)
            .collect()
    }
}

/// A surface that runs more across the slab than along it (a roof, an underside).
fn is_face(nrm: [f64; 3]) -> bool {
    nrm[2] * nrm[2] > nrm[0] * nrm[0] + nrm[1] * nrm[1]
}

/// Share of a slab's height next to either of its faces within which a surface's noise spills
/// over: a slice is 4 point spacings, and the noise of a surface a few hundredths of that.
const SPILL_DEPTH: f64 = 0.125;
/// Least share of a slab's points in cells whose points lie within `SPILL_DEPTH` of one face
/// (on average) for the slab to be a spill. Counted in points, not cells: a wall's cells hold
/// points over the slab's whole height, while a roof's noise leaves a few a cell, so a wide
/// roof just above a slab's bottom does not make the walls below it a spill.
const SPILL_SHARE: f64 = 0.9;

/// Whether slab `k` holds nothing but the noise of a surface in the slab next to it: nearly all
/// its points lie in cells whose points lie just inside one of its faces, and at least half of
/// those have more points right across that face (the face lies there, not in this slab).
/// (A break's fracture face at the top of a slab leaves a scatter of points in the slab above,
/// which the closing would enclose and the reference would close along: 455 of 468 cells from
/// 25 points, on a temple broken 4 cm below a slab's bottom.)
fn spills(v: &Voxels, k: usize) -> bool {
    let l = v.lattice;
    let cells = v.slab(k);
    let plane = l.plane() as u64;
    let depth = SPILL_DEPTH * l.slice;
    let onto = |other: Option<usize>, near: &dyn Fn(f64) -> bool| -> bool {
        let Some(other) = other.filter(|o| *o < l.nz).map(|o| v.slab(o)) else {
            return false;
        };
        let close: Vec<&Voxel> = cells.iter().filter(|c| near(c.mean()[2])).collect();
        let backed = close
            .iter()
            .filter(|c| {
                other
                    .binary_search_by_key(&(c.key % plane), |o| o.key % plane)
                    .is_ok_and(|at| other[at].n >= c.n)
            })
            .count();
        let points = |cs: &mut dyn Iterator<Item = &Voxel>| cs.map(|c| u64::from(c.n)).sum::<u64>();
        let near_points = points(&mut close.iter().copied());
        near_points as f64 >= SPILL_SHARE * points(&mut cells.iter()) as f64
            && 2 * backed >= close.len()
    };
    !cells.is_empty()
        && (onto(k.checked_sub(1), &|z| z < depth) || onto(Some(k + 1), &|z| z > l.slice - depth))
}

/// Whether a slab (its `band` and `interior` bit masks) holds surface whose section fills under
/// `OPEN_HULL_SHARE` of that surface's convex hull.
fn slab_open(l: &Lattice, band: &[u64], interior: &[u64]) -> bool {
    if count(band) == 0 {
        // Nothing here (above a break, or above the top): missing, not open.
        return false;
    }
    // An open ring's section is its band, a small part of what its surface surrounds; so is
    // one whose chords closed only pockets of it. A roof, or the top of a fracture face, is
    // band too, but fills its outline.
    let cells = (count(band) + count(interior)) as f64;
    cells < OPEN_HULL_SHARE * hull_cells(l, band)
}

/// A section smaller than this share of its surface's convex hull is open. Closed sections of
/// solids fill most of their hull (a square or a circle all of it, a cross plan with porches
/// a half and more, a wedge cut out of a tier leaves three quarters); a ring read as its band
/// alone fills a few per cent.
const OPEN_HULL_SHARE: f64 = 0.5;

/// Cells covered by the convex hull of the set cells of `mask` (one slab of `l`): the area of
/// the hull of their centres plus half its perimeter and one cell (the cells' own extent beyond
/// their centres, exact for an axis-aligned rectangle of cells).
fn hull_cells(l: &Lattice, mask: &[u64]) -> f64 {
    let mut pts: Vec<(i64, i64)> = (0..l.plane())
        .filter(|&c| mask[c / 64] >> (c % 64) & 1 == 1)
        .map(|c| ((c % l.nx) as i64, (c / l.nx) as i64))
        .collect();
    if pts.is_empty() {
        return 0.0;
    }
    pts.sort_unstable();
    let hull = convex_hull(&pts);
    let n = hull.len();
    let (mut twice_area, mut perimeter) = (0i64, 0.0f64);
    for i in 0..n {
        let (a, b) = (hull[i], hull[(i + 1) % n]);
        twice_area += a.0 * b.1 - b.0 * a.1;
        perimeter += (((b.0 - a.0).pow(2) + (b.1 - a.1).pow(2)) as f64).sqrt();
    }
    twice_area.abs() as f64 / 2.0 + perimeter / 2.0 + 1.0
}

/// Clears the cells of `region` (one slab of `l`) that lie beyond the walls of `band`: a cell
/// within `LENDER_RIM` cells of the region's outline whose next `LENDER_RIM` cells towards the
/// region's centroid hold a cell of `band`. Where the band has a gap, nothing stands inward of
/// the rim and it is kept.
fn trim_beyond_walls(l: &Lattice, band: &[u64], region: &mut [u64]) {
    let (nx, ny) = (l.nx, l.ny);
    let cells: Vec<usize> = (0..l.plane()).filter(|&c| bit(region, c)).collect();
    if cells.is_empty() {
        return;
    }
    let n = cells.len() as f64;
    let centroid = (
        (cells.iter().map(|&c| (c % nx) as f64).sum::<f64>() / n).round() as isize,
        (cells.iter().map(|&c| (c / nx) as f64).sum::<f64>() / n).round() as isize,
    );
    let outside: Vec<u8> = (0..l.plane()).map(|c| u8::from(!bit(region, c))).collect();
    let mut rim = vec![0u8; l.plane()];
    dilate(&outside, &mut rim, nx, ny, LENDER_RIM);
    let mut line = Vec::new();
    let cut: Vec<usize> = cells
        .into_iter()
        .filter(|&c| rim[c] == 1 && !bit(band, c))
        .filter(|&c| {
            line.clear();
            raster_line(((c % nx) as isize, (c / nx) as isize), centroid, &mut line);
            line.iter()
                .skip(1)
                .take(LENDER_RIM)
                .any(|&(i, j)| bit(band, j as usize * nx + i as usize))
        })
        .collect();
    for c in cut {
        region[c / 64] &= !(1 << (c % 64));
    }
}

/// Cells of a lender's rim that may lie beyond the borrower's walls: `followed` counts an outline
/// within two cells of the walls as followed, and a wall is a cell thick.
const LENDER_RIM: usize = 3;

/// The convex hull of sorted, distinct points (Andrew's monotone chain), counter-clockwise,
/// without collinear points; fewer than three points come back as they are.
fn convex_hull(pts: &[(i64, i64)]) -> Vec<(i64, i64)> {
    if pts.len() < 3 {
        return pts.to_vec();
    }
    let cross = |o: (i64, i64), a: (i64, i64), b: (i64, i64)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    let mut hull: Vec<(i64, i64)> = Vec::with_capacity(2 * pts.len());
    for pass in [pts.iter().collect::<Vec<_>>(), pts.iter().rev().collect()] {
        let start = hull.len();
        for &p in pass {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// A cell that is interior in the slabs above and below it and holds no surface is interior: a
/// ring left open in one slab (a sparse stretch the bridging missed) is filled from its
/// neighbours instead of being lost, with the slabs next to it.
fn promote_enclosed(band: &[u64], interior: &mut [u64], words: usize) {
    let nz = band.len() / words;
    let promote: Vec<(usize, u64)> = (1..nz.saturating_sub(1))
        .flat_map(|k| (0..words).map(move |w| (k, w)))
        .filter_map(|(k, w)| {
            let at = k * words + w;
            let p = interior[at - words] & interior[at + words] & !band[at] & !interior[at];
            (p != 0).then_some((at, p))
        })
        .collect();
    for (at, p) in promote {
        interior[at] |= p;
    }
}

/// Whether a slab's ring encloses its inside: it holds surface, and at least half as many
/// interior cells as band cells (a closed section of a solid is mostly interior; an open ring,
/// a roof or a spire's tip is mostly band).
fn closed(band: &[u64], interior: &[u64]) -> bool {
    let b = count(band);
    b > 0 && 2 * count(interior) >= b
}

/// Rings that stay open over a few slabs (a hole in the scan larger than the chords reach,
/// the base hidden on one side) take the interior of a closed slab near them, or the inside of
/// a roof's footprint, minus their own surface: of the nearest such slabs above and below, at most `reach` slabs away, the one
/// whose outline the open slab's own surface follows best, if it follows at least
/// `FOLLOWED` of it. (A removed piece leaves a scanned fracture surface, so its slabs are
/// closed and keep their own interior; a tier's step inside the run picks the neighbour of
/// the right size.) Slabs above the last closed one (a spire's tip, the slabs above a break)
/// are left as they are. A ring open by itself (`own_closed` false) but closed by a core that
/// the slabs around filled in it (`promote_enclosed`: a narrower slab above) is open too,
/// unless its surface stands deep inside the lender's footprint, as a fracture face does.
fn fill_open_runs(
    l: &Lattice,
    band: &[u64],
    interior: &mut [u64],
    words: usize,
    reach: usize,
    own_closed: &[bool],
) {
    let nz = band.len() / words;
    let slab = |m: &[u64], k: usize| m[k * words..(k + 1) * words].to_vec();
    let is_closed: Vec<bool> = (0..nz)
        .map(|k| closed(&slab(band, k), &slab(interior, k)))
        .collect();
    // What a slab can lend: the inside of its footprint (surface and interior) if its ring is
    // closed or its surface fills the footprint (a roof, a tier's top); an open ring nothing.
    let footprint_inside = |k: usize| {
        let footprint: Vec<u64> = slab(band, k)
            .iter()
            .zip(slab(interior, k))
            .map(|(b, i)| b | i)
            .collect();
        let inner = inside_outline(l, &footprint);
        (footprint, inner)
    };
    // Only whether each slab lends is kept: the regions are rebuilt for the slabs that borrow
    // (one plane per slab for all of them would grow with the lattice).
    let lends: Vec<bool> = (0..nz)
        .map(|k| {
            let (footprint, inner) = footprint_inside(k);
            let edge = count(&footprint) - count(&inner);
            is_closed[k] || count(&inner) >= ROOF_RATIO * edge.max(1)
        })
        .collect();
    let has_band = |k: usize| band[k * words..(k + 1) * words].iter().any(|w| *w != 0);
    let nearest = |k: usize, up: bool| {
        (1..=reach)
            .map(|d| if up { k + d } else { k.wrapping_sub(d) })
            .take_while(|&kk| kk < nz && has_band(kk))
            .find(|&kk| lends[kk])
    };
    let fills: Vec<(usize, Vec<u64>)> = (0..nz)
        .filter(|&k| has_band(k) && !(is_closed[k] && own_closed[k]))
        .filter_map(|k| {
            let own = slab(band, k);
            let cored = is_closed[k];
            [nearest(k, true), nearest(k, false)]
                .into_iter()
                .flatten()
                .map(|kk| footprint_inside(kk).1)
                .map(|from| (followed(l, &own, &from), from))
                .filter(|(f, _)| *f >= FOLLOWED)
                .filter(|(_, from)| !cored || !fractured(l, &own, from))
                .max_by(|a, b| a.0.total_cmp(&b.0))
                .map(|(_, mut from)| {
                    // A lender a tier wider than the run, whose walls stand just inside its
                    // outline, would lend its rim beyond them.
                    trim_beyond_walls(l, &own, &mut from);
                    (k, from)
                })
        })
        .collect();
    for (k, from) in fills {
        for (w, f) in from.iter().enumerate() {
            let at = k * words + w;
            interior[at] |= f & !band[at];
        }
    }
}

/// Cells inside a footprint's outline beyond which a slab's surface is a face across it.
const DEEP_CELLS: usize = 3;
/// Share of a slab's surface cells that may lie that deep in a lender's footprint (noise, a
/// stray point) before the surface counts as a fracture face.
const DEEP_FACE: f64 = 0.1;

/// Whether over `DEEP_FACE` of the cells of `band` lie more than `DEEP_CELLS` cells inside
/// `region` (bit masks of one slab of `l`): a fracture face across the footprint.
fn fractured(l: &Lattice, band: &[u64], region: &[u64]) -> bool {
    let mut deep = region.to_vec();
    for _ in 0..DEEP_CELLS {
        deep = inside_outline(l, &deep);
    }
    let inside: Vec<u64> = band.iter().zip(&deep).map(|(a, b)| a & b).collect();
    count(&inside) as f64 > DEEP_FACE * count(band).max(1) as f64
}

/// Cells set in a bit mask.
fn count(mask: &[u64]) -> usize {
    mask.iter().map(|x| x.count_ones() as usize).sum()
}

/// A slab whose surface fills its footprint (a roof, a tier's top) holds at least this many
/// cells inside the footprint's outline per cell on it; an open ring holds almost none.
const ROOF_RATIO: usize = 4;

/// The cells of `region` (bit masks of one slab of `l`) that have all four neighbours in it,
/// 64 cells at a time: the plane's bits shifted by one cell and by one row are the neighbours
/// (cells off the plane 0), and the cells of the first and last columns, whose neighbours
/// across the border are the next row's and the last row's, are taken off.
pub(super) fn inside_outline(l: &Lattice, region: &[u64]) -> Vec<u64> {
    let nx = l.nx;
    // Bit c of the plane shifted by `by` cells towards higher cells (negative: lower).
    let shifted = |w: usize, by: isize| -> u64 {
        let word = |at: isize| {
            usize::try_from(at)
                .ok()
                .and_then(|a| region.get(a))
                .copied()
                .unwrap_or(0)
        };
        let (q, r) = (by.div_euclid(64), by.rem_euclid(64) as u32);
        let at = w as isize - q;
        if r == 0 {
            word(at)
        } else {
            word(at) << r | word(at - 1) >> (64 - r)
        }
    };
    let mut border = vec![0u64; region.len()];
    for j in 0..l.ny {
        for c in [j * nx, j * nx + nx - 1] {
            border[c / 64] |= 1 << (c % 64);
        }
    }
    let step = nx as isize;
    (0..region.len())
        .map(|w| {
            region[w]
                & shifted(w, 1)
                & shifted(w, -1)
                & shifted(w, step)
                & shifted(w, -step)
                & !border[w]
        })
        .collect()
}

/// Share of a neighbour's interior outline an open ring must follow to take its interior.
const FOLLOWED: f64 = 0.5;

/// Share of the outline of `region` (its cells with a 4-neighbour outside it) within two cells
/// of a cell of `band` (bit masks of one slab of `l`).
fn followed(l: &Lattice, band: &[u64], region: &[u64]) -> f64 {
    let (nx, ny) = (l.nx, l.ny);
    let own: Vec<u8> = (0..l.plane()).map(|c| u8::from(bit(band, c))).collect();
    let mut near = vec![0u8; l.plane()];
    dilate(&own, &mut near, nx, ny, 2);
    let (mut outline, mut hit) = (0usize, 0usize);
    // The outline: the region's cells with a 4-neighbour outside it or on the plane's border.
    let inner = inside_outline(l, region);
    for (w, (r, i)) in region.iter().zip(&inner).enumerate() {
        let mut edge = r & !i;
        while edge != 0 {
            let c = w * 64 + edge.trailing_zeros() as usize;
            outline += 1;
            hit += usize::from(near[c] == 1);
            edge &= edge - 1;
        }
    }
    hit as f64 / outline.max(1) as f64
}

/// Whether cell `c` is set in the bit mask `m`.
pub(super) fn bit(m: &[u64], c: usize) -> bool {
    m[c / 64] >> (c % 64) & 1 == 1
}

/// A closed surface puts a band cell between interior and exterior vertically too: an interior
/// cell with exterior directly above or below is a hole in a face or a scatter of noise points
/// that the bridging enclosed (the layer of noise just above a roof), so it becomes band —
/// repeated until no cell changes.
fn demote_unsupported(band: &mut [u64], interior: &mut [u64], words: usize) {
    let nz = band.len() / words;
    loop {
        let mut changed = false;
        for k in 0..nz {
            for w in 0..words {
                let at = k * words + w;
                let exterior = |kk: usize| !(band[kk * words + w] | interior[kk * words + w]);
                let mut open = 0u64;
                open |= if k > 0 { exterior(k - 1) } else { !0 };
                open |= if k + 1 < nz { exterior(k + 1) } else { !0 };
                let demote = interior[at] & open;
                if demote != 0 {
                    interior[at] &= !demote;
                    band[at] |= demote;
                    changed = true;
                }
            }
        }
        if !changed {
            break;
        }
    }
}

/// Labels slab `k` into `grid`. Openings of up to `chord` cells between ring ends are closed
/// by straight chords (band without points: a hole in the scan leaves the ring's two ends
/// facing each other, while removed masonry leaves a scanned fracture surface and no ends).
/// Smaller gaps are bridged by growing the band `closing` cells for the exterior flood only;
/// the flooded exterior is then grown back by as much, so the band itself (and with it the
/// area) is not thickened. (A closing — dilation then erosion — would reopen gaps at convex
/// corners, where sparse rings break most; a disc large enough to bridge a hole would bite
/// into the ring behind it and fill notches.)
fn label_slab(
    l: &Lattice,
    v: &Voxels,
    k: usize,
    (closing, chord): (usize, usize),
    grid: &mut [u8],
    tmp: &mut [u8],
    stack: &mut Vec<usize>,
) -> u64 {
    let (nx, ny) = (l.nx, l.ny);
    grid.fill(0);
    let plane = l.plane() as u64;
    for vox in v.slab(k) {
        grid[(vox.key % plane) as usize] = 1;
    }
    // Chord cells without points, and whether each lies beyond what the closing bridges.
    let mut bridged: Vec<(usize, bool)> = Vec::new();
    if chord >= 2 {
        // Ends are found on the band grown by the closing, where a sparse ring is whole.
        dilate(grid, tmp, nx, ny, closing);
        for c in chords(
            (tmp, grid),
            nx,
            ny,
            chord,
            (RIM + 2 * closing as isize, closing),
        ) {
            if grid[c] == 0 {
                bridged.push((c, tmp[c] == 0));
            }
            tmp[c] = 1;
            grid[c] = 1;
        }
    }
    // tmp: 1 = the grown band, 0 = free; the flood marks the exterior 2.
    dilate(grid, tmp, nx, ny, closing);
    flood_from_border(tmp, nx, ny, stack);
    for c in tmp.iter_mut() {
        *c = u8::from(*c == 2);
    }
    // The exterior grown back by `closing`, written beside the band: grid = 1 band, then
    // BAND / EXTERIOR / INTERIOR.
    let band: Vec<bool> = grid.iter().map(|c| *c == 1).collect();
    dilate(tmp, grid, nx, ny, closing);
    for (c, b) in grid.iter_mut().zip(band) {
        *c = if b {
            BAND
        } else if *c == 1 {
            EXTERIOR
        } else {
            INTERIOR
        };
    }
    // A chord with no exterior beside it lies inside another (the straight one inside the
    // chord round a corner): it bounds nothing, and its cells are interior.
    let mut added = 0;
    bridged.sort_unstable();
    bridged.dedup();
    for &(c, beyond) in &bridged {
        let (i, j) = ((c % nx) as isize, (c / nx) as isize);
        let outside = (-1..=1).any(|dj| {
            (-1..=1).any(|di| {
                let (a, b) = (i + di, j + dj);
                a >= 0
                    && b >= 0
                    && (a as usize) < nx
                    && (b as usize) < ny
                    && grid[b as usize * nx + a as usize] == EXTERIOR
            })
        });
        if outside {
            added += u64::from(beyond);
        } else {
            grid[c] = INTERIOR;
        }
    }
    added
}

/// Marks 2 every free (0) cell of `grid` 4-connected to the border through free cells: a span
/// fill, each free run of a row marked at once and the runs touching it above and below queued
/// by their first cell (a cell stack pushed every cell four times, each pop a division).
fn flood_from_border(grid: &mut [u8], nx: usize, ny: usize, stack: &mut Vec<usize>) {
    stack.clear();
    for i in 0..nx {
        stack.extend([i, (ny - 1) * nx + i]);
    }
    for j in 0..ny {
        stack.extend([j * nx, j * nx + nx - 1]);
    }
    while let Some(c) = stack.pop() {
        if grid[c] != 0 {
            continue;
        }
        let row = c / nx * nx;
        let (mut a, mut b) = (c, c);
        while a > row && grid[a - 1] == 0 {
            a -= 1;
        }
        while b + 1 < row + nx && grid[b + 1] == 0 {
            b += 1;
        }
        grid[a..=b].fill(2);
        let above = row.checked_sub(nx);
        let below = Some(row + nx).filter(|&r| r < nx * ny);
        for other in [above, below].into_iter().flatten() {
            let mut run = false;
            for x in a - row..=b - row {
                let free = grid[other + x] == 0;
                if free && !run {
                    stack.push(other + x);
                }
                run = free;
            }
        }
    }
}

/// Radius, in cells, of the square ring around a band cell on which `chords` counts the runs of
/// band, beyond the closing's growth: 3 sees past a two-cell-thick wall's own width.
const RIM: isize = 3;

/// Largest spread (see [`Circle`]) of a round slab, whose openings over a bend are closed
/// along its fitted circle instead of round a corner. Measured on rasterised outlines: a
/// square's sectors lie 0.09 of the fitted radius from it (three of its sides 0.10), an
/// octagon's under 0.02, a circle's under 0.01 from 8 cells of radius up, walls one to three
/// cells thick alike, and 0.03–0.065 on the rings of 4 cells of a spire, which keep the corner.
const ROUND_SPREAD: f64 = 0.05;

/// A ring end on a slab's grid: its cell, and the direction the ring runs out of it (none for a
/// piece of ring).
type End = ((isize, isize), Option<[f64; 2]>);

/// The cells of the chords that close a slab's openings: every end of a ring (a band cell
/// around which the band leaves in one direction only: one run, on the square ring `rim` cells
/// out, of the band connected to the cell inside that square; or none, for a piece of ring
/// wholly inside that square) is joined to the nearest other
/// end at most `max` cells away by a straight line that crosses free cells and no band on its
/// way (across an opening). Only the connected band counts, or the far side of an opening
/// narrower than the rim would make its ends look like the middle of a ring. The ends on
/// either side of an opening are each other's nearest; joining every pair instead meshes the
/// inside of a small, sparse ring with chords and leaves it no interior.
fn chords(
    (grid, points): (&[u8], &[u8]),
    nx: usize,
    ny: usize,
    max: usize,
    (rim, closing): (isize, usize),
) -> Vec<usize> {
    let band = Band {
        grid,
        w: nx as isize,
        h: ny as isize,
    };
    let ends = ring_ends(band, points, (rim, closing));
    let max2 = (max * max) as isize;
    let mut line = Vec::new();
    let mut out = Vec::new();
    let mut leg = Vec::new();
    // The slab's circle, if it is round: fitted once, at the first opening over a bend.
    let mut round: Option<Option<Circle>> = None;
    for &(a, da) in &ends {
        let Some((b, db)) = nearest_across(band, &ends, (a, da), max2, &mut line) else {
            continue;
        };
        // Where the two ends run towards a corner the opening hides, the chord goes round it.
        let corner = da
            .zip(db)
            .and_then(|(da, db)| corner(a, da, b, db))
            .filter(|&x| band.free_corner(a, x, b, &mut leg));
        line.clear();
        let circle = |round: &mut Option<Option<Circle>>| {
            *round.get_or_insert_with(|| {
                Circle::fitted(points, nx).filter(|c| c.spread < ROUND_SPREAD)
            })
        };
        match corner.map(|x| (x, circle(&mut round))) {
            Some((x, Some(c))) => c.arc(a, x, b, &mut line),
            Some((x, None)) => {
                raster_line(a, x, &mut line);
                raster_line(x, b, &mut line);
            }
            None => raster_line(a, b, &mut line),
        }
        out.extend(line.iter().map(|&(i, j)| (j * band.w + i) as usize));
    }
    out
}

/// A slab's grown band as [`chords`] reads it: a `w` × `h` grid of 0/1 cells, free off the
/// grid.
#[derive(Clone, Copy)]
struct Band<'a> {
    grid: &'a [u8],
    w: isize,
    h: isize,
}

impl Band<'_> {
    /// Whether cell (i, j) is band.
    fn at(&self, i: isize, j: isize) -> bool {
        i >= 0 && j >= 0 && i < self.w && j < self.h && self.grid[(j * self.w + i) as usize] == 1
    }

    /// The line from `a` to `b` crosses free cells, and only free cells, between the band
    /// around `a` and the band around `b`: it spans an opening.
    fn free_between(
        &self,
        a: (isize, isize),
        b: (isize, isize),
        line: &mut Vec<(isize, isize)>,
    ) -> bool {
        line.clear();
        raster_line(a, b, line);
        let inner: Vec<_> = line.iter().skip_while(|p| self.at(p.0, p.1)).collect();
        let mut mid = inner
            .iter()
            .rev()
            .skip_while(|p| self.at(p.0, p.1))
            .peekable();
        mid.peek().is_some() && mid.all(|p| !self.at(p.0, p.1))
    }

    /// Whether the corner `x` is a free cell on the grid, and the legs from `a` to it and from
    /// it to `b` cross no band once they leave `a`'s and before they reach `b`'s.
    fn free_corner(
        &self,
        a: (isize, isize),
        x: (isize, isize),
        b: (isize, isize),
        leg: &mut Vec<(isize, isize)>,
    ) -> bool {
        (0..self.w).contains(&x.0) && (0..self.h).contains(&x.1) && !self.at(x.0, x.1) && {
            leg.clear();
            raster_line(a, x, leg);
            let from_a = leg
                .iter()
                .skip_while(|p| self.at(p.0, p.1))
                .all(|p| !self.at(p.0, p.1));
            leg.clear();
            raster_line(x, b, leg);
            let mut to_b = leg.iter().rev().skip_while(|p| self.at(p.0, p.1));
            from_a && to_b.all(|p| !self.at(p.0, p.1))
        }
    }
}

/// The ends of the rings in `band` (see [`chords`]), each moved to the nearest cell holding
/// points, sorted by cell and one per cell.
fn ring_ends(band: Band, points: &[u8], (rim, closing): (isize, usize)) -> Vec<End> {
    let (w, h) = (band.w, band.h);
    let mut window = Window::new(rim);
    let rows = BitRows::new(band.grid, w as usize, h as usize);
    let span = (2 * rim + 1) as usize;
    // Each end with the direction the ring runs out of it (from the centroid of the band
    // behind it); a piece has none.
    let mut ends: Vec<End> = Vec::new();
    for (c, _) in band.grid.iter().enumerate().filter(|(_, g)| **g == 1) {
        let (i, j) = (c as isize % w, c as isize / w);
        window.reach(|dj| rows.bits(j + dj, i - rim, span));
        let (any, runs) = window.ring_runs();
        // A piece wholly inside the window (a stretch of ring between two openings, a
        // lone point in one) is an end too.
        let end = if !any {
            Some(None)
        } else if runs == 1 && window.count() <= window.area() * THIN_SHARE {
            Some(window.heading())
        } else {
            None
        };
        if let Some(heading) = end {
            ends.push((snap_to_points(points, (w, h), closing, (i, j)), heading));
        }
    }
    ends.sort_by_key(|e| e.0);
    ends.dedup_by_key(|e| e.0);
    ends
}

/// An end of the grown band, moved to the nearest cell holding points (within `closing` cells;
/// itself if none), so that the chords run where the surface does and not `closing` cells
/// outside it.
fn snap_to_points(
    points: &[u8],
    (w, h): (isize, isize),
    closing: usize,
    (i, j): (isize, isize),
) -> (isize, isize) {
    let r = closing as isize;
    (-r..=r)
        .flat_map(|dj| (-r..=r).map(move |di| (i + di, j + dj)))
        .filter(|&(a, b)| a >= 0 && b >= 0 && a < w && b < h)
        .filter(|&(a, b)| points[(b * w + a) as usize] == 1)
        .min_by_key(|&(a, b)| (a - i).pow(2) + (b - j).pow(2))
        .unwrap_or((i, j))
}

/// The nearest end to `a` (at most √`max2` cells away) across an opening from it, facing it
/// and faced by it: one chord per end, not a mesh of them. `line` is scratch.
fn nearest_across(
    band: Band,
    ends: &[End],
    (a, da): End,
    max2: isize,
    line: &mut Vec<(isize, isize)>,
) -> Option<End> {
    ends.iter()
        .map(|&(b, db)| (b, db, (b.0 - a.0).pow(2) + (b.1 - a.1).pow(2)))
        .filter(|&(_, _, d2)| d2 > 0 && d2 <= max2)
        .filter(|&(b, db, _)| {
            faces(a, da, b, least_facing(db)) && faces(b, db, a, least_facing(da))
        })
        .filter(|&(b, _, _)| band.free_between(a, b, line))
        .min_by_key(|&(_, _, d2)| d2)
        .map(|(b, db, _)| (b, db))
}

/// The least cosine at which an end faces another whose direction is `d`: a piece must lie
/// ahead (or noise inside a ring beside an end takes its chord); a ring end may lie across a
/// corner.
fn least_facing(d: Option<[f64; 2]>) -> f64 {
    if d.is_some() {
        MIN_FACING_END
    } else {
        MIN_FACING
    }
}

/// Whether an end at `a` running along `da` faces `b`: the cosine of the angle between `da` and
/// the way to `b` is at least `least`; a piece (no direction) faces every way.
fn faces(a: (isize, isize), da: Option<[f64; 2]>, b: (isize, isize), least: f64) -> bool {
    da.is_none_or(|d| {
        let ab = [(b.0 - a.0) as f64, (b.1 - a.1) as f64];
        (d[0] * ab[0] + d[1] * ab[1]) >= least * ab[0].hypot(ab[1])
    })
}

/// Least cosine between an end's direction and the way to another ring end: an opening over
/// a corner puts the other end up to a right angle aside (and a little more on a sparse
/// ring), but never behind.
const MIN_FACING_END: f64 = -0.2;

/// The corner where the rays from `a` along `da` and from `b` along `db` (unit vectors) meet,
/// if they meet ahead of both, no farther from either than `a` is from `b`, at an angle
/// (nearly parallel rays are one straight wall).
fn corner(
    a: (isize, isize),
    da: [f64; 2],
    b: (isize, isize),
    db: [f64; 2],
) -> Option<(isize, isize)> {
    let cross = |u: [f64; 2], v: [f64; 2]| u[0] * v[1] - u[1] * v[0];
    let denom = cross(da, db);
    if denom.abs() < MIN_CORNER_SIN {
        return None;
    }
    let ab = [(b.0 - a.0) as f64, (b.1 - a.1) as f64];
    let t = cross(ab, db) / denom;
    let s = cross(ab, da) / denom;
    let span = ab[0].hypot(ab[1]);
    // Both ends must face the opening (a ragged edge of a roof has ends that face outwards).
    let facing = (da[0] * ab[0] + da[1] * ab[1]) / span >= MIN_FACING
        && -(db[0] * ab[0] + db[1] * ab[1]) / span >= MIN_FACING;
    (facing && t > 0.0 && s > 0.0 && t <= span && s <= span).then(|| {
        (
            (a.0 as f64 + t * da[0]).round() as isize,
            (a.1 as f64 + t * da[1]).round() as isize,
        )
    })
}

/// Largest share of its window the band around an end may fill: the end of a ring fills a
/// strip (a quarter of the window for a wall two cells thick, grown by the closing), the edge
/// of a roof or of a wide band half of it, and is no end.
const THIN_SHARE: f64 = 0.4;

/// Cosine of the largest angle between an end's direction and the chord for the chord to go
/// round a corner (60°: a right-angled corner puts 45° there).
const MIN_FACING: f64 = 0.5;

/// Sine of the smallest angle between two ring ends' directions that makes a corner: under
/// about 25° they are one wall (or one gently curved ring) and the straight chord is closer.
const MIN_CORNER_SIN: f64 = 0.42;

/// A slab's 0/1 grid packed as bit rows, 64 cells a word, for reading windows of it a row at a
/// time. Each row has a word of zeros before it and two after, so that a window reaching up
/// to 64 cells off the grid on the left and anywhere up to the row's end on the right is read
/// from three consecutive words without a bounds case.
struct BitRows {
    words: usize,
    nx: isize,
    ny: isize,
    bits: Vec<u64>,
}

/// Words of zeros before each of [`BitRows`]' rows; two more follow it.
const LEAD: usize = 1;

impl BitRows {
    fn new(grid: &[u8], nx: usize, ny: usize) -> BitRows {
        let words = nx.div_ceil(64) + LEAD + 2;
        let mut bits = vec![0u64; words * ny];
        for (line, row) in grid.chunks_exact(nx).zip(bits.chunks_exact_mut(words)) {
            for (i, _) in line.iter().enumerate().filter(|(_, v)| **v == 1) {
                row[LEAD + i / 64] |= 1 << (i % 64);
            }
        }
        BitRows {
            words,
            nx: nx as isize,
            ny: ny as isize,
            bits,
        }
    }

    /// Cells `i0 .. i0 + len` of row `j` (up to 128), cell `i0 + t` at bit t; cells off the
    /// grid are 0.
    fn bits(&self, j: isize, i0: isize, len: usize) -> u128 {
        if j < 0 || j >= self.ny || i0 >= self.nx || len == 0 {
            return 0;
        }
        let lead = (64 * LEAD) as isize;
        if i0 < -lead {
            // The cells before the lead word are off the grid.
            let skip = (-lead - i0) as usize;
            return if skip >= len {
                0
            } else {
                self.bits(j, -lead, len - skip) << skip
            };
        }
        let row = &self.bits[j as usize * self.words..(j as usize + 1) * self.words];
        let x = (i0 + lead) as usize;
        let (w, b) = (x / 64, (x % 64) as u32);
        let low = u128::from(row[w]) | u128::from(row[w + 1]) << 64;
        let mut out = low >> b;
        if b > 0 {
            out |= u128::from(row[w + 2]) << (128 - b);
        }
        if len < 128 {
            out &= (1u128 << len) - 1;
        }
        out
    }
}

/// The band cells of a square window (radius `r` around a cell) 8-connected to its centre
/// within the window, as one bit row per row of the window (column `r + di` for offset `di`).
struct Window {
    r: isize,
    side: isize,
    /// The band in the window, then the reached cells.
    band: Vec<u128>,
    seen: Vec<u128>,
}

impl Window {
    /// Windows up to 127 cells wide (`r` ≤ 63; `limits::CLOSING` keeps the chords' rim, 3 + 2 ×
    /// the closing, at 35 or less).
    fn new(r: isize) -> Window {
        let side = 2 * r + 1;
        assert!(
            side <= 127,
            "a window of radius {r} is wider than its bit rows"
        );
        Window {
            r,
            side,
            band: vec![0; side as usize],
            seen: vec![0; side as usize],
        }
    }

    /// Marks the cells (offsets from the centre) for which `band` holds and that connect to
    /// the centre through such cells inside the window: each row's reached cells are the runs
    /// of its band touching the reached cells of the rows beside it (grown by one cell either
    /// way, the diagonals) or its own; a row whose reached cells grow puts the rows beside it
    /// back on the list, until the list is empty (the connected set whatever the order the
    /// rows are taken in). A wall along a row is reached at once, not a cell per sweep. A
    /// window of at most 128 cells floods as one word instead (`reach_packed`).
    /// `band(dj)` is the window's row at offset `dj`, bit `r + di` for offset `di`.
    fn reach(&mut self, band: impl Fn(isize) -> u128) {
        let (r, side) = (self.r, self.side as usize);
        for (row, dj) in self.band.iter_mut().zip(-r..=r) {
            *row = band(dj);
        }
        self.seen.fill(0);
        let mid = r as usize;
        let centre = 1u128 << r;
        if self.band[mid] & centre == 0 {
            return;
        }
        if side * side <= 128 {
            self.reach_packed();
            return;
        }
        let width = side as u32;
        self.seen[mid] = runs_through(self.band[mid], centre, width);
        let rows = (1u128 << side) - 1;
        let beside = |t: usize| (0b101u128 << t >> 1) & rows;
        let spread = |m: u128| m | m << 1 | m >> 1;
        let mut todo = beside(mid);
        while todo != 0 {
            let t = todo.trailing_zeros() as usize;
            todo &= todo - 1;
            let mut near = self.seen[t];
            if t > 0 {
                near |= spread(self.seen[t - 1]);
            }
            if t + 1 < side {
                near |= spread(self.seen[t + 1]);
            }
            let grown = runs_through(self.band[t], near & self.band[t], width);
            if grown != self.seen[t] {
                self.seen[t] = grown;
                todo |= beside(t);
            }
        }
    }

    /// `reach` for a window of at most 128 cells (11 × 11: the default closing's), the whole
    /// window one word, row t at bits `t · side ..`: the reached cells grow by a cell in the
    /// eight directions a step (shifts by a cell and by a row, the cells that would wrap
    /// round a row's end masked off), cut to the band, until they stop growing.
    fn reach_packed(&mut self) {
        let (r, side) = (self.r as usize, self.side as usize);
        let cells = side * side;
        let band = (0..side).fold(0u128, |m, t| m | self.band[t] << (t * side));
        let column = |c: usize| (0..side).fold(0u128, |m, t| m | 1u128 << (t * side + c));
        let all = if cells == 128 {
            u128::MAX
        } else {
            (1u128 << cells) - 1
        };
        let (not_first, not_last) = (all & !column(0), all & !column(side - 1));
        let mut seen = 1u128 << (r * side + r);
        loop {
            let row = seen | (seen << 1) & not_first | (seen >> 1) & not_last;
            let grown = (row | row << side | row >> side) & band;
            if grown == seen {
                break;
            }
            seen = grown;
        }
        let row_mask = (1u128 << side) - 1;
        for (t, out) in self.seen.iter_mut().enumerate() {
            *out = seen >> (t * side) & row_mask;
        }
    }

    /// Whether any cell of the square ring on the window's edge is reached, and the number of
    /// runs of reached cells round it (none when all of it is): the ring read as four sides
    /// in order (top left to right, right side down, bottom right to left, left side up),
    /// each side's cells as one bit string, the corner where one side ends the first cell of
    /// the next.
    fn ring_runs(&self) -> (bool, usize) {
        let n = (2 * self.r) as usize;
        let s = &self.seen;
        let mask = (1u128 << n) - 1;
        let top = s[0] & mask;
        let right = (0..n).fold(0u128, |m, t| m | (s[t] >> n & 1) << t);
        let bottom = ((s[n] >> 1) & mask).reverse_bits() >> (128 - n);
        let left = (0..n).fold(0u128, |m, q| m | (s[n - q] & 1) << q);
        let sides = [top, right, bottom, left];
        let mut prev = left >> (n - 1) & 1;
        let mut runs = 0;
        for side in sides {
            runs += (side & !(side << 1 | prev)).count_ones() as usize;
            prev = side >> (n - 1) & 1;
        }
        (sides.iter().any(|x| *x != 0), runs)
    }

    /// The direction the band runs out of the window's cell: the principal axis of the
    /// reached cells (along the wall, whichever cell across it is the centre), pointing from
    /// their centroid towards the centre.
    fn heading(&self) -> Option<[f64; 2]> {
        let cells: Vec<(f64, f64)> = (-self.r..=self.r)
            .flat_map(|j| (-self.r..=self.r).map(move |i| (i, j)))
            .filter(|&(i, j)| self.reached(i, j))
            .map(|(i, j)| (i as f64, j as f64))
            .collect();
        let n = cells.len() as f64;
        let (mx, my) = cells
            .iter()
            .fold((0.0, 0.0), |(x, y), c| (x + c.0 / n, y + c.1 / n));
        let (mut xx, mut yy, mut xy) = (0.0, 0.0, 0.0);
        for (x, y) in &cells {
            xx += (x - mx) * (x - mx);
            yy += (y - my) * (y - my);
            xy += (x - mx) * (y - my);
        }
        let angle = 0.5 * (2.0 * xy).atan2(xx - yy);
        let axis = [angle.cos(), angle.sin()];
        let ahead = -mx * axis[0] - my * axis[1];
        (ahead.abs() > 0.5).then(|| {
            let sign = ahead.signum();
            [sign * axis[0], sign * axis[1]]
        })
    }

    /// Cells reached.
    fn count(&self) -> f64 {
        self.seen.iter().map(|m| m.count_ones()).sum::<u32>() as f64
    }

    /// Cells in the window.
    fn area(&self) -> f64 {
        (self.side * self.side) as f64
    }

    fn reached(&self, i: isize, j: isize) -> bool {
        self.seen[(j + self.r) as usize] >> (i + self.r) & 1 == 1
    }
}

/// The circle fitted to a slab's cells holding points (least squares on x² + y² + Dx + Ey + F),
/// in cells.
#[derive(Clone, Copy, Debug)]
struct Circle {
    centre: [f64; 2],
    /// The RMS over the sectors round the centre holding cells of their cells' mean distance
    /// from the circle, over its radius (`SECTORS`).
    spread: f64,
}

/// Sectors round a fitted circle whose cells' mean radii measure its spread: a wall's
/// thickness averages out within a sector, a square's corners do not. (The RMS over the cells
/// themselves counted a circle's wall two cells thick in plan as 0.055 of a 12-cell radius,
/// no rounder than an octagon's outline, and a bell's hole was bridged round a corner that
/// stands a cell outside it.)
const SECTORS: usize = 16;

impl Circle {
    /// The circle through the cells of `grid` that are 1; `None` for fewer than a dozen.
    fn fitted(grid: &[u8], nx: usize) -> Option<Circle> {
        let cells: Vec<[f64; 2]> = grid
            .iter()
            .enumerate()
            .filter(|(_, g)| **g == 1)
            .map(|(c, _)| [(c % nx) as f64, (c / nx) as f64])
            .collect();
        if cells.len() < 12 {
            return None;
        }
        let n = cells.len() as f64;
        // About the cells' mean, for a well-conditioned system.
        let mean = [0, 1].map(|d| cells.iter().map(|p| p[d]).sum::<f64>() / n);
        let mut a = nalgebra::Matrix3::<f64>::zeros();
        let mut b = nalgebra::Vector3::<f64>::zeros();
        for p in &cells {
            let (x, y) = (p[0] - mean[0], p[1] - mean[1]);
            let row = nalgebra::Vector3::new(x, y, 1.0);
            a += row * row.transpose();
            b -= row * (x * x + y * y);
        }
        let s = a.lu().solve(&b)?;
        let (cx, cy) = (-s[0] / 2.0, -s[1] / 2.0);
        let radius = (cx * cx + cy * cy - s[2]).sqrt();
        if radius.is_nan() || radius <= 0.0 {
            return None;
        }
        let centre = [mean[0] + cx, mean[1] + cy];
        let mut sum = [0.0f64; SECTORS];
        let mut held = [0usize; SECTORS];
        for p in &cells {
            let (dx, dy) = (p[0] - centre[0], p[1] - centre[1]);
            let turn = (dy.atan2(dx) / std::f64::consts::TAU).rem_euclid(1.0);
            let s = ((turn * SECTORS as f64) as usize).min(SECTORS - 1);
            sum[s] += dx.hypot(dy);
            held[s] += 1;
        }
        let offsets: Vec<f64> = (0..SECTORS)
            .filter(|&s| held[s] > 0)
            .map(|s| sum[s] / held[s] as f64 - radius)
            .collect();
        let ss: f64 = offsets.iter().map(|d| d * d).sum();
        let spread = (ss / offsets.len() as f64).sqrt() / radius;
        Some(Circle { centre, spread })
    }

    /// The cells from `a` to `b` round the centre on the side of the chord `ab` where `x` lies
    /// (the corner the ends' headings meet at), at a distance from the centre that goes from
    /// `a`'s to `b`'s (the circle itself, where both lie on it).
    fn arc(
        &self,
        a: (isize, isize),
        x: (isize, isize),
        b: (isize, isize),
        out: &mut Vec<(isize, isize)>,
    ) {
        use std::f64::consts::{PI, TAU};
        let polar = |p: (isize, isize)| {
            let (dx, dy) = (p.0 as f64 - self.centre[0], p.1 as f64 - self.centre[1]);
            (dy.atan2(dx), dx.hypot(dy))
        };
        let ((ta, ra), (tb, rb)) = (polar(a), polar(b));
        let short = (tb - ta + PI).rem_euclid(TAU) - PI;
        // The side of the chord a point lies on, and that of the short way's middle.
        let side = |p: [f64; 2]| {
            let (u, v) = ((b.0 - a.0) as f64, (b.1 - a.1) as f64);
            (u * (p[1] - a.1 as f64) - v * (p[0] - a.0 as f64)).signum()
        };
        let mid = ta + short / 2.0;
        let r = (ra + rb) / 2.0;
        let on_short = side([
            self.centre[0] + r * mid.cos(),
            self.centre[1] + r * mid.sin(),
        ]);
        let turn = if on_short == side([x.0 as f64, x.1 as f64]) {
            short
        } else {
            short - TAU * short.signum()
        };
        let steps = (turn.abs() * ra.max(rb)).ceil().max(1.0) as usize;
        let mut last = a;
        for s in 1..=steps {
            let t = s as f64 / steps as f64;
            let (th, r) = (ta + t * turn, ra + t * (rb - ra));
            let p = (
                (self.centre[0] + r * th.cos()).round() as isize,
                (self.centre[1] + r * th.sin()).round() as isize,
            );
            raster_line(last, p, out);
            last = p;
        }
        raster_line(last, b, out);
    }
}

/// The runs of set bits of `m` that hold a bit of `seeds` (a subset of `m`), whole: adding
/// the seeds to `m` carries from each run's lowest seed to its top; downwards, each seed is
/// spread 1, 2, 4 … cells over what `m` holds below it, doubling the reach each step until it
/// spans a run as long as the window (`side` ≤ 128 cells). (Reversing the bits to carry
/// downwards too cost a fifth of the window's flood.)
fn runs_through(m: u128, seeds: u128, side: u32) -> u128 {
    if seeds == 0 {
        return 0;
    }
    let up = (m.wrapping_add(seeds) ^ m) & m | seeds;
    let (mut down, mut through) = (seeds, m);
    let mut step = 1;
    while step < side {
        down |= through & (down >> step);
        through &= through >> step;
        step *= 2;
    }
    up | down
}

/// The cells of the 8-connected line from `a` to `b` (Bresenham), into `out`.
fn raster_line(a: (isize, isize), b: (isize, isize), out: &mut Vec<(isize, isize)>) {
    let (dx, dy) = ((b.0 - a.0).abs(), -(b.1 - a.1).abs());
    let (sx, sy) = ((b.0 - a.0).signum(), (b.1 - a.1).signum());
    let (mut x, mut y, mut err) = (a.0, a.1, dx + dy);
    loop {
        out.push((x, y));
        if (x, y) == b {
            break;
        }
        let e2 = 2 * err;
        if e2 >= dy {
            err += dy;
            x += sx;
        }
        if e2 <= dx {
            err += dx;
            y += sy;
        }
    }
}

/// `dst` = `src` (a 0/1 mask) dilated by a square of radius `r` (separable: rows, then
/// columns). Each pass slides a count of the ones within `r` along its axis, so a cell costs
/// the same whatever `r`, and both passes read the grid row by row (the columns' counts are a
/// row of counters, moved down one row at a time).
pub(super) fn dilate(src: &[u8], dst: &mut [u8], nx: usize, ny: usize, r: usize) {
    if r == 0 {
        dst.copy_from_slice(src);
        return;
    }
    let one = |v: u8| u32::from(v == 1);
    let mut rows = vec![0u8; src.len()];
    for (line, out) in src.chunks_exact(nx).zip(rows.chunks_exact_mut(nx)) {
        // n: the ones of line[i - r ..= i + r] (within the row).
        let mut n: u32 = line[..r.min(nx)].iter().map(|&v| one(v)).sum();
        for i in 0..nx {
            if i + r < nx {
                n += one(line[i + r]);
            }
            out[i] = u8::from(n > 0);
            if i >= r {
                n -= one(line[i - r]);
            }
        }
    }
    // count[i]: the ones of column i in rows j - r ..= j + r.
    let mut count = vec![0u32; nx];
    let row = |t: usize| &rows[t * nx..(t + 1) * nx];
    for t in 0..r.min(ny) {
        for (c, &v) in count.iter_mut().zip(row(t)) {
            *c += u32::from(v);
        }
    }
    for j in 0..ny {
        if j + r < ny {
            for (c, &v) in count.iter_mut().zip(row(j + r)) {
                *c += u32::from(v);
            }
        }
        for (d, &c) in dst[j * nx..(j + 1) * nx].iter_mut().zip(&count) {
            *d = u8::from(c > 0);
        }
        if j >= r {
            for (c, &v) in count.iter_mut().zip(row(j - r)) {
                *c -= u32::from(v);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::volume::lattice::Occupancy;

    /// A tube of points (radius 1, cell 0.05), open at both ends: the middle slab's section is
    /// the disc; the end slabs, with nothing above or below, are read as faces (the filled disc
    /// becomes band, weighted as its ring: about half).
    #[test]
    fn a_tube_is_filled_to_its_middle() {
        let l = Lattice::covering([-1.2, -1.2, 0.0], [1.2, 1.2, 2.99], 0.05, 1.0, 3);
        let mut o = Occupancy::new(l).unwrap();
        for t in 0..4000 {
            let a = t as f64 / 4000.0 * std::f64::consts::TAU;
            for z in 0..30 {
                o.add([a.cos(), a.sin(), z as f64 / 10.0 + 0.05]);
            }
        }
        let v = o.finish();
        let s = Sections::new(&v, 1, 0.0);
        let areas = s.areas(&v);
        let disc = std::f64::consts::PI;
        assert!((areas[1] - disc).abs() / disc < 0.01, "area {areas:?}");
        for end in [areas[0], areas[2]] {
            assert!((end / disc - 0.5).abs() < 0.1, "{areas:?}");
        }
    }

    /// A square outline with a one-cell diagonal break at a corner: bridged, and the band is
    /// not thickened.
    #[test]
    fn a_gap_at_a_corner_is_bridged_without_thickening() {
        let l = Lattice::covering([0.0, 0.0, 0.0], [2.0, 2.0, 2.5], 0.1, 1.0, 3);
        let mut o = Occupancy::new(l).unwrap();
        let mut n = 0;
        for t in 0..=200 {
            let u = t as f64 / 100.0;
            for p in [[u, 0.0], [u, 2.0], [0.0, u], [2.0, u]] {
                // Break the corner at (2, 2).
                if p[0] > 1.85 && p[1] > 1.85 {
                    continue;
                }
                for z in [0.5, 1.5, 2.5] {
                    o.add([p[0] + 0.05, p[1] + 0.05, z]);
                    n += 1;
                }
            }
        }
        o.add([1.95, 2.0, 1.5]);
        let v = o.finish();
        assert_eq!(v.points(), n + 1);
        let s = Sections::new(&v, 1, 0.0);
        let area = s.areas(&v)[1];
        // Interior 19 × 19 cells + half the band's ring of 80 cells (less the gap).
        assert!((area - 4.0).abs() < 0.12, "area {area}");
    }

    /// The cells with all four neighbours in a region, 64 at a time, are those found cell by
    /// cell, on planes whose rows start anywhere in a word.
    #[test]
    fn inside_outline_matches_cell_by_cell() {
        let mut rng = crate::rng::Rng::new(4, 7);
        for (nx, ny) in [
            (1, 1),
            (3, 5),
            (63, 4),
            (64, 3),
            (65, 7),
            (130, 9),
            (7, 100),
        ] {
            let l = Lattice {
                origin: [0.0; 3],
                cell: 1.0,
                slice: 1.0,
                nx,
                ny,
                nz: 1,
            };
            for density in [0.3, 0.8, 0.97, 1.0] {
                let on: Vec<bool> = (0..l.plane())
                    .map(|_| rng.range(0.0, 1.0) < density)
                    .collect();
                let region = mask_of(&l, &|i, j| on[j * nx + i]);
                let got = inside_outline(&l, &region);
                for c in 0..l.plane() {
                    let (i, j) = (c % nx, c / nx);
                    let want = bit(&region, c)
                        && i > 0
                        && j > 0
                        && i + 1 < nx
                        && j + 1 < ny
                        && [c - 1, c + 1, c - nx, c + nx]
                            .iter()
                            .all(|&d| bit(&region, d));
                    assert_eq!(bit(&got, c), want, "{nx}×{ny} density {density} cell {c}");
                }
                assert!((l.plane()..got.len() * 64).all(|c| !bit(&got, c)));
            }
        }
    }

    /// The hull of a filled rectangle of cells covers exactly its cells; of one cell, one.
    /// The window's bit-row flood against a depth-first one, on random bands of every density.
    #[test]
    fn window_reach_is_the_connected_band() {
        let mut rng = crate::rng::Rng::new(3, 4);
        for r in [1isize, 2, 5, 35] {
            let side = 2 * r + 1;
            let mut w = Window::new(r);
            for case in 0..60 {
                let density = [0.2, 0.45, 0.6, 0.9][case % 4];
                let band: Vec<bool> = (0..side * side)
                    .map(|_| rng.range(0.0, 1.0) < density)
                    .collect();
                let at = |i: isize, j: isize| band[((j + r) * side + i + r) as usize];
                let row = |j: isize| {
                    (-r..=r)
                        .enumerate()
                        .filter(|&(_, i)| j.abs() <= r && at(i, j))
                        .fold(0u128, |m, (c, _)| m | 1 << c)
                };
                let mut seen = vec![false; band.len()];
                let mut stack = vec![(0isize, 0isize)];
                while let Some((i, j)) = stack.pop() {
                    let slot = ((j + r) * side + i + r) as usize;
                    if i.abs() > r || j.abs() > r || seen[slot] || !at(i, j) {
                        continue;
                    }
                    seen[slot] = true;
                    for dj in -1..=1 {
                        for di in -1..=1 {
                            stack.push((i + di, j + dj));
                        }
                    }
                }
                w.reach(row);
                for j in -r..=r {
                    for i in -r..=r {
                        let want = seen[((j + r) * side + i + r) as usize];
                        assert_eq!(w.reached(i, j), want, "r {r} case {case} at ({i}, {j})");
                    }
                }
                assert_eq!(w.count(), seen.iter().filter(|s| **s).count() as f64);
            }
        }
    }

    /// The offsets of the square ring `rim` cells out from a cell, in order round it.
    fn square_ring(rim: isize) -> Vec<(isize, isize)> {
        let r = rim;
        let mut v: Vec<(isize, isize)> = (-r..r).map(|i| (i, -r)).collect();
        v.extend((-r..r).map(|j| (r, j)));
        v.extend((-r..r).map(|i| (-i, r)));
        v.extend((-r..r).map(|j| (-r, -j)));
        v
    }

    /// The ring's runs counted from the window's bit rows are those counted cell by cell round
    /// the ring, and the runs through seeds are the whole runs that hold one.
    #[test]
    fn ring_runs_and_runs_through_match_cell_by_cell() {
        let mut rng = crate::rng::Rng::new(5, 9);
        for r in [1isize, 2, 3, 7, 35] {
            let side = 2 * r + 1;
            let ring = square_ring(r);
            let mut w = Window::new(r);
            for case in 0..200 {
                let density = [0.05, 0.3, 0.7, 0.97][case % 4];
                for row in w.seen.iter_mut() {
                    *row = (0..side).fold(0u128, |m, c| {
                        m | u128::from(rng.range(0.0, 1.0) < density) << c
                    });
                }
                let on: Vec<bool> = ring.iter().map(|&(di, dj)| w.reached(di, dj)).collect();
                let runs = (0..on.len())
                    .filter(|&t| on[t] && !on[(t + on.len() - 1) % on.len()])
                    .count();
                assert_eq!(
                    w.ring_runs(),
                    (on.contains(&true), runs),
                    "r {r} case {case}"
                );
            }
        }
        for _ in 0..2000 {
            let m: u128 = (0..127).fold(0, |m, c| m | u128::from(rng.range(0.0, 1.0) < 0.7) << c);
            let seeds = m & (0..127).fold(0, |s, c| s | u128::from(rng.range(0.0, 1.0) < 0.1) << c);
            let mut want = seeds;
            loop {
                let grown = (want | want << 1 | want >> 1) & m;
                if grown == want {
                    break;
                }
                want = grown;
            }
            assert_eq!(runs_through(m, seeds, 127), want, "{m:b} {seeds:b}");
        }
    }

    /// Windows read from the packed rows are the grid's cells, off the grid 0, across words.
    #[test]
    fn bit_rows_read_the_grid() {
        let mut rng = crate::rng::Rng::new(2, 6);
        for (nx, ny) in [(1, 1), (63, 2), (64, 3), (65, 2), (200, 4)] {
            let grid: Vec<u8> = (0..nx * ny)
                .map(|_| u8::from(rng.range(0.0, 1.0) < 0.5))
                .collect();
            let rows = BitRows::new(&grid, nx, ny);
            for j in -1..=ny as isize {
                for i0 in [-80isize, -3, 0, 1, 60, 63, 64, 100, 190] {
                    for len in [1usize, 11, 71, 127] {
                        let got = rows.bits(j, i0, len);
                        for t in 0..len {
                            let (i, jj) = (i0 + t as isize, j);
                            let on = i >= 0
                                && jj >= 0
                                && (i as usize) < nx
                                && (jj as usize) < ny
                                && grid[jj as usize * nx + i as usize] == 1;
                            assert_eq!(
                                got >> t & 1 == 1,
                                on,
                                "{nx}×{ny} row {j} from {i0} bit {t}"
                            );
                        }
                        assert_eq!(got >> len, 0);
                    }
                }
            }
        }
    }

    /// The span fill marks what a cell-by-cell flood from the border marks.
    #[test]
    fn the_border_flood_is_the_connected_free_space() {
        let mut rng = crate::rng::Rng::new(8, 1);
        for (nx, ny) in [(1, 1), (1, 9), (8, 1), (17, 13), (40, 31)] {
            for density in [0.1, 0.4, 0.6] {
                let grid: Vec<u8> = (0..nx * ny)
                    .map(|_| u8::from(rng.range(0.0, 1.0) < density))
                    .collect();
                let mut want = grid.clone();
                let mut stack: Vec<usize> = (0..nx * ny)
                    .filter(|c| c % nx == 0 || c % nx == nx - 1 || c / nx == 0 || c / nx == ny - 1)
                    .collect();
                while let Some(c) = stack.pop() {
                    if want[c] != 0 {
                        continue;
                    }
                    want[c] = 2;
                    let (i, j) = (c % nx, c / nx);
                    if i > 0 {
                        stack.push(c - 1);
                    }
                    if i + 1 < nx {
                        stack.push(c + 1);
                    }
                    if j > 0 {
                        stack.push(c - nx);
                    }
                    if j + 1 < ny {
                        stack.push(c + nx);
                    }
                }
                let mut got = grid.clone();
                flood_from_border(&mut got, nx, ny, &mut Vec::new());
                assert_eq!(got, want, "{nx}×{ny} density {density}");
            }
        }
    }

    /// The sliding-count dilation against the square window's definition, on random masks of
    /// every small shape and radius (a radius wider than the grid too).
    #[test]
    fn dilation_matches_the_window_definition() {
        let mut rng = crate::rng::Rng::new(5, 2);
        for (nx, ny) in [(1, 1), (1, 7), (9, 1), (13, 11), (40, 3)] {
            for r in 0..5 {
                let src: Vec<u8> = (0..nx * ny)
                    .map(|_| u8::from(rng.range(0.0, 1.0) < 0.08))
                    .collect();
                let mut dst = vec![7u8; nx * ny];
                dilate(&src, &mut dst, nx, ny, r);
                for j in 0..ny {
                    for i in 0..nx {
                        let near = (j.saturating_sub(r)..=(j + r).min(ny - 1)).any(|jj| {
                            (i.saturating_sub(r)..=(i + r).min(nx - 1))
                                .any(|ii| src[jj * nx + ii] == 1)
                        });
                        assert_eq!(
                            dst[j * nx + i],
                            u8::from(near),
                            "{nx}×{ny} r {r} at ({i}, {j})"
                        );
                    }
                }
            }
        }
    }

    /// The bit mask of `l`'s plane holding the cells (column, row) where `on` holds.
    fn mask_of(l: &Lattice, on: &dyn Fn(usize, usize) -> bool) -> Vec<u64> {
        let mut m = vec![0u64; l.plane().div_ceil(64)];
        for c in (0..l.plane()).filter(|&c| on(c % l.nx, c / l.nx)) {
            m[c / 64] |= 1 << (c % 64);
        }
        m
    }

    #[test]
    fn a_wider_lender_keeps_only_what_stands_inside_the_walls() {
        // A lender 30 cells square (a wider tier's footprint inside); the borrower's walls, a
        // 24-cell square ring 3 cells inside it, with the corner at high i, j open over 8 cells
        // of each side.
        let l = Lattice::covering([0.0, 0.0, 0.0], [4.0, 4.0, 1.0], 0.1, 1.0, 0);
        let mask = |on: &dyn Fn(usize, usize) -> bool| mask_of(&l, on);
        let inside = |a: usize, b: usize| {
            move |i: usize, j: usize| (a..b).contains(&i) && (a..b).contains(&j)
        };
        let lender = inside(5, 35);
        let walls = |i: usize, j: usize| {
            inside(8, 32)(i, j) && !inside(9, 31)(i, j) && !(i >= 24 && j >= 24)
        };
        let mut region = mask(&lender);
        trim_beyond_walls(&l, &mask(&walls), &mut region);
        let kept = |i: usize, j: usize| {
            let c = j * l.nx + i;
            region[c / 64] >> (c % 64) & 1 == 1
        };
        // Beyond the walled sides the rim is gone; inside the walls and at the open corner,
        // nothing is.
        assert!((5..35).all(|t| !kept(t.min(20), 5) && !kept(6, t.min(20))));
        assert!((9..31).all(|i| (9..31).all(|j| kept(i, j))));
        assert!(kept(33, 33) && kept(31, 34));
        let count = region.iter().map(|w| w.count_ones()).sum::<u32>();
        assert!(
            (24 * 24..=24 * 24 + 2 * 3 * 11 + 9).contains(&(count as usize)),
            "{count}"
        );
    }

    #[test]
    fn a_hull_covers_a_rectangle_of_cells_exactly() {
        let l = Lattice::covering([0.0, 0.0, 0.0], [2.0, 2.0, 1.0], 0.1, 1.0, 0);
        let mask = |on: &dyn Fn(usize, usize) -> bool| mask_of(&l, on);
        let rect = mask(&|i, j| (3..10).contains(&i) && (5..9).contains(&j));
        assert!((hull_cells(&l, &rect) - 28.0).abs() < 1e-9);
        assert!((hull_cells(&l, &mask(&|i, j| i == 4 && j == 4)) - 1.0).abs() < 1e-9);
        // The outline of that rectangle has the same hull as the rectangle.
        let ring = mask(&|i, j| {
            (3..10).contains(&i) && (5..9).contains(&j) && (i == 3 || i == 9 || j == 5 || j == 8)
        });
        assert!((hull_cells(&l, &ring) - 28.0).abs() < 1e-9);
    }

    /// The outline of a 4 × 4 square (cell 0.1) with its points removed where `hole` holds,
    /// over three slabs, labelled with a bridge of 1.0.
    fn square_sections(hole: impl Fn(f64, f64) -> bool) -> (Voxels, Sections) {
        let l = Lattice::covering([0.0, 0.0, 0.0], [4.0, 4.0, 2.5], 0.1, 1.0, 3);
        let mut o = Occupancy::new(l).unwrap();
        for t in 0..=400 {
            let u = t as f64 / 100.0;
            for p in [[u, 0.0], [u, 4.0], [0.0, u], [4.0, u]] {
                if hole(p[0], p[1]) {
                    continue;
                }
                for z in [0.5, 1.5, 2.5] {
                    o.add([p[0] + 0.05, p[1] + 0.05, z]);
                }
            }
        }
        let v = o.finish();
        let s = Sections::new(&v, 1, 1.0);
        (v, s)
    }

    /// A band cell without points is as solid as the band cells around it (½ with none that
    /// holds points), except where it lies inside the solid (interior directly above and below,
    /// no exterior beside it): there it is solid.
    #[test]
    fn a_band_cell_inside_the_solid_is_solid() {
        let (v, s) = square_sections(|_, _| false);
        let l = v.lattice;
        // A 3 × 3 block amid the square, where no slab holds points: band in the middle slab;
        // its centre interior in the slab below, and in the slab above when `above`.
        let (i, j) = (l.nx / 2, l.ny / 2);
        let centre = j * l.nx + i;
        let weight = |above: bool| {
            let mut s = s.clone();
            s.update_slabs(|k, band, interior| {
                (k <= 2).then(|| {
                    for c in
                        (j - 1..=j + 1).flat_map(|jj| (i - 1..=i + 1).map(move |ii| jj * l.nx + ii))
                    {
                        let (w, b) = (c / 64, 1u64 << (c % 64));
                        let solid = k != 1 && c == centre && (k == 0 || above);
                        band[w] = if k == 1 { band[w] | b } else { band[w] & !b };
                        interior[w] = if solid {
                            interior[w] | b
                        } else {
                            interior[w] & !b
                        };
                    }
                    (0.0, Vec::new())
                })
            });
            let mut w = Vec::new();
            s.weights(&v, 1, &mut w);
            w[centre]
        };
        assert_eq!(weight(true), 1.0);
        assert_eq!(weight(false), 0.5);
    }

    /// The middle slab's area of `square_sections`.
    /// A closed 4 m square (walls in slabs 0 and 1 of 1 m) under a full face 0.95 m up slab
    /// 1, whose noise leaves a point every 0.7 m 2 cm into slab 2: slab 2 is a spill, empty
    /// and not open, and slab 1 reads the solid share under the face.
    #[test]
    fn a_face_s_noise_in_the_slab_above_is_empty() {
        let l = Lattice::covering([0.0, 0.0, 0.0], [4.0, 4.0, 2.5], 0.1, 1.0, 3);
        let mut o = Occupancy::new(l).unwrap();
        for t in 0..=400 {
            let u = 4.0 * t as f64 / 400.0;
            for p in [[u, 0.0], [u, 4.0], [0.0, u], [4.0, u]] {
                for z in [0.5, 1.5] {
                    o.add([p[0] + 0.05, p[1] + 0.05, z]);
                }
            }
        }
        for i in 0..40 {
            for j in 0..40 {
                o.add([0.1 * i as f64 + 0.05, 0.1 * j as f64 + 0.05, 1.95]);
            }
        }
        for i in 0..6 {
            for j in 0..6 {
                o.add([0.7 * i as f64 + 0.3, 0.7 * j as f64 + 0.3, 2.02]);
            }
        }
        let v = o.finish();
        let s = Sections::new(&v, 1, 1.0);
        let a = s.areas(&v);
        assert!(s.is_spill(2) && !s.is_spill(1) && !s.is_spill(0));
        assert_eq!(a[2], 0.0, "the noise above the face read {}", a[2]);
        assert!(!s.is_open(2));
        assert!((a[1] - 0.95 * 16.0).abs() < 0.3, "under the face: {}", a[1]);
    }

    /// A closed 4 m square (walls in slabs 0 and 1 of 1 m) under a roof 0.8 m up slab 1: a
    /// hole 1.2 m across in the roof (band without points, nothing above it) reads the roof's
    /// share all over, not ½ past the ring of cells beside the roof's points.
    #[test]
    fn a_hole_in_a_roof_takes_the_roof_s_share() {
        let area = |hole: bool| {
            let l = Lattice::covering([0.0, 0.0, 0.0], [4.0, 4.0, 2.5], 0.1, 1.0, 3);
            let mut o = Occupancy::new(l).unwrap();
            for t in 0..=400 {
                let u = 4.0 * t as f64 / 400.0;
                for p in [[u, 0.0], [u, 4.0], [0.0, u], [4.0, u]] {
                    for z in [0.5, 1.5] {
                        o.add([p[0] + 0.05, p[1] + 0.05, z]);
                    }
                }
            }
            let gap = 1.4..2.6;
            for i in 0..40 {
                for j in 0..40 {
                    let (x, y) = (0.1 * i as f64 + 0.05, 0.1 * j as f64 + 0.05);
                    if !(hole && gap.contains(&x) && gap.contains(&y)) {
                        o.add([x, y, 1.8]);
                    }
                }
            }
            let v = o.finish();
            Sections::new(&v, 1, 1.0).areas(&v)[1]
        };
        let (whole, holed) = (area(false), area(true));
        assert!((whole - 0.8 * 16.0).abs() < 0.5, "under the roof: {whole}");
        assert!(
            (holed - whole).abs() < 0.03,
            "holed roof {holed} against {whole}"
        );
    }

    /// A 4 m square ring (slabs 0–2 of 1 m) open at a 2 m hole in slab 2, under a tier 3 m
    /// wide whose roof lies 5 cm into slab 3: the slabs around fill only the narrower core
    /// in slab 2, and it still takes the footprint of the closed slab below it.
    #[test]
    fn a_ring_open_under_a_narrower_tier_takes_the_footprint_below() {
        let l = Lattice::covering([0.0, 0.0, 0.0], [4.0, 4.0, 4.5], 0.1, 1.0, 3);
        let mut o = Occupancy::new(l).unwrap();
        let ring =
            |o: &mut Occupancy, lo: f64, hi: f64, z: f64, hole: &dyn Fn(f64, f64) -> bool| {
                for t in 0..=400 {
                    let u = lo + (hi - lo) * t as f64 / 400.0;
                    for p in [[u, lo], [u, hi], [lo, u], [hi, u]] {
                        if !hole(p[0], p[1]) {
                            o.add([p[0] + 0.05, p[1] + 0.05, z]);
                        }
                    }
                }
            };
        for z in [0.5, 1.5] {
            ring(&mut o, 0.0, 4.0, z, &|_, _| false);
        }
        ring(&mut o, 0.0, 4.0, 2.5, &|x, y| {
            y < 0.1 && (1.0..3.0).contains(&x)
        });
        for i in 0..40 {
            for j in 0..40 {
                let (x, y) = (0.1 * i as f64, 0.1 * j as f64);
                if !((0.5..3.5).contains(&x) && (0.5..3.5).contains(&y)) {
                    o.add([x + 0.05, y + 0.05, 3.05]);
                }
            }
        }
        for z in [3.5, 4.5] {
            ring(&mut o, 0.5, 3.5, z, &|_, _| false);
        }
        let v = o.finish();
        let a = Sections::new(&v, 1, 1.0).areas(&v);
        assert!((a[2] - a[1]).abs() < 0.6, "{a:?}");
    }

    /// Slab areas (cells and slabs of 0.2 m from −0.4 m, the walls amid cells) of a square
    /// tier `side` wide whose roof lies at `top`, under a tier half as wide up to 2 m when
    /// `upper`: points 5 cm apart, the roof's at each height of `spread` about it.
    fn tiers(side: f64, top: f64, spread: &[f64], upper: bool) -> Vec<f64> {
        let l = Lattice::covering(
            [-0.1, -0.1, -0.4],
            [side + 0.1, side + 0.1, 2.0],
            0.2,
            0.2,
            3,
        );
        let mut o = Occupancy::new(l).unwrap();
        let steps = |lo: f64, hi: f64| {
            let n = ((hi - lo) / 0.05).round() as usize;
            (0..n).map(move |t| lo + 0.025 + 0.05 * t as f64)
        };
        let walls = |o: &mut Occupancy, lo: f64, hi: f64, z0: f64, z1: f64| {
            for u in steps(lo, hi) {
                for z in steps(z0, z1) {
                    for p in [[u, lo], [u, hi], [lo, u], [hi, u]] {
                        o.add([p[0], p[1], z]);
                    }
                }
            }
        };
        let (lo, hi) = (side / 4.0, 3.0 * side / 4.0);
        walls(&mut o, 0.0, side, -0.4, top);
        let core = |x: f64, y: f64| upper && (lo..hi).contains(&x) && (lo..hi).contains(&y);
        for x in steps(0.0, side) {
            for y in steps(0.0, side) {
                for d in spread.iter().filter(|_| !core(x, y)) {
                    o.add([x, y, top + d]);
                }
            }
        }
        if upper {
            walls(&mut o, lo, hi, top, 2.0);
            for x in steps(lo, hi) {
                for y in steps(lo, hi) {
                    o.add([x, y, 2.0]);
                }
            }
        }
        let v = o.finish();
        Sections::new(&v, 1, 1.0).areas(&v)
    }

    /// A roof 1 cm above a slab's bottom whose noise reaches 3 cm below it: the points above
    /// alone put it 1 cm too high, those below 3 cm too low; both together put it where it
    /// is. It is no spill of the slab below (most of its points lie above that slab).
    #[test]
    fn a_roof_on_a_slab_s_boundary_is_read_from_both_sides() {
        let a = tiers(4.0, 1.01, &[-0.03, -0.01, 0.01, 0.03], false);
        assert!((a[6] - a[5]).abs() < 0.05, "under the roof: {a:?}");
        assert!((a[7] - 0.05 * 16.0).abs() < 0.05, "the roof's slab: {a:?}");
    }

    /// A 10 m tier whose roof lies 1 cm above a slab's top with noise 3 cm down: nearly every
    /// cell of the slab below holds a point near its top, and nearly every cell of the slab
    /// above one near its bottom, yet neither is the noise of a face in the other. Most points
    /// below are the walls', and the cells above hold more points than those below them.
    #[test]
    fn a_wide_roof_near_a_slab_s_face_spills_into_neither_slab() {
        let a = tiers(10.0, 1.21, &[-0.03, -0.01, 0.01, 0.03], false);
        assert!((a[7] - a[5]).abs() < 0.1, "under the roof: {a:?}");
        assert!((a[8] - 0.05 * 100.0).abs() < 0.2, "the roof's slab: {a:?}");
    }

    /// A 4 m tier whose roof lies 0.3 of a slab up, under a 2 m tier: the slab holds 0.3 of
    /// the wide tier and the rest of the narrow one's, 16 × 0.3 + 4 × 0.7 m². One plane
    /// through each edge's cells cuts the outer edge's corner off (too solid) and the inner
    /// one's (too empty), and a plane tilted by the labels beside an edge reads the roof's
    /// cells nearer ½.
    #[test]
    fn a_roof_s_edges_are_the_walls_shares_under_the_roof() {
        let a = tiers(4.0, 1.06, &[0.0], true);
        assert!((a[7] - 7.6).abs() < 0.09, "the step's slab: {a:?}");
        let a = tiers(4.0, 1.06, &[0.0], false);
        assert!((a[7] - 4.8).abs() < 0.03, "the roof's slab: {a:?}");
    }

    /// The middle slab's area of `square_sections`.
    fn square_with(hole: impl Fn(f64, f64) -> bool) -> f64 {
        let (v, s) = square_sections(hole);
        s.areas(&v)[1]
    }

    /// An opening of 2 m in every slab, twice the bridge, leaves the outline open and says so;
    /// the whole square, one with an opening the bridge closes, and an empty slab are not
    /// open.
    #[test]
    fn an_opening_wider_than_the_bridge_is_open() {
        let (_, wide) = square_sections(|x, y| y == 0.0 && (1.0..3.0).contains(&x));
        assert!(wide.is_open(1));
        let (_, whole) = square_sections(|_, _| false);
        assert!(!whole.is_open(1));
        let (_, none) = square_sections(|_, _| true);
        assert!(!none.is_open(1));
        let (_, bridged) = square_sections(|x, y| y == 0.0 && (1.8..2.3).contains(&x));
        assert!(!bridged.is_open(1));
    }

    /// An opening of five cells (wider than the closing bridges, narrower than the rim on
    /// which ends are found) is closed: the far side of it does not hide the ends.
    #[test]
    fn an_opening_narrower_than_the_rim_is_bridged() {
        let area = square_with(|x, y| y == 0.0 && (1.8..2.3).contains(&x));
        assert!((area - 16.0).abs() < 0.3, "area {area}");
    }

    /// A hole over a corner (0.6 along both walls) is closed round the corner, not across it
    /// (a straight chord would cut off ≈ 0.18 m²).
    #[test]
    fn a_hole_over_a_corner_is_bridged_round_it() {
        let area = square_with(|x, y| x > 3.4 && y > 3.4);
        let whole = square_with(|_, _| false);
        assert!((area - whole).abs() < 0.08, "area {area} against {whole}");
    }

    /// The middle slab's area of a ring of radius 2 m (cell 0.1 m, bridge 3 m) with the points
    /// `hole` gives true for left out.
    fn circle_with(hole: impl Fn(f64) -> bool) -> f64 {
        let l = Lattice::covering([0.0, 0.0, 0.0], [5.0, 5.0, 2.5], 0.1, 1.0, 3);
        let mut o = Occupancy::new(l).unwrap();
        for t in 0..1200 {
            let a = t as f64 / 1200.0 * std::f64::consts::TAU;
            if hole(a) {
                continue;
            }
            for z in [0.5, 1.5, 2.5] {
                o.add([2.5 + 2.0 * a.cos(), 2.5 + 2.0 * a.sin(), z]);
            }
        }
        let v = o.finish();
        Sections::new(&v, 1, 3.0).areas(&v)[1]
    }

    /// A hole over 60° of a round ring is closed along the circle fitted to the ring: the
    /// corner where its ends' headings meet added 0.69 m², a chord would cut off 0.36 m².
    #[test]
    fn a_hole_in_a_round_ring_is_bridged_along_its_circle() {
        let whole = circle_with(|_| false);
        let area = circle_with(|a| (0.3..0.3 + std::f64::consts::FRAC_PI_3).contains(&a));
        assert!((area - whole).abs() < 0.1, "area {area} against {whole}");
    }

    /// The fitted circle's spread tells a circle from a square: a circle's sectors lie on it
    /// whether its wall is one cell thick or two, a square's 0.09 of its radius off on average.
    #[test]
    fn the_spread_tells_a_circle_from_a_square() {
        let (nx, ny) = (60, 60);
        let mut circle = vec![0u8; nx * ny];
        let mut thick = vec![0u8; nx * ny];
        let mut square = vec![0u8; nx * ny];
        for t in 0..2000 {
            let a = t as f64 / 2000.0 * std::f64::consts::TAU;
            let at = |r: f64| (30.7 + r * a.sin()) as usize * nx + (30.3 + r * a.cos()) as usize;
            circle[at(20.0)] = 1;
            thick[at(12.0)] = 1;
            thick[at(11.0)] = 1;
            let u = 10 + t % 40;
            for (i, j) in [(u, 10), (u, 50), (10, u), (50, u)] {
                square[j * nx + i] = 1;
            }
        }
        let spread = |g: &[u8]| Circle::fitted(g, nx).unwrap().spread;
        let (c, t, s) = (spread(&circle), spread(&thick), spread(&square));
        assert!(c < 0.01, "circle {c}");
        assert!(t < 0.01, "circle with a wall two cells thick {t}");
        assert!((0.08..0.1).contains(&s), "square {s}");
        assert!(Circle::fitted(&vec![0u8; nx * ny], nx).is_none());
    }
}
