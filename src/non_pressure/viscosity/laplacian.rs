use bevy::math::{Mat3, Vec3};

use crate::boundary::BoundarySamples;
use crate::density::{FluidView, StepView};

/// The correction factor of a pair's Morris coefficient, xᵀC̄x/|x|² with C̄ the pair's
/// correction tensor (½(Cᵢ + Cⱼ) for two fluid particles, Cᵢ for a wall sample); 1 without a
/// correction.
#[inline(always)]
pub(super) fn pair_factor(c: Mat3, d: Vec3) -> f32 {
    d.dot(c * d) / d.length_squared()
}

/// Per-particle tensor Cᵢ that makes Morris's Laplacian exact for quadratic fields
/// ([`crate::ViscousLaplacian::TensorCorrected`]).
///
/// For a field of Hessian H and a uniform ν, Morris et al.'s (1997) pairwise viscous term
/// −Σⱼ cᵢⱼ(vᵢ − vⱼ) ([`super::fluid_coefficient`]) gives ν Σⱼ φⱼ |xᵢⱼ|²(xᵢⱼᵀHxᵢⱼ) (the first-order
/// terms cancel in a full neighbourhood), φⱼ = Vⱼ|W′(rᵢⱼ)/rᵢⱼ|/(rᵢⱼ² + η²): its factor on H is
/// the fourth moment Σⱼ φⱼ x⊗x⊗x⊗x of the neighbourhood (contracted once), which on the
/// particle lattice (h = 2Δ) is not isotropic and changes as layers slide past each other in a shear flow (the sum's factor on ∇²
/// reads 0.9916 on the aligned lattice and 0.9769 with a layer shifted by half a spacing,
/// `docs/quiet_rest.md`). Scaling each pair by xᵀCx/|x|² with the symmetric Cᵢ solving
///
/// Σⱼ φⱼ (xᵢⱼᵀCᵢxᵢⱼ) xᵢⱼ ⊗ xᵢⱼ = I
///
/// (six unknowns, six equations: Σ φ q qᵀ c = (1,1,1,0,0,0) with q = (x², y², z², 2xy, 2yz, 2xz)
/// and c = (Cxx, Cyy, Czz, Cxy, Cyz, Cxz)) makes the sum ∇²v for every quadratic v, whatever
/// the arrangement. The moments run over fluid neighbours (volume m/ρⱼ) and wall samples
/// (V_k), as the Laplacian's sum does. Fluid pairs take ½(Cᵢ + Cⱼ), so a pair's terms stay
/// opposite and linear momentum is conserved; a rigid rotation stays an exact steady state
/// (its pair terms vanish for any coefficient).
///
/// Where the neighbourhood is too sparse or one-sided for a correction (a free surface, a
/// corner, a lone particle), Cᵢ = I: Morris's form. The rule: the 6 × 6 system has a
/// Cholesky factor with pivots above 1e-9 of its largest diagonal entry, 2 < tr Cᵢ < 4.5 and
/// every diagonal entry of Cᵢ above 0.3 (a full neighbourhood gives tr Cᵢ ≈ 3; at a flat
/// free surface its fourth moment is about half, and tr Cᵢ ≈ 6).
pub fn laplacian_correction(
    step: StepView<'_>,
    fluid: FluidView<'_>,
    samples: &BoundarySamples,
    out: &mut [Mat3],
) {
    let StepView {
        lists,
        geo,
        rest_density,
        ..
    } = step;
    let x = fluid.x;
    let mass = rest_density * geo.fluid_volume;
    let h = geo.kernel.support();
    let eta2 = 0.01 * h * h;
    let (xj, rho_j) = (lists.fluid_view(x), lists.fluid_view(fluid.density));
    let (xk, volk) = (
        lists.boundary_view(&samples.position[..]),
        lists.boundary_view(&samples.volume[..]),
    );
    lists.par_map(out, |i, nb| {
        let xi = x[i];
        let mut moments = FourthMoments::default();
        for (&j, &g) in nb.fluid.iter().zip(nb.fluid_g) {
            let d = geo.periodic.delta(xi, xj.get(j));
            moments.add(d, -(mass / rho_j.get(j)) * g / (d.length_squared() + eta2));
        }
        for (&b, &g) in nb.boundary.iter().zip(nb.boundary_g) {
            let d = geo.periodic.delta(xi, xk.get(b));
            moments.add(d, -volk.get(b) * g / (d.length_squared() + eta2));
        }
        moments.correction().unwrap_or(Mat3::IDENTITY)
    });
}

/// Σ φ q qᵀ (upper triangle, row-major) of a neighbourhood, q = (x², y², z², 2xy, 2yz, 2xz).
#[derive(Default)]
struct FourthMoments([f32; 21]);

// Dense 6 × 6 algebra reads best with indices; the negated comparisons are meant to be true
// for NaN (a NaN moment or pivot keeps Morris's form).
#[allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]
impl FourthMoments {
    #[inline(always)]
    fn add(&mut self, d: Vec3, phi: f32) {
        let q = [
            d.x * d.x,
            d.y * d.y,
            d.z * d.z,
            2.0 * d.x * d.y,
            2.0 * d.y * d.z,
            2.0 * d.x * d.z,
        ];
        let mut k = 0;
        for r in 0..6 {
            let pr = phi * q[r];
            for c in r..6 {
                self.0[k] += pr * q[c];
                k += 1;
            }
        }
    }

    /// C solving Σ φ q qᵀ c = (1,1,1,0,0,0) (Cholesky in f64), or `None` where the rule of
    /// [`laplacian_correction`] keeps Morris's form.
    fn correction(&self) -> Option<Mat3> {
        let mut a = [[0.0f64; 6]; 6];
        let mut k = 0;
        for r in 0..6 {
            for c in r..6 {
                a[r][c] = self.0[k] as f64;
                a[c][r] = a[r][c];
                k += 1;
            }
        }
        let largest = (0..6).map(|r| a[r][r]).fold(0.0f64, f64::max);
        if !(largest > 0.0) {
            return None;
        }
        // Lower Cholesky factor in place.
        for c in 0..6 {
            let mut pivot = a[c][c];
            for k in 0..c {
                pivot -= a[c][k] * a[c][k];
            }
            if !(pivot > 1e-9 * largest) {
                return None;
            }
            let pivot = pivot.sqrt();
            a[c][c] = pivot;
            for r in c + 1..6 {
                let mut s = a[r][c];
                for k in 0..c {
                    s -= a[r][k] * a[c][k];
                }
                a[r][c] = s / pivot;
            }
        }
        let mut y = [1.0f64, 1.0, 1.0, 0.0, 0.0, 0.0];
        for r in 0..6 {
            for k in 0..r {
                y[r] -= a[r][k] * y[k];
            }
            y[r] /= a[r][r];
        }
        for r in (0..6).rev() {
            for k in r + 1..6 {
                y[r] -= a[k][r] * y[k];
            }
            y[r] /= a[r][r];
        }
        let c = y.map(|v| v as f32);
        let trace = c[0] + c[1] + c[2];
        if !(trace > 2.0 && trace < 4.5) || c[..3].iter().any(|&v| !(v > 0.3)) {
            return None;
        }
        Some(Mat3::from_cols(
            Vec3::new(c[0], c[3], c[5]),
            Vec3::new(c[3], c[1], c[4]),
            Vec3::new(c[5], c[4], c[2]),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::Kernel;

    /// Neighbour offsets of a cubic lattice of spacing 1 within h = 2, with the `shift` added to
    /// the layers above and below (a layer sliding past another: y ≠ 0 rows move by y·shift).
    fn lattice(shift: f32) -> Vec<Vec3> {
        let mut out = Vec::new();
        for a in -3i32..=3 {
            for b in -3i32..=3 {
                for c in -3i32..=3 {
                    let d = Vec3::new(a as f32 + b as f32 * shift, b as f32, c as f32);
                    if d.length_squared() > 0.0 && d.length() < 2.0 {
                        out.push(d);
                    }
                }
            }
        }
        out
    }

    fn factor(offsets: &[Vec3], c: Mat3) -> Mat3 {
        // Σ φ (xᵀCx) x ⊗ x with the kernel of h = 2, volume 1.
        let kernel = Kernel::cubic(2.0);
        let eta2 = 0.04;
        let mut m = Mat3::ZERO;
        for &d in offsets {
            let g = kernel.grad_scale(d.length());
            let phi = -g / (d.length_squared() + eta2);
            m += Mat3::from_cols(d * d.x, d * d.y, d * d.z) * (phi * d.dot(c * d));
        }
        m
    }

    fn moments(offsets: &[Vec3]) -> FourthMoments {
        let kernel = Kernel::cubic(2.0);
        let mut m = FourthMoments::default();
        for &d in offsets {
            let g = kernel.grad_scale(d.length());
            m.add(d, -g / (d.length_squared() + 0.04));
        }
        m
    }

    #[test]
    fn the_correction_makes_the_moment_the_identity_on_an_aligned_and_a_sliding_lattice() {
        for shift in [0.0, 0.25, 0.5] {
            let offsets = lattice(shift);
            let plain = factor(&offsets, Mat3::IDENTITY);
            let c = moments(&offsets)
                .correction()
                .expect("a full neighbourhood");
            let corrected = factor(&offsets, c);
            let err = (corrected - Mat3::IDENTITY).to_cols_array();
            assert!(
                err.iter().all(|e| e.abs() < 1e-4),
                "shift {shift}: Σφ(xᵀCx)xx = {corrected:?} (Morris: {plain:?})"
            );
            // Morris's own factor is off the identity by about 1-2 % (0.9916 aligned).
            assert!(
                (plain.x_axis.x - 1.0).abs() > 1e-3,
                "shift {shift}: Morris reads {plain:?}, nothing to correct"
            );
        }
    }

    #[test]
    fn a_half_neighbourhood_keeps_morris_form() {
        // A free surface: only the neighbours below.
        let offsets: Vec<Vec3> = lattice(0.0).into_iter().filter(|d| d.y <= 0.0).collect();
        assert!(moments(&offsets).correction().is_none());
        assert!(FourthMoments::default().correction().is_none());
    }
}
