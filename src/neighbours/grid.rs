//! The uniform grid of counting-sorted entries, its stencils, and the z-order of particles.

use std::ops::Range;

use super::*;
use crate::boundary::{BodyKind, BoundarySamples};

/// Grid cells per kernel support h (the stencil reaches this many cells each way). With cells
/// of h/2 and each (y, z) row trimmed to the chord of the support sphere, a particle tests
/// about 2.5× fewer candidates than with cells of h (27 cells, ~220 candidates at h = 2Δ).
pub const CELLS_PER_SUPPORT: i32 = 1;

/// Uniform grid with counting-sorted entries. Points outside the grid are not entered.
#[derive(Clone, Debug, Default)]
pub struct Grid {
    origin: Vec3,
    cell: Vec3,
    inv_cell: Vec3,
    /// Kernel support h (m): rows farther than h are skipped, rows are trimmed to the chord.
    support: f32,
    dims: UVec3,
    periodic: [bool; 3],
    /// `entries[cell_start[c]..cell_start[c + 1]]` are the points in cell `c`.
    pub(super) cell_start: Vec<u32>,
    pub(super) entries: Vec<u32>,
    /// Positions in `entries` order, one array per axis, so a cell row is read as contiguous
    /// slices and the distance test vectorises.
    sorted: [Vec<f32>; 3],
    /// Cell of each point entered by the last build, in the order they were entered.
    pub(super) cell_of: Vec<u32>,
    /// Length of the point array of the last build: every entry is below it.
    bound: usize,
    /// Lowest and highest linear cell holding a point in the last build: a build rewrites
    /// `cell_start` only over this build's and the last one's range (below it the starts are
    /// 0, above it the entry count), so a small fluid in a large domain costs little.
    occupied: Option<(u32, u32)>,
}

impl Grid {
    /// Origin, cell size and cells per axis (as f32, so that a huge domain does not overflow)
    /// of the grid [`Self::new`] builds over `domain` for support `h`.
    fn layout(domain: &Domain, h: f32) -> (Vec3, Vec3, Vec3) {
        let size = domain.size();
        let mut origin = domain.min;
        let mut dims = Vec3::ONE;
        let c = h / CELLS_PER_SUPPORT as f32;
        let mut cell = Vec3::splat(c);
        for a in 0..3 {
            if domain.periodic[a] {
                let n = (size[a] / c).floor().max(1.0);
                dims[a] = n;
                cell[a] = size[a] / n;
            } else {
                origin[a] -= h;
                dims[a] = ((size[a] + 2.0 * h) / c).ceil() + 1.0;
            }
        }
        (origin, cell, dims)
    }

    /// Cells of the grid [`Self::new`] would build over `domain` for support `h` (f64: the
    /// configuration checks it against a limit before anything is allocated).
    pub fn cell_count(domain: &Domain, h: f32) -> f64 {
        let d = Self::layout(domain, h).2;
        d.x as f64 * d.y as f64 * d.z as f64
    }

    /// Length of the point array of the last build (every entry is below it).
    pub fn point_count(&self) -> usize {
        self.bound
    }

    /// Whether the last build entered no point.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
}

pub(super) const OUTSIDE: u32 = u32::MAX;

/// ⌊v⌋ as an integer without a libm call (`floorf` is a function call on baseline x86-64);
/// saturates for huge values, NaN gives 0.
#[inline(always)]
fn floor_i32(v: f32) -> i32 {
    let t = v as i32;
    t - (v < t as f32) as i32
}

/// Most rows a stencil can have, (2R + 1)².
pub const MAX_ROWS: usize = ((2 * CELLS_PER_SUPPORT + 1) * (2 * CELLS_PER_SUPPORT + 1)) as usize;

impl Grid {
    /// A grid over `domain` with cells of at least h/[`CELLS_PER_SUPPORT`]; non-periodic axes
    /// get a margin of h on each side so that samples just outside the domain are found.
    pub fn new(domain: &Domain, h: f32) -> Self {
        let (origin, cell, dims) = Self::layout(domain, h);
        let dims = dims.as_uvec3();
        Self {
            origin,
            cell,
            inv_cell: cell.recip(),
            support: h,
            dims,
            periodic: domain.periodic,
            cell_start: vec![0; (dims.x * dims.y * dims.z) as usize + 1],
            entries: Vec::new(),
            sorted: Default::default(),
            cell_of: Vec::new(),
            bound: 0,
            occupied: None,
        }
    }

    /// Integer cell coordinates of `p` (may be outside `dims`).
    #[inline(always)]
    fn coords(&self, p: Vec3) -> [i32; 3] {
        let c = (p - self.origin) * self.inv_cell;
        [floor_i32(c.x), floor_i32(c.y), floor_i32(c.z)]
    }

    #[inline(always)]
    fn linear(&self, c: [i32; 3]) -> Option<u32> {
        let mut c = c;
        for (a, ca) in c.iter_mut().enumerate() {
            let n = self.dims[a] as i32;
            if self.periodic[a] {
                *ca = ca.rem_euclid(n);
            } else if *ca < 0 || *ca >= n {
                return None;
            }
        }
        Some((c[2] as u32 * self.dims.y + c[1] as u32) * self.dims.x + c[0] as u32)
    }

    /// Morton (z-order) key of the cell holding `p`, for re-sorting particle arrays.
    pub fn morton_key(&self, p: Vec3) -> u64 {
        fn spread(v: u32) -> u64 {
            let mut x = (v & 0x1f_ffff) as u64;
            x = (x | x << 32) & 0x1f00000000ffff;
            x = (x | x << 16) & 0x1f0000ff0000ff;
            x = (x | x << 8) & 0x100f00f00f00f00f;
            x = (x | x << 4) & 0x10c30c30c30c30c3;
            x = (x | x << 2) & 0x1249249249249249;
            x
        }
        let c = self.coords(p);
        let u = |v: i32| v.max(0) as u32;
        spread(u(c[0])) | spread(u(c[1])) << 1 | spread(u(c[2])) << 2
    }

    /// Counting sort of `points` into cells (sequential, O(n + cells spanned)): the cell
    /// starts are rewritten only between the lowest and the highest occupied linear cell of
    /// this build and the last (butter, 5 202 particles in a 32 m domain of 1.1 M cells:
    /// the whole-array passes were 15 % of a step).
    pub fn build(&mut self, points: &[Vec3]) {
        self.build_ranges(points, std::slice::from_ref(&(0..points.len())));
    }

    /// [`Self::build`] over the points of `ranges` only (each entry is still the point's index
    /// in `points`): the boundary samples of the solids that stay put, or of the bodies that
    /// move, in a grid of their own. O(points in the ranges + cells spanned).
    pub fn build_ranges(&mut self, points: &[Vec3], ranges: &[Range<usize>]) {
        let old_total = self.entries.len() as u32;
        self.bound = points.len();
        self.cell_of.clear();
        let (mut lo, mut hi) = (u32::MAX, 0u32);
        for r in ranges {
            for &p in &points[r.clone()] {
                let c = self.linear(self.coords(p)).unwrap_or(OUTSIDE);
                self.cell_of.push(c);
                if c != OUTSIDE {
                    lo = lo.min(c);
                    hi = hi.max(c);
                }
            }
        }
        let now = (lo <= hi).then_some((lo, hi));
        let span = match (self.occupied, now) {
            (Some(a), Some(b)) => Some((a.0.min(b.0), a.1.max(b.1))),
            (a, b) => a.or(b),
        };
        self.occupied = now;
        let (r0, r1) = span.map_or((0, 0), |(a, b)| (a as usize, b as usize));
        // Counts at c + 1, then starts, over [r0, r1 + 1]; cell_start[r0] is 0 (no point
        // below r0, now or before) and above r1 + 1 every start is the entry count.
        self.cell_start[r0 + 1..=r1 + 1].fill(0);
        for &c in &self.cell_of {
            if c != OUTSIDE {
                self.cell_start[c as usize + 1] += 1;
            }
        }
        for c in r0 + 1..=r1 + 1 {
            self.cell_start[c] += self.cell_start[c - 1];
        }
        if self.cell_start[r1 + 1] != old_total {
            let total = self.cell_start[r1 + 1];
            self.cell_start[r1 + 2..].fill(total);
        }
        let total = self.cell_start[r1 + 1] as usize;
        self.entries.clear();
        self.entries.resize(total, 0);
        for axis in &mut self.sorted {
            axis.clear();
            axis.resize(total, 0.0);
        }
        // Fill using cell_start as a moving cursor, then shift it back.
        let mut cells = self.cell_of.iter();
        for r in ranges {
            for (i, &c) in r.clone().zip(cells.by_ref()) {
                if c != OUTSIDE {
                    let slot = &mut self.cell_start[c as usize];
                    self.entries[*slot as usize] = i as u32;
                    let k = *slot as usize;
                    let p = points[i];
                    (self.sorted[0][k], self.sorted[1][k], self.sorted[2][k]) = (p.x, p.y, p.z);
                    *slot += 1;
                }
            }
        }
        for c in (r0 + 1..=r1).rev() {
            self.cell_start[c] = self.cell_start[c - 1];
        }
        self.cell_start[r0] = 0;
    }

    /// The (y, z) rows of cells that reach within h of `p`, each as an inclusive range of
    /// linear cell indices [a, b] trimmed in x to the chord of the support sphere. The cells of
    /// one row are adjacent in the counting sort, so a row is one contiguous slice of entries
    /// (one lookup per row instead of one per cell). Grids made by [`Grid::new`] from the same
    /// domain and h share their layout, so the rows serve the fluid and the boundary grid.
    /// Returns `None` when a row would wrap around a periodic axis (use
    /// [`Self::for_each_near`] then).
    #[inline]
    pub fn stencil_rows(&self, p: Vec3, rows: &mut [(u32, u32); MAX_ROWS]) -> Option<usize> {
        const R: i32 = CELLS_PER_SUPPORT;
        const SPAN: usize = (2 * R + 1) as usize;
        let c = self.coords(p);
        let n = [self.dims.x as i32, self.dims.y as i32, self.dims.z as i32];
        if self.periodic[0] && !(n[0] > 2 * R && c[0] >= R && c[0] <= n[0] - 1 - R) {
            return None;
        }
        if (self.periodic[1] && n[1] < 2 * R + 1) || (self.periodic[2] && n[2] < 2 * R + 1) {
            return None;
        }
        let (lo, hi) = ((c[0] - R).max(0), (c[0] + R).min(n[0] - 1));
        if lo > hi {
            return Some(0);
        }
        let h2 = self.support * self.support;
        // Squared distance from p to the slab of each stencil cell along y and z (0 inside),
        // and the wrapped (or out-of-range: -1) cell index.
        let mut gap2 = [[0.0f32; SPAN]; 2];
        let mut index = [[0i32; SPAN]; 2];
        for (t, a) in [1usize, 2].into_iter().enumerate() {
            for k in 0..SPAN {
                let ka = c[a] + k as i32 - R;
                let start = self.origin[a] + ka as f32 * self.cell[a];
                let g = (start - p[a]).max(p[a] - start - self.cell[a]).max(0.0);
                gap2[t][k] = g * g;
                index[t][k] = if self.periodic[a] {
                    ka.rem_euclid(n[a])
                } else if ka < 0 || ka >= n[a] {
                    -1
                } else {
                    ka
                };
            }
        }
        let mut count = 0;
        for kz in 0..SPAN {
            let z = index[1][kz];
            if z < 0 {
                continue;
            }
            for ky in 0..SPAN {
                let y = index[0][ky];
                let rest = h2 - gap2[0][ky] - gap2[1][kz];
                if y < 0 || rest < 0.0 {
                    continue;
                }
                let chord = rest.sqrt();
                let x0 = floor_i32((p.x - chord - self.origin.x) * self.inv_cell.x).max(lo);
                let x1 = floor_i32((p.x + chord - self.origin.x) * self.inv_cell.x).min(hi);
                if x0 > x1 {
                    continue;
                }
                let base = (z as u32 * self.dims.y + y as u32) * self.dims.x;
                rows[count] = (base + x0 as u32, base + x1 as u32);
                count += 1;
            }
        }
        Some(count)
    }

    /// Entries of the cells `a..=b`, one contiguous slice.
    #[inline(always)]
    pub fn row(&self, (a, b): (u32, u32)) -> Row<'_> {
        self.slice(
            self.cell_start[a as usize] as usize,
            self.cell_start[b as usize + 1] as usize,
        )
    }

    #[inline(always)]
    fn slice(&self, s: usize, e: usize) -> Row<'_> {
        Row {
            index: &self.entries[s..e],
            x: &self.sorted[0][s..e],
            y: &self.sorted[1][s..e],
            z: &self.sorted[2][s..e],
        }
    }

    /// Whether `other` has the same cells (so [`Self::stencil_rows`] serves both).
    pub fn same_layout(&self, other: &Grid) -> bool {
        self.origin == other.origin && self.dims == other.dims && self.cell == other.cell
    }

    /// Calls `f(j, x_j)` for every entry in the cells within h of `p`'s cell, cell by cell
    /// (each cell once, also when a periodic axis has fewer cells than the stencil).
    #[inline]
    pub fn for_each_near(&self, p: Vec3, mut f: impl FnMut(u32, Vec3)) {
        self.for_each_near_slice(p, |row| {
            for k in 0..row.index.len() {
                f(row.index[k], Vec3::new(row.x[k], row.y[k], row.z[k]));
            }
        });
    }

    /// [`Self::for_each_near`] with one slice per cell.
    #[inline]
    pub(super) fn for_each_near_slice(&self, p: Vec3, mut f: impl FnMut(Row<'_>)) {
        const R: i32 = CELLS_PER_SUPPORT;
        const SPAN: usize = (2 * R + 1) as usize;
        let c = self.coords(p);
        let mut offs = [[0i32; SPAN]; 3];
        let mut count = [0usize; 3];
        for a in 0..3 {
            let n = self.dims[a] as i32;
            let wraps_all = self.periodic[a] && n < 2 * R + 1;
            let span = if wraps_all { n as usize } else { SPAN };
            for (k, o) in offs[a][..span].iter_mut().enumerate() {
                *o = c[a] + if wraps_all { k as i32 } else { k as i32 - R };
            }
            count[a] = span;
        }
        for &z in &offs[2][..count[2]] {
            for &y in &offs[1][..count[1]] {
                for &x in &offs[0][..count[0]] {
                    if let Some(l) = self.linear([x, y, z]) {
                        let (s, e) = (
                            self.cell_start[l as usize] as usize,
                            self.cell_start[l as usize + 1] as usize,
                        );
                        if e > s {
                            f(self.slice(s, e));
                        }
                    }
                }
            }
        }
    }
}

/// The boundary samples in two grids of the fluid grid's layout: the samples of solids that
/// stay put (static solids and fixed colliders), re-sorted only when they change, and those
/// of moving bodies, re-sorted every step, so that a moving body does not re-sort every
/// static sample (in a large static scene, most of the boundary's cost in the neighbour
/// search). With no moving body the lists are the same as from one grid of all samples.
#[derive(Clone, Debug, Default)]
pub struct BoundaryGrids {
    /// Samples of the solids that stay put.
    pub resting: Grid,
    /// Samples of the moving (kinematic and dynamic) bodies.
    pub moving: Grid,
    /// Reused: the sample ranges of one kind of body.
    ranges: Vec<Range<usize>>,
}

impl BoundaryGrids {
    /// Empty grids over `domain` for support `h`.
    pub fn new(domain: &Domain, h: f32) -> Self {
        Self {
            resting: Grid::new(domain, h),
            moving: Grid::new(domain, h),
            ranges: Vec::new(),
        }
    }

    /// Re-sorts the moving bodies' samples, and the resting ones too when `resting_changed`
    /// (samples added, removed or a resting solid moved).
    pub fn build(&mut self, samples: &BoundarySamples, resting_changed: bool) {
        let positions = samples.positions();
        let kind = |moving: bool| {
            move |b: &&crate::boundary::BoundaryBody| (b.kind != BodyKind::Static) == moving
        };
        if resting_changed {
            self.ranges.clear();
            let bodies = samples.bodies().iter().filter(kind(false));
            self.ranges.extend(bodies.map(|b| b.samples.clone()));
            self.resting.build_ranges(positions, &self.ranges);
        }
        self.ranges.clear();
        let bodies = samples.bodies().iter().filter(kind(true));
        self.ranges.extend(bodies.map(|b| b.samples.clone()));
        if resting_changed || !self.ranges.is_empty() || !self.moving.is_empty() {
            self.moving.build_ranges(positions, &self.ranges);
        }
    }

    /// Both grids, for [`NeighbourLists::build`].
    pub fn grids(&self) -> [&Grid; 2] {
        [&self.resting, &self.moving]
    }
}

/// Fills `perm` with the particle order sorted by Morton key of their grid cell.
/// `keys` is a reused buffer.
pub fn z_order(grid: &Grid, positions: &[Vec3], keys: &mut Vec<(u64, u32)>, perm: &mut Vec<u32>) {
    keys.clear();
    keys.par_extend(
        positions
            .par_iter()
            .enumerate()
            .map(|(i, &p)| (grid.morton_key(p), i as u32)),
    );
    keys.par_sort_unstable();
    perm.clear();
    perm.extend(keys.iter().map(|&(_, i)| i));
}
