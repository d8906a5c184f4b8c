//! Two-level preconditioner of the implicit viscosity solve: M⁻¹ = D⁻¹ + P·A_c⁻¹·Pᵀ
//! (additive coarse correction, Jacobi on the fine level).
//!
//! The aggregates are runs of [`CoarseCorrection::size`] consecutive particles. The particles
//! are kept in z-order of their grid cells, so a run is a compact clump. P is the piecewise
//! constant prolongation (1 where particle i is in aggregate a). A_c = PᵀAP is summed from the
//! solve's pair coefficients and factored once per solve (dense Cholesky, f64).
//!
//! Jacobi alone needs O(L/Δ) iterations for a stiff fluid of extent L: the smooth velocity
//! modes of I + dt·L have eigenvalues near 1 + dt·ν·(π/L)². The coarse solve removes those
//! modes. Butter (ν up to 2000 m²/s) needed 60 Jacobi iterations per step.

use bevy::math::Vec3;
use rayon::prelude::*;

use crate::neighbours::{CHUNK, NeighbourLists, PairValues, ordered_sum};

/// Aggregates aimed at: the smallest aggregates whose count stays at or below this (the
/// factorisation is m³/6 multiply-adds once per solve, the coarse solve m² per iteration).
const MAX_AGGREGATES: usize = 96;

/// Most aggregates at all: an aggregate holds at most one chunk of [`CHUNK`] particles, so a
/// fluid of more than `MAX_CHUNKS` chunks (102 400 particles) is preconditioned by Jacobi
/// alone (the factorisation would cost more than the iterations it saves).
const MAX_CHUNKS: usize = 400;

/// The factored coarse operator and the per-iteration buffers (resized, never shrunk).
#[derive(Clone, Debug, Default)]
pub struct CoarseCorrection {
    /// Particles per aggregate (a divisor of [`CHUNK`], so that no aggregate spans two
    /// chunks of the neighbour lists).
    size: usize,
    /// Aggregates, padded to whole chunks (padding rows are identity).
    m: usize,
    /// Row-major m×m: A_c, then its lower Cholesky factor in place.
    matrix: Vec<f64>,
    /// Pᵀr per aggregate, then the coarse solution A_c⁻¹Pᵀr.
    coarse: Vec<[f64; 3]>,
    /// The coarse solution as f32, read per particle.
    solution: Vec<Vec3>,
}

impl CoarseCorrection {
    /// Particles per aggregate of the last [`Self::factor`].
    pub fn size(&self) -> usize {
        self.size
    }

    /// Builds A_c = PᵀAP from the solve's matrix A = D − dt·C, where D is `diagonal` and C
    /// holds the fluid pair coefficients `pairs`, and factors it. Returns false, and the solve
    /// uses Jacobi alone, if the fluid has more than `MAX_CHUNKS` (400) chunks or A_c is not
    /// numerically positive definite.
    pub fn factor(
        &mut self,
        lists: &NeighbourLists,
        pairs: &PairValues,
        diagonal: &[f32],
        dt: f32,
    ) -> bool {
        let n = diagonal.len();
        let chunks = lists.chunk_count();
        if chunks > MAX_CHUNKS || chunks == 0 {
            return false;
        }
        // The smallest aggregates (the best coarse space) whose count stays in bounds.
        let mut size = 16;
        while size < CHUNK && chunks * (CHUNK / size) > MAX_AGGREGATES {
            size *= 2;
        }
        let per_chunk = CHUNK / size;
        let m = chunks * per_chunk;
        self.size = size;
        self.m = m;
        self.matrix.clear();
        self.matrix.resize(m * m, 0.0);
        self.coarse.resize(m, [0.0; 3]);
        self.solution.resize(m, Vec3::ZERO);
        let dt = dt as f64;
        lists.par_accumulate_with_pairs(
            &mut self.matrix,
            per_chunk * m,
            pairs,
            |i, nb, cs, rows| {
                let row = &mut rows[(i % CHUNK) / size * m..][..m];
                row[i / size] += diagonal[i] as f64;
                for (&j, &c) in nb.fluid.iter().zip(cs) {
                    row[j as usize / size] -= dt * c as f64;
                }
            },
        );
        for a in n.div_ceil(size)..m {
            self.matrix[a * m + a] = 1.0;
        }
        cholesky(&mut self.matrix, m)
    }

    /// z = D⁻¹r + P·A_c⁻¹·Pᵀr, returning r·z (f64). `restricted` must hold Pᵀr, as summed
    /// by [`Self::restrict_into`] or the caller's fused pass.
    pub fn apply(&mut self, r: &[Vec3], diagonal: &[f32], z: &mut [Vec3]) -> f64 {
        let m = self.m;
        solve(&self.matrix, m, &mut self.coarse);
        for (y, c) in self.solution.iter_mut().zip(&self.coarse) {
            *y = Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32);
        }
        let size = self.size;
        ordered_sum(
            z.par_chunks_mut(size)
                .zip(r.par_chunks(size).zip(diagonal.par_chunks(size)))
                .zip(self.solution.par_iter())
                .with_min_len(CHUNK / size)
                .map(|((z, (r, d)), &y)| {
                    let mut rz = 0.0f64;
                    for ((z, r), d) in z.iter_mut().zip(r).zip(d) {
                        *z = *r / *d + y;
                        rz += r.dot(*z) as f64;
                    }
                    rz
                }),
        )
    }

    /// Pᵀr into the coarse buffer (padding aggregates zero).
    pub fn restrict_into(&mut self, r: &[Vec3]) {
        let size = self.size;
        let (live, padding) = self.coarse.split_at_mut(r.len().div_ceil(size));
        padding.fill([0.0; 3]);
        live.par_iter_mut()
            .zip(r.par_chunks(size))
            .for_each(|(c, r)| *c = sum(r));
    }

    /// The coarse buffer, one entry per aggregate, for a pass that sums Pᵀr itself (the
    /// entries of padding aggregates stay zero).
    pub fn restricted_mut(&mut self) -> &mut [[f64; 3]] {
        &mut self.coarse
    }
}

/// Σ r (f64, per component).
pub(super) fn sum(r: &[Vec3]) -> [f64; 3] {
    r.iter().fold([0.0; 3], |a, v| {
        [a[0] + v.x as f64, a[1] + v.y as f64, a[2] + v.z as f64]
    })
}

/// In-place Cholesky factorisation A = LLᵀ of the row-major m×m matrix `a` (lower triangle
/// read and overwritten). False if a pivot is not positive.
fn cholesky(a: &mut [f64], m: usize) -> bool {
    for j in 0..m {
        let row_j = &mut a[j * m..][..m];
        let d = row_j[j] - row_j[..j].iter().map(|v| v * v).sum::<f64>();
        if d.is_nan() || d <= 0.0 {
            return false;
        }
        row_j[j] = d.sqrt();
        let (upper, lower) = a.split_at_mut((j + 1) * m);
        let row_j = &upper[j * m..];
        let pivot = row_j[j];
        for row_i in lower.chunks_exact_mut(m) {
            let s: f64 = row_i[..j].iter().zip(&row_j[..j]).map(|(x, y)| x * y).sum();
            row_i[j] = (row_i[j] - s) / pivot;
        }
    }
    true
}

/// Solves LLᵀx = b in place for three right-hand sides (L from [`cholesky`]).
fn solve(l: &[f64], m: usize, b: &mut [[f64; 3]]) {
    for i in 0..m {
        let row = &l[i * m..][..i + 1];
        let mut s = b[i];
        for (k, &v) in row[..i].iter().enumerate() {
            for c in 0..3 {
                s[c] -= v * b[k][c];
            }
        }
        for c in &mut s {
            *c /= row[i];
        }
        b[i] = s;
    }
    for i in (0..m).rev() {
        let mut s = b[i];
        for k in i + 1..m {
            let v = l[k * m + i];
            for c in 0..3 {
                s[c] -= v * b[k][c];
            }
        }
        for c in &mut s {
            *c /= l[i * m + i];
        }
        b[i] = s;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_solves_a_known_system() {
        // A = [[4, 2, 0], [2, 5, 1], [0, 1, 3]], x = (1, -2, 3) per component.
        let mut a = vec![4.0, 2.0, 0.0, 2.0, 5.0, 1.0, 0.0, 1.0, 3.0];
        let x = [1.0, -2.0, 3.0];
        let a0 = a.clone();
        let mut b: Vec<[f64; 3]> = (0..3)
            .map(|i| {
                let v: f64 = (0..3).map(|k| a0[i * 3 + k] * x[k]).sum();
                [v, 2.0 * v, -v]
            })
            .collect();
        assert!(cholesky(&mut a, 3));
        solve(&a, 3, &mut b);
        for i in 0..3 {
            assert!((b[i][0] - x[i]).abs() < 1e-12, "{b:?}");
            assert!((b[i][1] - 2.0 * x[i]).abs() < 1e-12);
            assert!((b[i][2] + x[i]).abs() < 1e-12);
        }
        let mut not_pd = vec![1.0, 2.0, 2.0, 1.0];
        assert!(!cholesky(&mut not_pd, 2));
    }
}
