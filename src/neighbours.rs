//! Neighbour search: a uniform grid of cell size ≥ h, z-order (Morton) re-sorting of the
//! particle arrays, and neighbour lists in CSR form built once per step and reused by every
//! pass and solver iteration.
//!
//! | piece | what it holds |
//! |---|---|
//! | [`Grid`] | counting-sorted particle indices per cell (`cell_start`, `entries`) |
//! | [`NeighbourLists`] | per chunk of particles: CSR offsets, neighbour indices and g = W′(r)/r |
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

/// Minimum-image difference for periodic axes.
#[derive(Clone, Copy, Debug)]
pub struct Periodic {
    any: bool,
    axis: [bool; 3],
    period: Vec3,
    inv_period: Vec3,
}

impl Periodic {
    pub fn new(domain: &Domain) -> Self {
        let period = domain.size();
        Self {
            any: domain.periodic.iter().any(|&p| p),
            axis: domain.periodic,
            period,
            inv_period: period.recip(),
        }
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

/// Grid cells per kernel support h (the stencil reaches this many cells each way). 2 (cells of
/// h/2, 125 cells, fewer candidates) measured no faster than 1 here, within run-to-run noise.
pub const CELLS_PER_SUPPORT: i32 = 1;

/// Uniform grid with counting-sorted entries. Points outside the grid are not entered.
#[derive(Clone, Debug, Default)]
pub struct Grid {
    origin: Vec3,
    inv_cell: Vec3,
    dims: UVec3,
    periodic: [bool; 3],
    /// `entries[cell_start[c]..cell_start[c + 1]]` are the points in cell `c`.
    cell_start: Vec<u32>,
    entries: Vec<u32>,
    /// Positions in `entries` order, so a cell row is read as one contiguous slice.
    sorted: Vec<Vec3>,
    cell_of: Vec<u32>,
}

const OUTSIDE: u32 = u32::MAX;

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
            inv_cell: cell.recip(),
            dims,
            periodic: domain.periodic,
            cell_start: vec![0; (dims.x * dims.y * dims.z) as usize + 1],
            entries: Vec::new(),
            sorted: Vec::new(),
            cell_of: Vec::new(),
        }
    }

    /// Integer cell coordinates of `p` (may be outside `dims`).
    #[inline(always)]
    fn coords(&self, p: Vec3) -> [i32; 3] {
        let c = ((p - self.origin) * self.inv_cell).floor();
        [c.x as i32, c.y as i32, c.z as i32]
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

    /// Counting sort of `points` into cells (sequential, O(n + cells)).
    pub fn build(&mut self, points: &[Vec3]) {
        self.cell_start.fill(0);
        self.cell_of.clear();
        for &p in points {
            let c = self.linear(self.coords(p)).unwrap_or(OUTSIDE);
            self.cell_of.push(c);
            if c != OUTSIDE {
                self.cell_start[c as usize + 1] += 1;
            }
        }
        for c in 1..self.cell_start.len() {
            self.cell_start[c] += self.cell_start[c - 1];
        }
        let total = *self.cell_start.last().unwrap() as usize;
        self.entries.clear();
        self.entries.resize(total, 0);
        self.sorted.clear();
        self.sorted.resize(total, Vec3::ZERO);
        // Fill using cell_start as a moving cursor, then shift it back.
        for (i, &c) in self.cell_of.iter().enumerate() {
            if c != OUTSIDE {
                let slot = &mut self.cell_start[c as usize];
                self.entries[*slot as usize] = i as u32;
                self.sorted[*slot as usize] = points[i];
                *slot += 1;
            }
        }
        for c in (1..self.cell_start.len()).rev() {
            self.cell_start[c] = self.cell_start[c - 1];
        }
        self.cell_start[0] = 0;
    }

    /// Calls `f(j, x_j)` for every entry in the cells within h of `p`'s cell. The cells of one
    /// (y, z) row are adjacent in the counting sort, so each row is one contiguous slice of
    /// indices and positions (one slice per row instead of one lookup per cell); rows that wrap around a
    /// periodic axis fall back to one slice per cell.
    #[inline]
    pub fn for_each_candidate(&self, p: Vec3, mut f: impl FnMut(u32, Vec3)) {
        const R: i32 = CELLS_PER_SUPPORT;
        const SPAN: usize = (2 * R + 1) as usize;
        let c = self.coords(p);
        let nx = self.dims.x as i32;
        let contiguous = if self.periodic[0] {
            nx >= 2 * R + 1 && c[0] >= R && c[0] <= nx - 1 - R
        } else {
            true
        };
        let ny = self.dims.y as i32;
        let nz = self.dims.z as i32;
        if !contiguous
            || (self.periodic[1] && ny < 2 * R + 1)
            || (self.periodic[2] && nz < 2 * R + 1)
        {
            self.for_each_near(p, f);
            return;
        }
        let (x0, x1) = ((c[0] - R).max(0), (c[0] + R).min(nx - 1));
        if x0 > x1 {
            return;
        }
        for kz in 0..SPAN as i32 {
            for ky in 0..SPAN as i32 {
                let (y, z) = (c[1] + ky - R, c[2] + kz - R);
                let (Some(a), Some(b)) = (self.linear([x0, y, z]), self.linear([x1, y, z])) else {
                    continue;
                };
                let (s, e) = (
                    self.cell_start[a as usize] as usize,
                    self.cell_start[b as usize + 1] as usize,
                );
                for (&j, &xj) in self.entries[s..e].iter().zip(&self.sorted[s..e]) {
                    f(j, xj);
                }
            }
        }
    }

    /// Calls `f(j, x_j)` for every entry in the cells within h of `p`'s cell, cell by cell
    /// (each cell once, also when a periodic axis has fewer cells than the stencil).
    #[inline]
    pub fn for_each_near(&self, p: Vec3, mut f: impl FnMut(u32, Vec3)) {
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
                        for (&j, &xj) in self.entries[s..e].iter().zip(&self.sorted[s..e]) {
                            f(j, xj);
                        }
                    }
                }
            }
        }
    }
}

/// Neighbours of one chunk of consecutive particles.
#[derive(Clone, Debug, Default)]
struct Chunk {
    start: usize,
    fluid_offset: Vec<u32>,
    fluid: Vec<u32>,
    fluid_g: Vec<f32>,
    boundary_offset: Vec<u32>,
    boundary: Vec<u32>,
    boundary_g: Vec<f32>,
}

/// The neighbours of one particle: fluid and boundary indices with g = W′(r)/r, so that
/// ∇ᵢWᵢⱼ = g·(xᵢ − xⱼ).
#[derive(Clone, Copy, Debug)]
pub struct Neighbours<'a> {
    pub fluid: &'a [u32],
    pub fluid_g: &'a [f32],
    pub boundary: &'a [u32],
    pub boundary_g: &'a [f32],
}

/// CSR neighbour lists of all fluid particles (within the support h, self excluded).
#[derive(Clone, Debug, Default)]
pub struct NeighbourLists {
    chunks: Vec<Chunk>,
    len: usize,
}

impl NeighbourLists {
    /// Number of particles the lists were built for.
    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Rebuilds the lists of `fluid` positions against the fluid grid and the boundary grid. Parallel over chunks; buffers are reused.
    #[allow(clippy::too_many_arguments)]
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
        let h2 = kernel.support() * kernel.support();
        self.chunks
            .par_iter_mut()
            .enumerate()
            .for_each(|(ci, chunk)| {
                let start = ci * CHUNK;
                let end = (start + CHUNK).min(n);
                chunk.start = start;
                chunk.fluid_offset.clear();
                chunk.fluid.clear();
                chunk.fluid_g.clear();
                chunk.boundary_offset.clear();
                chunk.boundary.clear();
                chunk.boundary_g.clear();
                chunk.fluid_offset.push(0);
                chunk.boundary_offset.push(0);
                for i in start..end {
                    let xi = fluid[i];
                    fluid_grid.for_each_candidate(xi, |j, xj| {
                        if j as usize != i {
                            let d = periodic.delta(xi, xj);
                            let r2 = d.length_squared();
                            if r2 < h2 {
                                chunk.fluid.push(j);
                                chunk.fluid_g.push(kernel.grad_scale(r2.sqrt()));
                            }
                        }
                    });
                    chunk.fluid_offset.push(chunk.fluid.len() as u32);
                    if let Some(bg) = boundary_grid {
                        bg.for_each_candidate(xi, |k, xk| {
                            let d = periodic.delta(xi, xk);
                            let r2 = d.length_squared();
                            if r2 < h2 {
                                chunk.boundary.push(k);
                                chunk.boundary_g.push(kernel.grad_scale(r2.sqrt()));
                            }
                        });
                    }
                    chunk.boundary_offset.push(chunk.boundary.len() as u32);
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

    /// Like [`Self::par_map`], where `f` also returns a value whose sum (f64) and maximum
    /// over all particles are returned (error norms of the solvers).
    pub fn par_map_stats<T: Send>(
        &self,
        out: &mut [T],
        f: impl Fn(usize, Neighbours<'_>) -> (T, f32) + Sync,
    ) -> (f64, f32) {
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
            })
            .reduce(|| (0.0, 0.0), |a, b| (a.0 + b.0, a.1.max(b.1)))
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
            fluid_g: &self.fluid_g[fs..fe],
            boundary: &self.boundary[bs..be],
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
}
