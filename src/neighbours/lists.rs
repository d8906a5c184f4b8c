//! Neighbour lists in CSR form per chunk of particles, built once per step, and the parallel
//! maps over them that every pass and solver iteration use.

use super::*;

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
        boundary_grids: &[&Grid],
        kernel: &Kernel,
        periodic: &Periodic,
    ) {
        let n = fluid.len();
        let nchunks = n.div_ceil(CHUNK);
        self.chunks.resize_with(nchunks, Chunk::default);
        self.len = n;
        self.generation += 1;
        self.fluid_bound = fluid_grid.point_count();
        self.boundary_bound = boundary_grids
            .iter()
            .map(|g| g.point_count())
            .max()
            .unwrap_or(0);
        let h2 = kernel.support() * kernel.support();
        debug_assert!(boundary_grids.iter().all(|b| b.same_layout(fluid_grid)));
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
                for (i, &xi) in (start..end).zip(&fluid[start..end]) {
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
                    for bg in boundary_grids.iter().filter(|g| !g.is_empty()) {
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
