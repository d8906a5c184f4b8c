//! Neighbour search: a uniform grid of cell size ≥ h, z-order (Morton) re-sorting of the
//! particle arrays, and neighbour lists in CSR form built once per step and reused by every
//! pass and solver iteration.
//!
//! | piece | what it holds |
//! |---|---|
//! | [`Grid`] | counting-sorted particle indices per cell (`cell_start`, `entries`) |
//! | [`NeighbourLists`] | per chunk of particles: CSR offsets, neighbour indices, W(r) and g = W′(r)/r |
//! | [`Periodic`] | the minimum-image difference xᵢ − xⱼ for periodic axes |
//!
//! Lists are stored per chunk of [`CHUNK`] consecutive particles so that chunks are built in
//! parallel into their own reused buffers: no global prefix sum and no allocation in a
//! steady-state step.

use bevy::math::{UVec3, Vec3};
use rayon::prelude::*;

use crate::config::Domain;
use crate::kernel::CubicSpline;

/// Particles per neighbour-list chunk (one rayon task).
pub const CHUNK: usize = 256;

thread_local! {
    /// Block results of [`ordered_fold`], reused from call to call (no allocation once grown).
    static BLOCK_RESULTS: std::cell::RefCell<Vec<[f64; 2]>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Folds per-block results `blocks` (an indexed parallel iterator over fixed blocks: the
/// lists' chunks or `par_chunks` of a fixed size) with `combine` in block order, on the calling
/// thread. rayon's own `sum`/`reduce` combine in a tree that follows the work stealing, so
/// their f64 sums can differ in the last bits from run to run; this gives the same bits every
/// time, which a resumed run ([`crate::snapshot`]) and the conjugate gradients rely on.
pub(crate) fn ordered_fold(
    blocks: impl IndexedParallelIterator<Item = [f64; 2]>,
    combine: impl Fn([f64; 2], [f64; 2]) -> [f64; 2],
) -> [f64; 2] {
    BLOCK_RESULTS.with(|cell| {
        let mut results = cell.take();
        blocks.collect_into_vec(&mut results);
        let folded = results.iter().copied().fold([0.0; 2], &combine);
        cell.replace(results);
        folded
    })
}

/// [`ordered_fold`] summing one value per block.
pub(crate) fn ordered_sum(blocks: impl IndexedParallelIterator<Item = f64>) -> f64 {
    ordered_fold(blocks.map(|x| [x, 0.0]), |a, b| [a[0] + b[0], 0.0])[0]
}

/// [`ordered_fold`] summing two values per block.
pub(crate) fn ordered_sum2(blocks: impl IndexedParallelIterator<Item = (f64, f64)>) -> (f64, f64) {
    let [a, b] = ordered_fold(blocks.map(|(a, b)| [a, b]), |a, b| {
        [a[0] + b[0], a[1] + b[1]]
    });
    (a, b)
}

/// [`ordered_fold`] of (sum, max) pairs: the error norms of the solvers.
fn ordered_sum_max(blocks: impl IndexedParallelIterator<Item = (f64, f32)>) -> (f64, f32) {
    let [sum, max] = ordered_fold(blocks.map(|(s, m)| [s, m as f64]), |a, b| {
        [a[0] + b[0], a[1].max(b[1])]
    });
    (sum, max as f32)
}

/// xᵢ − xⱼ as the passes see it: [`Open`] for a domain without periodic axes, [`Periodic`]
/// otherwise. Hot loops are generic over it so that the common open case carries no
/// per-pair check.
pub trait Image: Copy + Sync {
    /// xᵢ − xⱼ (m), wrapped to the nearest image along periodic axes.
    fn delta(&self, xi: Vec3, xj: Vec3) -> Vec3;
}

/// No periodic axis: xᵢ − xⱼ.
#[derive(Clone, Copy, Debug, Default)]
pub struct Open;

impl Image for Open {
    #[inline(always)]
    fn delta(&self, xi: Vec3, xj: Vec3) -> Vec3 {
        xi - xj
    }
}

impl Image for Periodic {
    #[inline(always)]
    fn delta(&self, xi: Vec3, xj: Vec3) -> Vec3 {
        Periodic::delta(self, xi, xj)
    }
}

/// Minimum-image difference for periodic axes.
#[derive(Clone, Copy, Debug)]
pub struct Periodic {
    any: bool,
    axis: [bool; 3],
    period: Vec3,
    inv_period: Vec3,
}

impl Periodic {
    /// The periodic axes of `domain`, with its side lengths as periods.
    pub fn new(domain: &Domain) -> Self {
        let period = domain.size();
        Self {
            any: domain.periodic.iter().any(|&p| p),
            axis: domain.periodic,
            period,
            inv_period: period.recip(),
        }
    }

    /// Whether any axis is periodic.
    #[inline]
    pub fn is_periodic(&self) -> bool {
        self.any
    }

    /// xᵢ − xⱼ with periodic axes wrapped to the nearest image.
    #[inline(always)]
    pub fn delta(&self, xi: Vec3, xj: Vec3) -> Vec3 {
        let mut d = xi - xj;
        if self.any {
            for a in 0..3 {
                if self.axis[a] {
                    d[a] -= self.period[a] * (d[a] * self.inv_period[a]).round();
                }
            }
        }
        d
    }

    /// Wraps a position back into the domain along periodic axes.
    #[inline]
    pub fn wrap(&self, mut p: Vec3, min: Vec3) -> Vec3 {
        if self.any {
            for a in 0..3 {
                if self.axis[a] {
                    p[a] = min[a] + (p[a] - min[a]).rem_euclid(self.period[a]);
                }
            }
        }
        p
    }
}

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
    cell_start: Vec<u32>,
    entries: Vec<u32>,
    /// Positions in `entries` order, one array per axis, so a cell row is read as contiguous
    /// slices and the distance test vectorises.
    sorted: [Vec<f32>; 3],
    cell_of: Vec<u32>,
    /// Lowest and highest linear cell holding a point in the last build: a build rewrites
    /// `cell_start` only over this build's and the last one's range (below it the starts are
    /// 0, above it the entry count), so a small fluid in a large domain costs little.
    occupied: Option<(u32, u32)>,
}

impl Grid {
    /// Number of points of the last [`Self::build`]: every entry is below it.
    pub fn point_count(&self) -> usize {
        self.cell_of.len()
    }
}

const OUTSIDE: u32 = u32::MAX;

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
        let size = domain.size();
        let mut origin = domain.min;
        let mut dims = UVec3::ONE;
        let c = h / CELLS_PER_SUPPORT as f32;
        let mut cell = Vec3::splat(c);
        for a in 0..3 {
            if domain.periodic[a] {
                let n = (size[a] / c).floor().max(1.0);
                dims[a] = n as u32;
                cell[a] = size[a] / n;
            } else {
                origin[a] -= h;
                dims[a] = ((size[a] + 2.0 * h) / c).ceil() as u32 + 1;
            }
        }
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
        for a in 0..3 {
            let n = self.dims[a] as i32;
            if self.periodic[a] {
                c[a] = c[a].rem_euclid(n);
            } else if c[a] < 0 || c[a] >= n {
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
        let old_total = self.entries.len() as u32;
        self.cell_of.clear();
        let (mut lo, mut hi) = (u32::MAX, 0u32);
        for &p in points {
            let c = self.linear(self.coords(p)).unwrap_or(OUTSIDE);
            self.cell_of.push(c);
            if c != OUTSIDE {
                lo = lo.min(c);
                hi = hi.max(c);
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
        for (i, &c) in self.cell_of.iter().enumerate() {
            if c != OUTSIDE {
                let slot = &mut self.cell_start[c as usize];
                self.entries[*slot as usize] = i as u32;
                let k = *slot as usize;
                let p = points[i];
                (self.sorted[0][k], self.sorted[1][k], self.sorted[2][k]) = (p.x, p.y, p.z);
                *slot += 1;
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
        if self.periodic[0] && !(n[0] >= 2 * R + 1 && c[0] >= R && c[0] <= n[0] - 1 - R) {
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
    fn for_each_near_slice(&self, p: Vec3, mut f: impl FnMut(Row<'_>)) {
        const R: i32 = CELLS_PER_SUPPORT;
        const SPAN: usize = (2 * R + 1) as usize;
        let c = self.coords(p);
        let mut offs = [[0i32; SPAN]; 3];
        let mut count = [0usize; 3];
        for a in 0..3 {
            let n = self.dims[a] as i32;
            let wraps_all = self.periodic[a] && n < 2 * R + 1;
            let span = if wraps_all { n as usize } else { SPAN };
            for k in 0..span {
                offs[a][k] = c[a] + if wraps_all { k as i32 } else { k as i32 - R };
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

/// Entries of a run of adjacent cells: indices and positions (one slice per axis).
#[derive(Clone, Copy, Debug)]
pub struct Row<'a> {
    /// Indices of the entries' points (particles or samples).
    pub index: &'a [u32],
    /// x coordinates of the entries (m).
    pub x: &'a [f32],
    /// y coordinates of the entries (m).
    pub y: &'a [f32],
    /// z coordinates of the entries (m).
    pub z: &'a [f32],
}

/// Neighbours of one chunk of consecutive particles.
#[derive(Clone, Debug, Default)]
struct Chunk {
    start: usize,
    fluid_offset: Vec<u32>,
    fluid: Vec<u32>,
    fluid_w: Vec<f32>,
    fluid_g: Vec<f32>,
    boundary_offset: Vec<u32>,
    boundary: Vec<u32>,
    boundary_w: Vec<f32>,
    boundary_g: Vec<f32>,
    /// Candidates of the particle being built (index, r²), kept only if inside h.
    cand: Vec<u32>,
    cand_r2: Vec<f32>,
}

/// The neighbours of one particle: fluid and boundary indices with W(r) and g = W′(r)/r, so
/// that ∇ᵢWᵢⱼ = g·(xᵢ − xⱼ).
#[derive(Clone, Copy, Debug)]
pub struct Neighbours<'a> {
    /// Indices of the fluid neighbours.
    pub fluid: &'a [u32],
    /// W(r) of each fluid neighbour (1/m³).
    pub fluid_w: &'a [f32],
    /// g = W′(r)/r of each fluid neighbour (1/m⁵).
    pub fluid_g: &'a [f32],
    /// Indices of the boundary-sample neighbours.
    pub boundary: &'a [u32],
    /// W(r) of each boundary neighbour (1/m³).
    pub boundary_w: &'a [f32],
    /// g = W′(r)/r of each boundary neighbour (1/m⁵).
    pub boundary_g: &'a [f32],
}

/// Gathers the entries of `grid` within √`h2` of `xi` (except `skip`) into the candidates
/// `(cand, cand_r2)` (indices, squared distances) and returns their number; `rows` from
/// [`Grid::stencil_rows`], or `None` to walk cell by cell.
#[inline(always)]
fn gather(
    grid: &Grid,
    rows: Option<&[(u32, u32)]>,
    xi: Vec3,
    (skip, h2): (u32, f32),
    periodic: &Periodic,
    (cand, cand_r2): (&mut Vec<u32>, &mut Vec<f32>),
) -> usize {
    let mut n = 0usize;
    let mut take = |row: Row<'_>| {
        let len = row.index.len();
        if len == 0 {
            return;
        }
        if cand.len() < n + len {
            cand.resize(n + len + 256, 0);
            cand_r2.resize(n + len + 256, 0.0);
        }
        let (cj, cr) = (&mut cand[n..n + len], &mut cand_r2[n..n + len]);
        if !periodic.any {
            n += open_row(row, xi, h2, skip, cj, cr);
            return;
        }
        // Squared distances of the whole row first (a loop over slices that vectorises)...
        for (k, r2) in cr.iter_mut().enumerate() {
            let xj = Vec3::new(row.x[k], row.y[k], row.z[k]);
            *r2 = periodic.delta(xi, xj).length_squared();
        }
        n += compact(row.index, cj, cr, h2, skip);
    };
    match rows {
        Some(rows) => {
            for &r in rows {
                take(grid.row(r));
            }
        }
        None => grid.for_each_near_slice(xi, take),
    }
    n
}

/// How [`gather`] tests one row of candidates of an open (non-periodic) domain: keeps those
/// within √`h2` of `xi` (except `skip`) in front of `cj`/`cr` and returns how many. SSE on
/// x86-64 (part of its baseline), plain loops elsewhere.
#[inline(always)]
fn open_row(row: Row<'_>, xi: Vec3, h2: f32, skip: u32, cj: &mut [u32], cr: &mut [f32]) -> usize {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU has AVX-512F (checked just above; the answer is cached).
            unsafe { gather_open_avx512(row, xi, h2, skip, cj, cr) }
        } else {
            gather_open_sse(row, xi, h2, skip, cj, cr)
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let len = row.index.len();
        for (((r2, &x), &y), &z) in cr[..len].iter_mut().zip(row.x).zip(row.y).zip(row.z) {
            let (dx, dy, dz) = (xi.x - x, xi.y - y, xi.z - z);
            *r2 = dx * dx + dy * dy + dz * dz;
        }
        compact(row.index, &mut cj[..len], &mut cr[..len], h2, skip)
    }
}

/// The row's length, after checking that its arrays and the outputs `cj`, `cr` are long
/// enough for it (the invariant the SIMD row tests' unchecked loads and stores rely on).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn checked_row_len(row: &Row<'_>, cj: &[u32], cr: &[f32]) -> usize {
    let len = row.index.len();
    assert!(row.x.len() == len && row.y.len() == len && row.z.len() == len);
    assert!(cj.len() >= len && cr.len() >= len);
    len
}

/// The open-domain case of [`gather`]'s row loop with SSE (part of the x86-64 baseline): four
/// squared distances per instruction, a `movmskps` bit mask of those inside √`h2`, and only
/// the set bits visited. Writes the kept candidates (except `skip`) to the front of `cj`/`cr`
/// (each at least the row's length) and returns how many.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn gather_open_sse(
    row: Row<'_>,
    xi: Vec3,
    h2: f32,
    skip: u32,
    cj: &mut [u32],
    cr: &mut [f32],
) -> usize {
    use std::arch::x86_64::*;
    let len = checked_row_len(&row, cj, cr);
    let mut m = 0usize;
    let mut k = 0usize;
    // SAFETY: SSE and SSE2 are part of the x86-64 baseline, so the intrinsics are available;
    // the loads read k..k + 4 ≤ len of slices of length len (checked by `checked_row_len`), the store
    // writes the four f32 of `lanes`, and the unchecked writes go to m ≤ k + l < len ≤ the
    // lengths of `cj`, `cr` (m grows by at most one per lane read).
    unsafe {
        let (px, py, pz, ph) = (
            _mm_set1_ps(xi.x),
            _mm_set1_ps(xi.y),
            _mm_set1_ps(xi.z),
            _mm_set1_ps(h2),
        );
        while k + 4 <= len {
            let (x, y, z) = (
                _mm_loadu_ps(row.x.as_ptr().add(k)),
                _mm_loadu_ps(row.y.as_ptr().add(k)),
                _mm_loadu_ps(row.z.as_ptr().add(k)),
            );
            let (dx, dy, dz) = (_mm_sub_ps(px, x), _mm_sub_ps(py, y), _mm_sub_ps(pz, z));
            let r2 = _mm_add_ps(
                _mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)),
                _mm_mul_ps(dz, dz),
            );
            let mask = _mm_movemask_ps(_mm_cmplt_ps(r2, ph)) as u32;
            if mask != 0 {
                // All four lanes written and the cursor advanced past the kept ones: no
                // branch per lane (a data-dependent trip count mispredicts; measured 9 %
                // less neighbour-search time than visiting the set bits).
                let mut lanes = [0.0f32; 4];
                _mm_storeu_ps(lanes.as_mut_ptr(), r2);
                let js: &[u32; 4] = row.index[k..k + 4].try_into().unwrap();
                for (l, &j) in js.iter().enumerate() {
                    *cj.get_unchecked_mut(m) = j;
                    *cr.get_unchecked_mut(m) = lanes[l];
                    m += (((mask >> l) & 1) as usize) & ((j != skip) as usize);
                }
            }
            k += 4;
        }
    }
    for b in k..len {
        let (dx, dy, dz) = (xi.x - row.x[b], xi.y - row.y[b], xi.z - row.z[b]);
        let r2 = dx * dx + dy * dy + dz * dz;
        let j = row.index[b];
        cj[m] = j;
        cr[m] = r2;
        m += ((r2 < h2) & (j != skip)) as usize;
    }
    m
}

/// [`gather_open_sse`] sixteen candidates at a time with AVX-512F: the kept ones are packed
/// by `vcompress` and stored as a whole vector at the cursor, so no lane is visited one by
/// one. The same squared distances as the SSE path (no fused multiply-add), so both keep the
/// same neighbours.
///
/// # Safety
/// The CPU must support AVX-512F.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn gather_open_avx512(
    row: Row<'_>,
    xi: Vec3,
    h2: f32,
    skip: u32,
    cj: &mut [u32],
    cr: &mut [f32],
) -> usize {
    use std::arch::x86_64::*;
    let len = checked_row_len(&row, cj, cr);
    let (px, py, pz, ph) = (
        _mm512_set1_ps(xi.x),
        _mm512_set1_ps(xi.y),
        _mm512_set1_ps(xi.z),
        _mm512_set1_ps(h2),
    );
    let skip = _mm512_set1_epi32(skip as i32);
    let mut m = 0usize;
    let mut k = 0usize;
    while k < len {
        // Lanes k..k + 16 that exist: all but in the last block.
        let live: __mmask16 = if k + 16 <= len {
            0xffff
        } else {
            ((1u32 << (len - k)) - 1) as __mmask16
        };
        // SAFETY: AVX-512F is enabled for this function; the masked loads read only the live
        // lanes, k..min(k + 16, len), of slices of length len (checked by `checked_row_len`); the masked
        // stores write the first popcount(keep) ≤ live lanes at m ≤ k, so within m..len,
        // inside `cj` and `cr` (each at least len long): the cursor m grows by at most one
        // per lane read.
        unsafe {
            let x = _mm512_maskz_loadu_ps(live, row.x.as_ptr().add(k));
            let y = _mm512_maskz_loadu_ps(live, row.y.as_ptr().add(k));
            let z = _mm512_maskz_loadu_ps(live, row.z.as_ptr().add(k));
            let j = _mm512_maskz_loadu_epi32(live, row.index.as_ptr().add(k) as *const i32);
            let (dx, dy, dz) = (
                _mm512_sub_ps(px, x),
                _mm512_sub_ps(py, y),
                _mm512_sub_ps(pz, z),
            );
            let r2 = _mm512_add_ps(
                _mm512_add_ps(_mm512_mul_ps(dx, dx), _mm512_mul_ps(dy, dy)),
                _mm512_mul_ps(dz, dz),
            );
            let keep = _mm512_mask_cmp_ps_mask::<_CMP_LT_OQ>(live, r2, ph)
                & _mm512_cmpneq_epi32_mask(j, skip);
            let count = keep.count_ones() as usize;
            let store: __mmask16 = ((1u32 << count) - 1) as __mmask16;
            _mm512_mask_storeu_epi32(
                cj.as_mut_ptr().add(m) as *mut i32,
                store,
                _mm512_maskz_compress_epi32(keep, j),
            );
            _mm512_mask_storeu_ps(
                cr.as_mut_ptr().add(m),
                store,
                _mm512_maskz_compress_ps(keep, r2),
            );
            m += count;
        }
        k += 16;
    }
    m
}

/// ...then keeps, in front and in order, the candidates within √`h2` (except `skip`); returns
/// how many were kept. Eight candidates at a time give a bit mask (compiled to packed
/// compares), and only the set bits are visited, so the cost follows the ~30 neighbours kept
/// rather than the ~220 candidates tested. Writes never pass the reads (`m ≤ k`).
#[inline(always)]
fn compact(js: &[u32], cj: &mut [u32], cr: &mut [f32], h2: f32, skip: u32) -> usize {
    let len = js.len();
    let mut m = 0usize;
    let mut k = 0usize;
    while k + 8 <= len {
        let block: &[f32; 8] = cr[k..k + 8].try_into().unwrap();
        let mut mask = 0u32;
        for (l, &r2) in block.iter().enumerate() {
            mask |= ((r2 < h2) as u32) << l;
        }
        while mask != 0 {
            let b = k + mask.trailing_zeros() as usize;
            mask &= mask - 1;
            let j = js[b];
            cj[m] = j;
            cr[m] = cr[b];
            m += (j != skip) as usize;
        }
        k += 8;
    }
    for b in k..len {
        let (j, r2) = (js[b], cr[b]);
        cj[m] = j;
        cr[m] = r2;
        m += ((r2 < h2) & (j != skip)) as usize;
    }
    m
}

/// Appends the gathered candidates with their W and g: three plain loops over slices, so that
/// the square roots and divisions vectorise.
#[inline(always)]
fn append(
    kernel: &CubicSpline,
    cand: &[u32],
    cand_r2: &[f32],
    idx: &mut Vec<u32>,
    w: &mut Vec<f32>,
    g: &mut Vec<f32>,
) {
    let base = idx.len();
    let n = cand.len();
    idx.extend_from_slice(cand);
    w.resize(base + n, 0.0);
    g.resize(base + n, 0.0);
    for (w, &r2) in w[base..].iter_mut().zip(cand_r2) {
        *w = kernel.w_inside(r2);
    }
    for (g, &r2) in g[base..].iter_mut().zip(cand_r2) {
        *g = kernel.grad_scale_inside(r2);
    }
}

/// One f32 per fluid neighbour pair, laid out like the [`NeighbourLists`] that filled it.
#[derive(Clone, Debug, Default)]
pub struct PairValues {
    chunks: Vec<Vec<f32>>,
    /// [`NeighbourLists::generation`] of the lists that filled it.
    for_lists: Option<u64>,
}

/// CSR neighbour lists of all fluid particles (within the support h, self excluded).
#[derive(Clone, Debug, Default)]
pub struct NeighbourLists {
    chunks: Vec<Chunk>,
    len: usize,
    /// Counts the builds, so that [`PairValues`] can tell which lists they belong to.
    generation: u64,
    /// Every fluid / boundary index in the lists is below these (the grids' point counts).
    fluid_bound: usize,
    boundary_bound: usize,
}

/// A per-particle (or per-sample) array checked once against the indices the lists hold
/// ([`NeighbourLists::fluid_view`], [`NeighbourLists::boundary_view`]), so that reading it at a
/// neighbour index needs no bounds check per pair in the solver loops.
#[derive(Clone, Copy, Debug)]
pub struct ByNeighbour<'a, T>(&'a [T]);

/// The one place a [`ByNeighbour`] is made: `values` must cover every index below `bound`.
#[inline]
fn checked_view<'a, T>(values: &'a [T], bound: usize, what: &str) -> ByNeighbour<'a, T> {
    assert!(
        values.len() >= bound,
        "{what} array of {} for lists indexing {bound}",
        values.len()
    );
    ByNeighbour(values)
}

impl<T: Copy> ByNeighbour<'_, T> {
    /// The element at neighbour index `j`.
    #[inline(always)]
    pub fn get(&self, j: u32) -> T {
        debug_assert!((j as usize) < self.0.len());
        // SAFETY: a `ByNeighbour` is made only by `checked_view` (through
        // `NeighbourLists::{fluid,boundary}_view`), which checks that the slice is at least as long as the grid the lists' indices were
        // taken from, and the lists (private) hold only entries of that grid.
        unsafe { *self.0.get_unchecked(j as usize) }
    }
}

impl NeighbourLists {
    /// Number of particles the lists were built for.
    pub fn len(&self) -> usize {
        self.len
    }

    /// `values` indexed by the lists' fluid neighbour indices without a check per pair.
    /// Panics if `values` is shorter than the fluid grid the lists were built from.
    #[inline]
    pub fn fluid_view<'a, T>(&self, values: &'a [T]) -> ByNeighbour<'a, T> {
        checked_view(values, self.fluid_bound, "fluid")
    }

    /// `values` indexed by the lists' boundary indices without a check per pair.
    /// Panics if `values` is shorter than the boundary grid the lists were built from.
    #[inline]
    pub fn boundary_view<'a, T>(&self, values: &'a [T]) -> ByNeighbour<'a, T> {
        checked_view(values, self.boundary_bound, "boundary")
    }

    /// Whether the lists hold no particle.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Rebuilds the lists of `fluid` positions against the fluid grid and the boundary grid. Parallel over chunks; buffers are reused.
    pub fn build(
        &mut self,
        fluid: &[Vec3],
        fluid_grid: &Grid,
        boundary_grid: Option<&Grid>,
        kernel: &CubicSpline,
        periodic: &Periodic,
    ) {
        let n = fluid.len();
        let nchunks = n.div_ceil(CHUNK);
        self.chunks.resize_with(nchunks, Chunk::default);
        self.len = n;
        self.generation += 1;
        self.fluid_bound = fluid_grid.point_count();
        self.boundary_bound = boundary_grid.map_or(0, Grid::point_count);
        let h2 = kernel.support() * kernel.support();
        debug_assert!(boundary_grid.is_none_or(|b| b.same_layout(fluid_grid)));
        self.chunks
            .par_iter_mut()
            .enumerate()
            .for_each(|(ci, chunk)| {
                let start = ci * CHUNK;
                let end = (start + CHUNK).min(n);
                chunk.start = start;
                chunk.fluid_offset.clear();
                chunk.fluid.clear();
                chunk.fluid_w.clear();
                chunk.fluid_g.clear();
                chunk.boundary_offset.clear();
                chunk.boundary.clear();
                chunk.boundary_w.clear();
                chunk.boundary_g.clear();
                chunk.fluid_offset.push(0);
                chunk.boundary_offset.push(0);
                let mut rows = [(0u32, 0u32); MAX_ROWS];
                for i in start..end {
                    let xi = fluid[i];
                    let c = &mut *chunk;
                    let stencil = fluid_grid.stencil_rows(xi, &mut rows)
                        .map(|k| &rows[..k]);
                    let (cand, r2) = (&mut c.cand, &mut c.cand_r2);
                    let mut collect =
                        |grid: &Grid, skip: u32, out: (&mut Vec<u32>, &mut Vec<f32>, &mut Vec<f32>)| {
                            let m = gather(
                                grid,
                                stencil,
                                xi,
                                (skip, h2),
                                periodic,
                                (&mut *cand, &mut *r2),
                            );
                            append(kernel, &cand[..m], &r2[..m], out.0, out.1, out.2);
                        };
                    collect(
                        fluid_grid,
                        i as u32,
                        (&mut c.fluid, &mut c.fluid_w, &mut c.fluid_g),
                    );
                    c.fluid_offset.push(c.fluid.len() as u32);
                    if let Some(bg) = boundary_grid {
                        collect(
                            bg,
                            u32::MAX,
                            (&mut c.boundary, &mut c.boundary_w, &mut c.boundary_g),
                        );
                    }
                    c.boundary_offset.push(c.boundary.len() as u32);
                }
            });
    }

    /// `f(i, neighbours of i)` for every particle, in parallel.
    pub fn par_for_each(&self, f: impl Fn(usize, Neighbours<'_>) + Sync) {
        self.chunks.par_iter().for_each(|c| {
            let n = c.fluid_offset.len() - 1;
            for l in 0..n {
                f(c.start + l, c.get(l));
            }
        });
    }

    /// `out[i] = f(i, neighbours of i)` for every particle, in parallel.
    pub fn par_map<T: Send>(&self, out: &mut [T], f: impl Fn(usize, Neighbours<'_>) -> T + Sync) {
        debug_assert_eq!(out.len(), self.len);
        self.chunks
            .par_iter()
            .zip(out.par_chunks_mut(CHUNK))
            .for_each(|(c, o)| {
                for (l, slot) in o.iter_mut().enumerate() {
                    *slot = f(c.start + l, c.get(l));
                }
            });
    }

    /// Like [`Self::par_map`] with two outputs.
    pub fn par_map2<A: Send, B: Send>(
        &self,
        a: &mut [A],
        b: &mut [B],
        f: impl Fn(usize, Neighbours<'_>) -> (A, B) + Sync,
    ) {
        self.chunks
            .par_iter()
            .zip(a.par_chunks_mut(CHUNK).zip(b.par_chunks_mut(CHUNK)))
            .for_each(|(c, (oa, ob))| {
                for (l, (sa, sb)) in oa.iter_mut().zip(ob.iter_mut()).enumerate() {
                    (*sa, *sb) = f(c.start + l, c.get(l));
                }
            });
    }

    /// Like [`Self::par_map`] with three outputs.
    pub fn par_map3<A: Send, B: Send, C: Send>(
        &self,
        out: (&mut [A], &mut [B], &mut [C]),
        f: impl Fn(usize, Neighbours<'_>) -> (A, B, C) + Sync,
    ) {
        let (a, b, c) = out;
        self.chunks
            .par_iter()
            .zip(a.par_chunks_mut(CHUNK).zip(b.par_chunks_mut(CHUNK)))
            .zip(c.par_chunks_mut(CHUNK))
            .for_each(|((ch, (oa, ob)), oc)| {
                for (l, ((sa, sb), sc)) in oa.iter_mut().zip(ob.iter_mut()).zip(oc).enumerate() {
                    (*sa, *sb, *sc) = f(ch.start + l, ch.get(l));
                }
            });
    }

    /// Like [`Self::par_map2`], where `f` also writes one value per fluid neighbour (in list
    /// order) to its slice of `pairs`: coefficients computed once and read by every
    /// iteration of a solve ([`Self::par_map_with_pairs_sum`]).
    pub fn par_map2_pairs<A: Send, B: Send>(
        &self,
        a: &mut [A],
        b: &mut [B],
        pairs: &mut PairValues,
        f: impl Fn(usize, Neighbours<'_>, &mut [f32]) -> (A, B) + Sync,
    ) {
        pairs.chunks.resize_with(self.chunks.len(), Vec::new);
        self.chunks
            .par_iter()
            .zip(pairs.chunks.par_iter_mut())
            .zip(a.par_chunks_mut(CHUNK).zip(b.par_chunks_mut(CHUNK)))
            .for_each(|((c, pv), (oa, ob))| {
                pv.resize(c.fluid.len(), 0.0);
                for (l, (sa, sb)) in oa.iter_mut().zip(ob.iter_mut()).enumerate() {
                    let (s, e) = (c.fluid_offset[l] as usize, c.fluid_offset[l + 1] as usize);
                    (*sa, *sb) = f(c.start + l, c.get(l), &mut pv[s..e]);
                }
            });
        pairs.for_lists = Some(self.generation);
    }

    /// Like [`Self::par_map`], with each particle's slice of `pairs` (filled by
    /// [`Self::par_map2_pairs`] from these lists), also returning the sum (f64) of the second
    /// value `f` gives per particle (a dot product fused into the pass that makes its terms).
    pub fn par_map_with_pairs_sum<T: Send>(
        &self,
        out: &mut [T],
        pairs: &PairValues,
        f: impl Fn(usize, Neighbours<'_>, &[f32]) -> (T, f64) + Sync,
    ) -> f64 {
        assert_eq!(
            pairs.for_lists,
            Some(self.generation),
            "pair values of other neighbour lists"
        );
        ordered_sum(
            self.chunks
                .par_iter()
                .zip(pairs.chunks.par_iter())
                .zip(out.par_chunks_mut(CHUNK))
                .map(|((c, pv), o)| {
                    let mut sum = 0.0f64;
                    for (l, slot) in o.iter_mut().enumerate() {
                        let (s, e) = (c.fluid_offset[l] as usize, c.fluid_offset[l + 1] as usize);
                        let (t, x) = f(c.start + l, c.get(l), &pv[s..e]);
                        *slot = t;
                        sum += x;
                    }
                    sum
                }),
        )
    }

    /// Like [`Self::par_map`] with four outputs.
    pub fn par_map4<A: Send, B: Send, C: Send, D: Send>(
        &self,
        out: (&mut [A], &mut [B], &mut [C], &mut [D]),
        f: impl Fn(usize, Neighbours<'_>) -> (A, B, C, D) + Sync,
    ) {
        let (a, b, c, d) = out;
        self.chunks
            .par_iter()
            .zip(a.par_chunks_mut(CHUNK).zip(b.par_chunks_mut(CHUNK)))
            .zip(c.par_chunks_mut(CHUNK).zip(d.par_chunks_mut(CHUNK)))
            .for_each(|((ch, (oa, ob)), (oc, od))| {
                let slots = oa.iter_mut().zip(ob.iter_mut()).zip(oc.iter_mut().zip(od));
                for (l, ((sa, sb), (sc, sd))) in slots.enumerate() {
                    (*sa, *sb, *sc, *sd) = f(ch.start + l, ch.get(l));
                }
            });
    }

    /// Like [`Self::par_map_stats`] with two outputs.
    pub fn par_map2_stats<A: Send, B: Send>(
        &self,
        a: &mut [A],
        b: &mut [B],
        f: impl Fn(usize, Neighbours<'_>) -> (A, B, f32) + Sync,
    ) -> (f64, f32) {
        ordered_sum_max(
            self.chunks
                .par_iter()
                .zip(a.par_chunks_mut(CHUNK).zip(b.par_chunks_mut(CHUNK)))
                .map(|(c, (oa, ob))| {
                    let (mut sum, mut max) = (0.0f64, 0.0f32);
                    for (l, (sa, sb)) in oa.iter_mut().zip(ob.iter_mut()).enumerate() {
                        let (x, y, e) = f(c.start + l, c.get(l));
                        (*sa, *sb) = (x, y);
                        sum += e as f64;
                        max = max.max(e);
                    }
                    (sum, max)
                }),
        )
    }

    /// Like [`Self::par_map`], where `f` also returns a value whose sum (f64) and maximum
    /// over all particles are returned (error norms of the solvers).
    pub fn par_map_stats<T: Send>(
        &self,
        out: &mut [T],
        f: impl Fn(usize, Neighbours<'_>) -> (T, f32) + Sync,
    ) -> (f64, f32) {
        ordered_sum_max(
            self.chunks
                .par_iter()
                .zip(out.par_chunks_mut(CHUNK))
                .map(|(c, o)| {
                    let (mut sum, mut max) = (0.0f64, 0.0f32);
                    for (l, slot) in o.iter_mut().enumerate() {
                        let (t, e) = f(c.start + l, c.get(l));
                        *slot = t;
                        sum += e as f64;
                        max = max.max(e);
                    }
                    (sum, max)
                }),
        )
    }

    /// Number of chunks (of [`CHUNK`] particles).
    pub fn chunk_count(&self) -> usize {
        self.chunks.len()
    }

    /// Calls `f(i, neighbours of i, acc)` for every particle, in parallel, where `acc` is the
    /// particle's chunk's own `stride` elements of `acc_all` (`chunk_count() × stride` long):
    /// per-chunk sums without locks.
    pub fn par_accumulate<T: Send>(
        &self,
        acc_all: &mut [T],
        stride: usize,
        f: impl Fn(usize, Neighbours<'_>, &mut [T]) + Sync,
    ) {
        debug_assert_eq!(acc_all.len(), self.chunks.len() * stride);
        self.chunks
            .par_iter()
            .zip(acc_all.par_chunks_mut(stride))
            .for_each(|(c, acc)| {
                let n = c.fluid_offset.len() - 1;
                for l in 0..n {
                    f(c.start + l, c.get(l), acc);
                }
            });
    }

    /// [`Self::par_accumulate`] with each particle's slice of `pairs` (filled by
    /// [`Self::par_map2_pairs`] from these lists).
    pub fn par_accumulate_with_pairs<T: Send>(
        &self,
        acc_all: &mut [T],
        stride: usize,
        pairs: &PairValues,
        f: impl Fn(usize, Neighbours<'_>, &[f32], &mut [T]) + Sync,
    ) {
        assert_eq!(
            pairs.for_lists,
            Some(self.generation),
            "pair values of other neighbour lists"
        );
        debug_assert_eq!(acc_all.len(), self.chunks.len() * stride);
        self.chunks
            .par_iter()
            .zip(pairs.chunks.par_iter())
            .zip(acc_all.par_chunks_mut(stride))
            .for_each(|((c, pv), acc)| {
                let n = c.fluid_offset.len() - 1;
                for l in 0..n {
                    let (s, e) = (c.fluid_offset[l] as usize, c.fluid_offset[l + 1] as usize);
                    f(c.start + l, c.get(l), &pv[s..e], acc);
                }
            });
    }

    /// Neighbours of particle `i` (sequential access, for tests and diagnostics).
    pub fn of(&self, i: usize) -> Neighbours<'_> {
        self.chunks[i / CHUNK].get(i % CHUNK)
    }
}

impl Chunk {
    #[inline(always)]
    fn get(&self, l: usize) -> Neighbours<'_> {
        let (fs, fe) = (
            self.fluid_offset[l] as usize,
            self.fluid_offset[l + 1] as usize,
        );
        let (bs, be) = (
            self.boundary_offset[l] as usize,
            self.boundary_offset[l + 1] as usize,
        );
        Neighbours {
            fluid: &self.fluid[fs..fe],
            fluid_w: &self.fluid_w[fs..fe],
            fluid_g: &self.fluid_g[fs..fe],
            boundary: &self.boundary[bs..be],
            boundary_w: &self.boundary_w[bs..be],
            boundary_g: &self.boundary_g[bs..be],
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Grid neighbours equal brute-force neighbours, with and without periodic axes.
    #[test]
    fn grid_matches_brute_force() {
        for periodic in [[false; 3], [true, false, true]] {
            let domain = Domain {
                min: Vec3::ZERO,
                max: Vec3::new(1.0, 0.8, 0.5),
                periodic,
            };
            let h = 0.11;
            let kernel = CubicSpline::new(h);
            let per = Periodic::new(&domain);
            let mut seed = 12345u64;
            let mut rnd = || {
                seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
                (seed >> 33) as f32 / (1u64 << 31) as f32
            };
            let pts: Vec<Vec3> = (0..700)
                .map(|_| Vec3::new(rnd(), rnd() * 0.8, rnd() * 0.5))
                .collect();
            let mut grid = Grid::new(&domain, h);
            grid.build(&pts);
            let mut lists = NeighbourLists::default();
            lists.build(&pts, &grid, None, &kernel, &per);
            for i in 0..pts.len() {
                let mut brute: Vec<u32> = (0..pts.len() as u32)
                    .filter(|&j| j as usize != i && per.delta(pts[i], pts[j as usize]).length() < h)
                    .collect();
                let mut got = lists.of(i).fluid.to_vec();
                brute.sort();
                got.sort();
                assert_eq!(brute, got, "particle {i}, periodic {periodic:?}");
            }
        }
    }

    /// One grid rebuilt from point sets that move, grow, shrink and leave (the range-limited
    /// rewrite of the cell starts) gives the same cells as a grid built once from each.
    #[test]
    fn rebuilt_grid_matches_a_fresh_one() {
        let domain = Domain {
            min: Vec3::ZERO,
            max: Vec3::new(3.0, 2.0, 2.5),
            periodic: [false; 3],
        };
        let h = 0.1;
        let mut seed = 99u64;
        let mut rnd = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
            (seed >> 33) as f32 / (1u64 << 31) as f32
        };
        // A clump at several places and sizes, an empty set, points outside the domain.
        let sets: Vec<Vec<Vec3>> = [
            (Vec3::new(0.5, 0.5, 0.5), 300),
            (Vec3::new(2.2, 1.4, 1.9), 500),
            (Vec3::new(1.0, 0.2, 0.3), 40),
            (Vec3::ZERO, 0),
            (Vec3::new(1.5, 1.0, 1.2), 200),
            (Vec3::new(9.0, 9.0, 9.0), 50),
            (Vec3::new(0.1, 1.8, 2.3), 120),
        ]
        .iter()
        .map(|&(c, n)| {
            (0..n)
                .map(|_| c + Vec3::new(rnd(), rnd(), rnd()) * 0.4)
                .collect()
        })
        .collect();
        let mut reused = Grid::new(&domain, h);
        for pts in &sets {
            reused.build(pts);
            let mut fresh = Grid::new(&domain, h);
            fresh.build(pts);
            assert_eq!(reused.cell_start, fresh.cell_start);
            assert_eq!(reused.entries, fresh.entries);
            // And both are the plain definition: start(c) = points in cells below c.
            let mut below = vec![0u32; reused.cell_start.len()];
            for &c in reused.cell_of.iter().filter(|&&c| c != OUTSIDE) {
                for b in &mut below[c as usize + 1..] {
                    *b += 1;
                }
            }
            assert_eq!(reused.cell_start, below);
        }
    }

    /// The SSE and the AVX-512 row tests keep the same candidates in the same order, with
    /// the same squared distances, for every row length up to 40 (both block tails).
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn row_tests_agree() {
        let mut seed = 777u64;
        let mut rnd = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
            (seed >> 33) as f32 / (1u64 << 31) as f32
        };
        let xi = Vec3::new(0.5, 0.5, 0.5);
        let h2 = 0.3f32 * 0.3;
        let mut kept_any = 0;
        for len in 0..41usize {
            let index: Vec<u32> = (0..len as u32).map(|k| 3 * k + 1).collect();
            let (x, y, z): (Vec<f32>, Vec<f32>, Vec<f32>) =
                (0..len).map(|_| (rnd(), rnd(), rnd())).fold(
                    (vec![], vec![], vec![]),
                    |(mut a, mut b, mut c), (p, q, r)| {
                        a.push(p);
                        b.push(q);
                        c.push(r);
                        (a, b, c)
                    },
                );
            let row = Row {
                index: &index,
                x: &x,
                y: &y,
                z: &z,
            };
            let skip = if len > 2 { index[2] } else { u32::MAX };
            let (mut j1, mut r1) = (vec![0u32; len], vec![0f32; len]);
            let m1 = gather_open_sse(row, xi, h2, skip, &mut j1, &mut r1);
            kept_any += m1;
            if std::arch::is_x86_feature_detected!("avx512f") {
                let (mut j2, mut r2) = (vec![0u32; len], vec![0f32; len]);
                // SAFETY: AVX-512F detected.
                let m2 = unsafe { gather_open_avx512(row, xi, h2, skip, &mut j2, &mut r2) };
                assert_eq!(
                    (&j1[..m1], &r1[..m1]),
                    (&j2[..m2], &r2[..m2]),
                    "row of {len}"
                );
            }
            // Against the plain definition.
            let want: Vec<u32> = (0..len)
                .filter(|&k| {
                    let d = xi - Vec3::new(x[k], y[k], z[k]);
                    (d.x * d.x + d.y * d.y) + d.z * d.z < h2 && index[k] != skip
                })
                .map(|k| index[k])
                .collect();
            assert_eq!(&j1[..m1], &want[..], "row of {len}");
        }
        assert!(kept_any > 50, "the rows kept {kept_any} candidates");
    }
}
