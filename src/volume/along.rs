//! Sections closed along the placed reference. A hole in the scan leaves a slab's ring open (or
//! closed only round part of its inside, by a chord between the wrong ends); removed masonry
//! leaves a scanned fracture face inside the reference's outline. So where a slab falls short
//! of its reference, the reference's outline is drawn into it as a wall where the scan shows
//! none, and each region that wall newly encloses is taken as interior when its own surface
//! lies on the reference's outline (a ring with a gap), and left out when its surface lies
//! deep inside it (the fracture faces of a notch, a wedge, a corner).
//!
//! What it assumes: unseen surface is where the reference puts it; a break shows its fracture.
//! A break whose fracture surface was not scanned is read as intact here, which is why the
//! volume it adds is reported (`Damage::along_pp`) and bounds the interval.

use super::lattice::{Lattice, Voxels};
use super::section::{bit, dilate, inside_outline, Saved, Sections, SlabChange};

/// Slabs whose section holds at least this share of their reference's cells are left alone. A
/// ring closed by chords across holes at its corners holds 97–99 % (a chord cuts each corner's
/// triangle off), which over a whole base is half a point of damage; the sliver test, not
/// this share, keeps a closed ring a little inside its reference from being filled out to it.
const SHORT_SHARE: f64 = 0.99;

/// Least share of the reference's outline within reach of scanned cells for a slab to be closed
/// along it: holes leave most of a ring, a break leaves none of it (the occluded side of a base
/// takes a quarter, 30 patches on a small monument up to a third).
const FOLLOWED: f64 = 0.5;

/// A region is filled when under this share of the scanned cells around it lie deep inside the
/// reference's outline (a ring with gaps: almost none; a notch's fracture faces: almost all; a
/// ring open on one side of a wedge: the wedge's two faces against the rest of the ring, a
/// third).
const DEEP_SHARE: f64 = 0.5;

/// Scanned groups of at most this many cells are specks, not surface (`without_specks`).
const SPECK: usize = 4;

/// Closes the slabs of `s` along the reference: `reference(k)` gives slab `k`'s widest and
/// narrowest reference sections, each as a bit mask of the lattice's plane (the cells whose
/// centres it holds), `None` where the slab is not to be closed. (A slab across a tier's step
/// holds the lower tier's roof between the two: scanned, but no fracture.) Scanned cells within
/// `near` cells of the reference's outline lie on it; regions no thicker than that are slivers
/// between wall and outline and stay as they are. Returns the solid cells added per slab, a
/// cell of band (a solid share of about ½) as half of one, and the closed slabs' labels as
/// they were. `cover(k, c)` is the reference's solid share of cell `c` of slab `k`, lent to the
/// band without points a slab is closed with (see [`lend`]).
pub fn close_along<'r>(
    s: &mut Sections,
    v: &Voxels,
    near: usize,
    reference: &(dyn Fn(usize) -> Option<&'r [Vec<u64>; 2]> + Sync),
    cover: &(dyn Fn(usize, usize) -> f32 + Sync),
) -> (Vec<f64>, Saved) {
    let l = v.lattice;
    let spill: Vec<bool> = (0..l.nz).map(|k| s.is_spill(k)).collect();
    s.update_slabs(|k, band, interior| {
        if v.slab(k).is_empty() || spill[k] {
            return None;
        }
        let sections = reference(k)?;
        close_slab(&l, v, k, (band, interior), sections, near, &|c| cover(k, c))
    })
}

/// One slab of [`close_along`]: the solid cells it added and the shares it lent, `None` if it
/// changed nothing.
fn close_slab(
    l: &Lattice,
    v: &Voxels,
    k: usize,
    (band, interior): (&mut [u64], &mut [u64]),
    [inside, narrowest]: &[Vec<u64>; 2],
    near: usize,
    cover: &dyn Fn(usize) -> f32,
) -> Option<SlabChange> {
    let (nx, ny, plane) = (l.nx, l.ny, l.plane());
    let mut points = vec![0u8; plane];
    for vox in v.slab(k) {
        points[(vox.key % plane as u64) as usize] = 1;
    }
    let outline = outline_of(l, inside);
    if !worth_closing(l, &points, interior, inside, &outline, near) {
        return None;
    }
    // The slab's own interior stays out of the regions: a notch's fracture faces close it, so
    // the notch is a region of its own even where the faces were scanned with gaps.
    let mut fresh = enclosed(l, &points, &outline);
    for (c, f) in fresh.iter_mut().enumerate() {
        *f &= u8::from(!bit(interior, c) && bit(inside, c));
    }
    // Cells of `fresh` more than `near` cells from anything but itself, the slab's own interior
    // and specks: a region holding one is more than a sliver (a gap between a ring and the
    // interior it only partly encloses is as thick as the two together).
    let surface = without_specks(&points, nx, ny);
    let rest: Vec<u8> = fresh
        .iter()
        .enumerate()
        .map(|(c, f)| u8::from(*f == 0 && !bit(interior, c) && points[c] <= surface[c]))
        .collect();
    let mut thick = vec![0u8; plane];
    dilate(&rest, &mut thick, nx, ny, near);
    let both: Vec<u8> = outline
        .iter()
        .zip(outline_of(l, narrowest))
        .map(|(a, b)| a | b)
        .collect();
    let mut on_outline = vec![0u8; plane];
    dilate(&both, &mut on_outline, nx, ny, near);
    let unseen_side = beside_unseen(band, interior, &points, nx, ny);
    let mut added = None;
    for region in regions(&fresh, nx, ny, false) {
        let wide = region.iter().any(|&c| thick[c] == 0);
        let filled = if !wide {
            // A sliver beside a chord is the corner the chord cut off a ring at a hole, one
            // beside a lent edge the strip between a footprint taken from another slab and
            // the unseen wall; one beside scanned wall is a ring standing a little inside its
            // reference.
            let cut: Vec<usize> = region
                .iter()
                .copied()
                .filter(|&c| unseen_side[c] == 1 && !bit(band, c))
                .collect();
            fill(&cut, (band, interior), narrowest)
        } else if deep_share(l, &region, &surface, narrowest, &on_outline) < DEEP_SHARE {
            fill(&region, (band, interior), narrowest)
        } else {
            continue;
        };
        if filled > 0.0 {
            *added.get_or_insert(0.0) += filled;
        }
    }
    if trim_lent(l, (&*band, interior), inside) {
        added.get_or_insert(0.0);
    }
    let specks = (0..plane).filter(|&c| points[c] > surface[c]);
    let added = added.map(|a| a + absorb(specks, (band, interior), nx, ny));
    let (lent, more) = lend(l, (band, interior), &points, &on_outline, cover);
    if added.is_none() && lent.is_empty() {
        return None;
    }
    Some((added.unwrap_or(0.0) + more, lent))
}

/// The shares the reference lends a closed slab (see [`close_along`]): to each band cell
/// without points on its outline (`on_outline`: a chord across a hole, a filled edge) its own
/// share, and to each free cell beside one that it reaches into, made band, too. The shares of
/// the scanned cells beside a hole are right along a straight wall, not round a bend: on a
/// round tier of 4 cells' radius a chord across a hole of 2.4 m cut the arc off, and its cells
/// took the shares of the wall beside it (stupa 150 000 s2 with holes, two slabs 1.1 and
/// 1.2 m³ low, 8 %). Returns them with the solid cells the new band adds.
fn lend(
    l: &Lattice,
    (band, interior): (&mut [u64], &[u64]),
    points: &[u8],
    on_outline: &[u8],
    cover: &dyn Fn(usize) -> f32,
) -> (Vec<(usize, f32)>, f64) {
    let unseen: Vec<usize> = (0..l.plane())
        .filter(|&c| bit(band, c) && points[c] == 0 && on_outline[c] == 1)
        .collect();
    let mut lent: Vec<(usize, f32)> = unseen.iter().map(|&c| (c, cover(c))).collect();
    let mut added = 0.0;
    for &c in &unseen {
        for d in neighbours8(c, l.nx, l.ny).into_iter().flatten() {
            if bit(band, d) || bit(interior, d) || points[d] == 1 {
                continue;
            }
            let w = cover(d);
            if w > 0.0 {
                band[d / 64] |= 1 << (d % 64);
                lent.push((d, w));
                added += f64::from(w);
            }
        }
    }
    (lent, added)
}

/// Cells next to (or on) what the scan did not see: a chord (band without points, drawn
/// across an opening of the scan) or a lent edge (see [`lent_edge`]).
fn beside_unseen(band: &[u64], interior: &[u64], points: &[u8], nx: usize, ny: usize) -> Vec<u8> {
    let unseen: Vec<u8> = (0..points.len())
        .map(|c| {
            let chord = points[c] == 0 && bit(band, c);
            u8::from(chord || lent_edge((band, interior), nx, ny, c))
        })
        .collect();
    let mut out = vec![0u8; unseen.len()];
    dilate(&unseen, &mut out, nx, ny, 1);
    out
}

/// Whether cell `c` is interior beside the exterior with no band between: an edge of a
/// footprint another slab lent where this one's ring was open (`fill_open_runs`). A ring's own
/// flood never leaves one, as its interior is what the band encloses.
fn lent_edge((band, interior): (&[u64], &[u64]), nx: usize, ny: usize, c: usize) -> bool {
    bit(interior, c)
        && neighbours4(c, nx, ny)
            .into_iter()
            .flatten()
            .any(|d| !bit(band, d) && !bit(interior, d))
}

/// Takes off the interior outside the reference (`inside`) that a lent edge reaches through
/// interior outside it: no wall was seen there, and unseen surface is where the reference puts
/// it (the lender's footprint stood a cell past it where the scan of a square base was open
/// along a whole side). Returns whether it took any.
fn trim_lent(l: &Lattice, (band, interior): (&[u64], &mut [u64]), inside: &[u64]) -> bool {
    let (nx, ny) = (l.nx, l.ny);
    let mut stack: Vec<usize> = (0..l.plane())
        .filter(|&c| !bit(inside, c) && lent_edge((band, interior), nx, ny, c))
        .collect();
    let took = !stack.is_empty();
    while let Some(c) = stack.pop() {
        if !bit(interior, c) {
            continue;
        }
        interior[c / 64] &= !(1 << (c % 64));
        let beyond = neighbours4(c, nx, ny).into_iter().flatten();
        stack.extend(beyond.filter(|&d| bit(interior, d) && !bit(inside, d)));
    }
    took
}

/// Takes into the interior the cells of `specks` whose four neighbours are all interior: a
/// filled region's specks are inside it, not surface. Returns the solid cells added (band
/// counted as half a cell).
fn absorb(
    specks: impl Iterator<Item = usize>,
    (band, interior): (&mut [u64], &mut [u64]),
    nx: usize,
    ny: usize,
) -> f64 {
    let inner: Vec<usize> = specks
        .filter(|&c| {
            neighbours4(c, nx, ny)
                .iter()
                .all(|d| d.is_some_and(|d| bit(interior, d)))
        })
        .collect();
    let mut added = 0.0;
    for &c in &inner {
        added += if bit(band, c) { 0.5 } else { 1.0 };
        interior[c / 64] |= 1 << (c % 64);
        band[c / 64] &= !(1 << (c % 64));
    }
    added
}

/// Whether a slab falls short of its reference (`inside`) and its scan reaches enough of the
/// reference's `outline` to be closed along it.
fn worth_closing(
    l: &Lattice,
    points: &[u8],
    interior: &[u64],
    inside: &[u64],
    outline: &[u8],
    near: usize,
) -> bool {
    // What the slab holds for certain inside its reference: its scanned cells and its
    // interior. Band without points (chords, and interior demoted for the open slabs above or
    // below it) is what is in doubt; noise outside the reference does not count.
    let plane = l.plane();
    let seen = (0..plane)
        .filter(|&c| points[c] == 1 && bit(inside, c))
        .count();
    let held: usize = interior
        .iter()
        .zip(inside)
        .map(|(a, b)| (a & b).count_ones() as usize)
        .sum();
    let reference: usize = inside.iter().map(|w| w.count_ones() as usize).sum();
    if reference == 0 || seen == 0 || (seen + held) as f64 >= SHORT_SHARE * reference as f64 {
        return false;
    }
    // Evidence that the ring is there: a slab above a break holds a few stray points, and
    // nothing of the outline.
    let mut near_points = vec![0u8; plane];
    dilate(points, &mut near_points, l.nx, l.ny, near);
    let on = (0..plane)
        .filter(|&c| outline[c] == 1 && near_points[c] == 1)
        .count();
    let length = outline.iter().filter(|o| **o == 1).count();
    on as f64 >= FOLLOWED * length as f64
}

/// The connected regions of the cells of `cells` (0/1 on an `nx` × `ny` plane): 4-connected,
/// or 8-connected when `eight`.
fn regions(cells: &[u8], nx: usize, ny: usize, eight: bool) -> Vec<Vec<usize>> {
    let mut visited = vec![false; cells.len()];
    let mut stack = Vec::new();
    let mut out = Vec::new();
    for start in 0..cells.len() {
        if cells[start] == 0 || visited[start] {
            continue;
        }
        let mut region = Vec::new();
        stack.push(start);
        visited[start] = true;
        while let Some(c) = stack.pop() {
            region.push(c);
            let (n4, n8);
            let around: &[Option<usize>] = if eight {
                n8 = neighbours8(c, nx, ny);
                &n8
            } else {
                n4 = neighbours4(c, nx, ny);
                &n4
            };
            for &d in around.iter().flatten() {
                if cells[d] == 1 && !visited[d] {
                    visited[d] = true;
                    stack.push(d);
                }
            }
        }
        out.push(region);
    }
    out
}

/// Fills `region`: inside the `narrowest` section the slab is solid (interior); between it and
/// the widest lies a tier's roof, solid for part of the slab's height (band without points,
/// which takes the share of the scanned roof around it). Returns the solid cells added, band
/// counted as half a cell.
fn fill(region: &[usize], (band, interior): (&mut [u64], &mut [u64]), narrowest: &[u64]) -> f64 {
    let mut added = 0.0;
    for &c in region {
        let (w, b) = (c / 64, 1u64 << (c % 64));
        let was = if band[w] & b != 0 { 0.5 } else { 0.0 };
        if bit(narrowest, c) {
            interior[w] |= b;
            band[w] &= !b;
            added += 1.0 - was;
        } else {
            band[w] |= b;
            added += 0.5 - was;
        }
    }
    added
}

/// Cells without points that the exterior does not reach when the scanned cells and the
/// reference's `outline` are walls (the flood goes round both grown by a cell, and is grown
/// back by one, as the sections' own flood does).
fn enclosed(l: &Lattice, points: &[u8], outline: &[u8]) -> Vec<u8> {
    let (nx, ny, plane) = (l.nx, l.ny, l.plane());
    let wall: Vec<u8> = points.iter().zip(outline).map(|(p, o)| p | o).collect();
    let mut grown = vec![0u8; plane];
    dilate(&wall, &mut grown, nx, ny, 1);
    let mut stack: Vec<usize> = (0..nx).flat_map(|i| [i, (ny - 1) * nx + i]).collect();
    stack.extend((0..ny).flat_map(|j| [j * nx, j * nx + nx - 1]));
    while let Some(c) = stack.pop() {
        if grown[c] != 0 {
            continue;
        }
        grown[c] = 2;
        stack.extend(neighbours4(c, nx, ny).into_iter().flatten());
    }
    let reached: Vec<u8> = grown.iter().map(|g| u8::from(*g == 2)).collect();
    let mut outside = vec![0u8; plane];
    dilate(&reached, &mut outside, nx, ny, 1);
    (0..plane)
        .map(|c| u8::from(points[c] == 0 && outside[c] == 0))
        .collect()
}

/// Share of the scanned cells around `region` (8-neighbours holding points) that lie inside
/// the slab's narrowest reference section and away from its outlines (`on_outline` 0).
fn deep_share(
    l: &Lattice,
    region: &[usize],
    points: &[u8],
    inside: &[u64],
    on_outline: &[u8],
) -> f64 {
    let mut around: Vec<usize> = region
        .iter()
        .flat_map(|&c| neighbours8(c, l.nx, l.ny))
        .flatten()
        .filter(|&d| points[d] == 1)
        .collect();
    around.sort_unstable();
    around.dedup();
    let deep = around
        .iter()
        .filter(|&&d| bit(inside, d) && on_outline[d] == 0)
        .count();
    deep as f64 / around.len().max(1) as f64
}

/// `points` (0/1 on an `nx` × `ny` plane) without its specks: 8-connected groups of at most
/// [`SPECK`] cells. A surface crossing the slab fills a chain of cells (the lattice's cell is a
/// few point spacings); what a horizontal surface just above or below the slab leaves in it
/// through its noise, and stray points, are specks.
fn without_specks(points: &[u8], nx: usize, ny: usize) -> Vec<u8> {
    let mut out = points.to_vec();
    for group in regions(points, nx, ny, true) {
        if group.len() <= SPECK {
            for c in group {
                out[c] = 0;
            }
        }
    }
    out
}

/// The 8-neighbours of cell `c` on an `nx` × `ny` plane.
fn neighbours8(c: usize, nx: usize, ny: usize) -> [Option<usize>; 8] {
    let (i, j) = ((c % nx) as isize, (c / nx) as isize);
    let at = |di: isize, dj: isize| {
        let (a, b) = (i + di, j + dj);
        (a >= 0 && b >= 0 && a < nx as isize && b < ny as isize)
            .then(|| (b * nx as isize + a) as usize)
    };
    [
        at(-1, -1),
        at(0, -1),
        at(1, -1),
        at(-1, 0),
        at(1, 0),
        at(-1, 1),
        at(0, 1),
        at(1, 1),
    ]
}

/// The cells of `inside` (a bit mask of `l`'s plane) with a 4-neighbour outside it, as 0/1.
fn outline_of(l: &Lattice, inside: &[u64]) -> Vec<u8> {
    // A cell of `inside` has a 4-neighbour outside it (or lies on the border) unless it is
    // inside its outline.
    let inner = inside_outline(l, inside);
    (0..l.plane())
        .map(|c| u8::from(bit(inside, c) && !bit(&inner, c)))
        .collect()
}

/// The 4-neighbours of cell `c` on an `nx` × `ny` plane.
fn neighbours4(c: usize, nx: usize, ny: usize) -> [Option<usize>; 4] {
    let (i, j) = (c % nx, c / nx);
    [
        (i > 0).then(|| c - 1),
        (i + 1 < nx).then(|| c + 1),
        (j > 0).then(|| c - nx),
        (j + 1 < ny).then(|| c + nx),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::volume::lattice::Occupancy;

    /// Three slabs (1 m) of a 4 × 4 m square's walls on cells of 0.1, with the points removed
    /// where `hole` holds and the walls of `extra` added (fracture faces), labelled with a
    /// bridge of 1 m, then closed along the square itself; the middle slab's area before and
    /// after, and whether it stayed open.
    fn closed_square(
        hole: impl Fn(f64, f64) -> bool,
        extra: &[([f64; 2], [f64; 2])],
    ) -> (f64, f64, bool) {
        closed_square_holding(hole, extra, 0.0, &[])
    }

    /// `closed_square`, the middle slab first given as interior the cells of the square
    /// `inset` inside the walls that it has not already (the inside of another slab taken by
    /// an open one), and holding a point at each of `specks`.
    fn closed_square_holding(
        hole: impl Fn(f64, f64) -> bool,
        extra: &[([f64; 2], [f64; 2])],
        inset: f64,
        specks: &[[f64; 2]],
    ) -> (f64, f64, bool) {
        assert!(inset < 2.0, "an inset of {inset} leaves no square");
        let r = inset..4.0 - inset;
        let take_inset = |[x, y]: [f64; 2], band: bool, interior: bool| {
            let inner = inset > 0.0 && r.contains(&x) && r.contains(&y) && !band;
            (band, interior || inner)
        };
        closed_square_edited(hole, extra, specks, take_inset)
    }

    /// `closed_square` with points at `specks`, the middle slab's cells first changed by
    /// `edit` (a cell's centre, whether it is band and interior, to what it becomes).
    fn closed_square_edited(
        hole: impl Fn(f64, f64) -> bool,
        extra: &[([f64; 2], [f64; 2])],
        specks: &[[f64; 2]],
        edit: impl Fn([f64; 2], bool, bool) -> (bool, bool) + Sync,
    ) -> (f64, f64, bool) {
        let l = Lattice::covering([0.0, 0.0, 0.0], [4.0, 4.0, 2.5], 0.1, 1.0, 3);
        let mut o = Occupancy::new(l).unwrap();
        let mut wall = |a: [f64; 2], b: [f64; 2]| {
            for t in 0..=400 {
                let f = t as f64 / 400.0;
                let p = [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])];
                if !hole(p[0], p[1]) {
                    for z in [0.5, 1.5, 2.5] {
                        o.add([p[0] + 0.05, p[1] + 0.05, z]);
                    }
                }
            }
        };
        for (a, b) in [([0.0, 0.0], [4.0, 0.0]), ([4.0, 0.0], [4.0, 4.0])] {
            wall(a, b);
        }
        for (a, b) in [([4.0, 4.0], [0.0, 4.0]), ([0.0, 4.0], [0.0, 0.0])] {
            wall(a, b);
        }
        for &(a, b) in extra {
            wall(a, b);
        }
        for &[x, y] in specks {
            o.add([x + 0.05, y + 0.05, 1.5]);
        }
        let v = o.finish();
        let mut s = Sections::new(&v, 1, 1.0);
        s.update_slabs(|k, band, interior| {
            (k == 1).then(|| {
                for c in 0..l.plane() {
                    let (b, i) = edit(l.centre(c), bit(band, c), bit(interior, c));
                    let (w, m) = (c / 64, 1u64 << (c % 64));
                    band[w] = if b { band[w] | m } else { band[w] & !m };
                    interior[w] = if i { interior[w] | m } else { interior[w] & !m };
                }
                (0.0, Vec::new())
            })
        });
        let before = s.areas(&v)[1];
        let mut square = vec![0u64; l.plane().div_ceil(64)];
        for c in 0..l.plane() {
            let [x, y] = l.centre(c);
            if (0.0..=4.1).contains(&x) && (0.0..=4.1).contains(&y) {
                square[c / 64] |= 1 << (c % 64);
            }
        }
        let both = [square.clone(), square];
        let reference = |_k: usize| Some(&both);
        // The square's share of a cell: its walls run through the middle of the outer cells.
        let cover = |_k: usize, c: usize| {
            let overlap = |x: f64| ((x + 0.05).min(4.05) - (x - 0.05).max(0.05)).max(0.0) / 0.1;
            let [x, y] = l.centre(c);
            (overlap(x) * overlap(y)) as f32
        };
        close_along(&mut s, &v, 2, &reference, &cover);
        (before, s.areas(&v)[1], s.is_open(1))
    }

    /// The area of the walls' square with a 1.5 m corner cut off (16 − 2.25 m²), with the
    /// points of the corner removed.
    fn notched(x: f64, y: f64) -> bool {
        x > 2.5 && y > 2.5
    }

    /// A 2 m opening in the bottom wall, twice the bridge.
    fn opening(x: f64, y: f64) -> bool {
        y == 0.0 && (1.0..3.0).contains(&x)
    }

    /// The two fracture faces of `notched`.
    const FACES: [([f64; 2], [f64; 2]); 2] = [([2.5, 4.0], [2.5, 2.5]), ([2.5, 2.5], [4.0, 2.5])];

    /// An opening twice the bridge leaves the ring open; closed along the reference it reads
    /// as the whole square.
    #[test]
    fn an_opening_wider_than_the_bridge_is_closed_along_the_reference() {
        let (before, after, open) = closed_square(opening, &[]);
        assert!(before < 4.0, "open ring read {before}");
        assert!(
            (after - 16.0).abs() < 0.4,
            "closed along the reference: {after}"
        );
        assert!(!open);
    }

    /// A corner cut off, its fracture faces scanned, stays cut off: the faces lie deep inside
    /// the reference's outline.
    #[test]
    fn a_scanned_fracture_keeps_its_notch() {
        let (before, after, _) = closed_square(notched, &FACES);
        assert!((before - 13.75).abs() < 0.4, "notched square read {before}");
        assert!((after - before).abs() < 0.02, "{before} became {after}");
    }

    /// The notch and an opening wider than the bridge on another wall: the opening is closed,
    /// the notch kept.
    #[test]
    fn an_opening_beside_a_notch_is_closed_and_the_notch_kept() {
        let hole = |x: f64, y: f64| notched(x, y) || opening(x, y);
        let (before, after, _) = closed_square(hole, &FACES);
        assert!(before < 4.0, "open ring read {before}");
        assert!((after - 13.75).abs() < 0.5, "closed: {after}");
    }

    /// A slab holding a stray stretch of wall (a break's rubble, the edge of a hole) has no ring
    /// to close: it is left as it is.
    #[test]
    fn a_stray_stretch_of_wall_is_not_closed() {
        let (before, after, _) = closed_square(|x, y| !(y == 0.0 && x < 1.0), &[]);
        assert!(before < 0.5, "a stretch read {before}");
        assert!((after - before).abs() < 1e-9, "{before} became {after}");
    }

    /// An open ring round the interior of a square 0.35 m inside it (three cells, more than
    /// the `near` of two): the gap between them is no sliver, and it is filled.
    #[test]
    fn a_gap_between_a_ring_and_its_interior_is_filled() {
        let (before, after, open) = closed_square_holding(opening, &[], 0.35, &[]);
        assert!(
            (before - 3.3 * 3.3).abs() < 1.5,
            "ring and interior read {before}"
        );
        assert!(
            (after - 16.0).abs() < 0.4,
            "closed along the reference: {after}"
        );
        assert!(!open);
    }

    /// An open ring round a footprint lent inside its walls (36 × 36 cells, gaps of one and
    /// two cells to the walls): the cells within one cell of its edge, where no wall was seen,
    /// are filled (38² − 36² cells). A chord across the opening four cells thick, three of
    /// them outside the square, adds only the row on the wall's line, at the reference's
    /// share of it (20 cells of ½); taking the shares of the wall beside them, its cells
    /// read 0.49 m² more.
    #[test]
    fn slivers_beside_a_lent_edge_are_filled_and_a_chord_takes_the_reference_s_share() {
        let r = 0.15..3.85;
        let lent = |[x, y]: [f64; 2], band: bool, interior: bool| {
            (
                band,
                interior || (r.contains(&x) && r.contains(&y) && !band),
            )
        };
        let (before, after, _) = closed_square_edited(opening, &[], &[], lent);
        let ring = after - before;
        assert!((ring - 1.48).abs() < 0.03, "{before} became {after}");
        let chord = |[x, y]: [f64; 2], band: bool, interior: bool| {
            if y < 0.1 && (1.0..3.0).contains(&x) {
                (true, false)
            } else {
                lent([x, y], band, interior)
            }
        };
        let (_, with_chord, _) = closed_square_edited(opening, &[], &[], chord);
        assert!(
            (with_chord - after - 0.1).abs() < 0.01,
            "{after} became {with_chord} with the chord"
        );
    }

    /// A ring closed by its own chord across a hole over a corner, the chord a cell or two
    /// inside the corner: the corner it cut off is closed to the square (16 m²), the chord's
    /// cells and those beyond it at the square's shares of them. Filled as band of ½ with the
    /// shares of the wall beside it, the corner read 16.09 m².
    #[test]
    fn a_corner_a_chord_cut_off_is_closed_to_the_reference() {
        let corner = |x: f64, y: f64| (x - 4.0).hypot(y - 4.0) < 0.8;
        let chord = |[x, y]: [f64; 2], band: bool, interior: bool| match x + y {
            d if d > 7.9 => (false, false),
            d if d > 7.75 => (true, false),
            _ => (band, interior),
        };
        let (before, after, _) = closed_square_edited(corner, &[], &[], chord);
        assert!((after - 16.0).abs() < 0.04, "{before} became {after}");
    }

    /// A footprint lent a cell past its reference where the ring is open (nothing scanned
    /// there; a cell inside the scanned wall on the right, so that the slab falls short): what
    /// stands beyond the reference is taken off.
    #[test]
    fn a_lent_footprint_past_the_reference_is_taken_off() {
        let lent = |[x, y]: [f64; 2], band: bool, interior: bool| {
            let past = y > -0.1 && y < 0.1 && (1.1..2.9).contains(&x);
            let inside = (0.1..3.9).contains(&x) && (0.1..4.0).contains(&y);
            (band, interior || past || (inside && !band))
        };
        let kept = |c: [f64; 2], band: bool, interior: bool| {
            let (b, i) = lent(c, band, interior);
            (b, i && c[1] > 0.0)
        };
        let (before, after, _) = closed_square_edited(opening, &[], &[], lent);
        let (before_kept, without, _) = closed_square_edited(opening, &[], &[], kept);
        let past = before - before_kept;
        assert!((past - 0.18).abs() < 0.01, "past the reference: {past}");
        assert!(
            (after - without).abs() < 0.01,
            "the part past the reference stayed: {after} against {without}"
        );
    }

    /// An open ring whose inside holds isolated points every 0.2 m (a roof's noise just above
    /// the slab: two thirds of the scanned cells around the opening, all deep inside): specks
    /// are no fracture face, and the ring is closed.
    #[test]
    fn specks_inside_an_open_ring_do_not_keep_it_open() {
        let grid: Vec<[f64; 2]> = (0..17)
            .flat_map(|i| (0..17).map(move |j| [0.4 + 0.2 * i as f64, 0.4 + 0.2 * j as f64]))
            .collect();
        let (before, after, open) = closed_square_holding(opening, &[], 0.0, &grid);
        assert!(before < 8.0, "open ring and its specks read {before}");
        assert!(
            (after - 16.0).abs() < 0.4,
            "closed along the reference: {after}"
        );
        assert!(!open);
    }

    /// A hole over a corner that the chords cut straight across (as on a noisy scan, where the
    /// ends' directions miss the corner) leaves the ring closed round 98 % of its square; closed
    /// along the reference it reads as the whole square.
    #[test]
    fn a_corner_cut_off_by_a_chord_is_closed_along_the_reference() {
        let corner = |x: f64, y: f64| (x - 4.0).hypot(y - 4.0) < 0.8;
        let chord = |[x, y]: [f64; 2], band: bool, interior: bool| match x + y {
            d if d > 7.25 => (false, false),
            d if d > 7.1 => (true, false),
            _ => (band, interior),
        };
        let (before, after, _) = closed_square_edited(corner, &[], &[], chord);
        assert!(
            (15.4..15.9).contains(&before),
            "chord-cut square read {before}"
        );
        assert!(
            (after - 16.0).abs() < 0.2,
            "closed along the reference: {after}"
        );
    }

    /// A round ring of 4 cells' radius (1 m on cells of 0.25) with a 70° hole, bridged by the
    /// sections, then closed along its circle: the area before and after.
    fn closed_round_ring() -> (f64, f64) {
        let (r, c0) = (1.0, 2.5);
        let l = Lattice::covering([0.0, 0.0, 0.0], [5.0, 5.0, 2.5], 0.25, 1.0, 3);
        let mut o = Occupancy::new(l).unwrap();
        for t in 0..800 {
            let a = t as f64 / 800.0 * std::f64::consts::TAU;
            if (0.5..0.5 + 70f64.to_radians()).contains(&a) {
                continue;
            }
            for z in [0.5, 1.5, 2.5] {
                o.add([c0 + r * a.cos(), c0 + r * a.sin(), z]);
            }
        }
        let v = o.finish();
        let mut s = Sections::new(&v, 1, 1.5);
        let before = s.areas(&v)[1];
        let inside = |x: f64, y: f64| (x - c0).hypot(y - c0) <= r;
        let mut circle = vec![0u64; l.plane().div_ceil(64)];
        for c in (0..l.plane()).filter(|&c| inside(l.centre(c)[0], l.centre(c)[1])) {
            circle[c / 64] |= 1 << (c % 64);
        }
        let both = [circle.clone(), circle];
        let reference = |_k: usize| Some(&both);
        let cover = |_k: usize, c: usize| {
            let [x, y] = l.centre(c);
            let at = |s: usize| (s as f64 + 0.5) / 8.0 - 0.5;
            let held = (0..64)
                .filter(|s| inside(x + at(s % 8) * l.cell, y + at(s / 8) * l.cell))
                .count();
            held as f32 / 64.0
        };
        close_along(&mut s, &v, 2, &reference, &cover);
        (before, s.areas(&v)[1])
    }

    /// Unseen surface round a bend is where the reference puts it: a chord across a hole in
    /// a small round ring cuts its arc off (the bridged ring reads 2.82 of π m²), and the
    /// chord's cells, taking the shares of the wall beside them, read the wall as standing on
    /// the chord (3.10 once closed along the circle; with the circle's shares 3.16).
    #[test]
    fn a_hole_in_a_small_round_ring_takes_the_reference_s_shares() {
        let (before, after) = closed_round_ring();
        let area = std::f64::consts::PI;
        assert!(before < 0.97 * area, "bridged ring read {before} of {area}");
        assert!(
            (after - area).abs() < 0.01 * area,
            "closed along the circle: {after} of {area}"
        );
    }
}
