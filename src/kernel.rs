//! Cubic B-spline kernel (the paper's Table 1 "B-spline function"), 3D.
//!
//! Support radius `h` = 2 × particle spacing. With q = r/h and σ = 8/(π h³):
//! W = σ(6q³ − 6q² + 1) for q ≤ ½, W = 2σ(1 − q)³ for ½ < q ≤ 1, 0 beyond
//! (the normalisation used by SPlisHSPlasH's `CubicKernel`).

use bevy::math::Vec3;

/// Cubic B-spline kernel with support radius `h` (m). Units: W in 1/m³, ∇W in 1/m⁴.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CubicSpline {
    h: f32,
    inv_h: f32,
    sigma: f32,
    grad_sigma: f32,
}

impl CubicSpline {
    /// Kernel of support radius `h` (m), `h > 0`.
    pub fn new(h: f32) -> Self {
        let pi = std::f32::consts::PI;
        Self {
            h,
            inv_h: 1.0 / h,
            sigma: 8.0 / (pi * h * h * h),
            grad_sigma: 48.0 / (pi * h * h * h),
        }
    }

    /// Support radius h (m).
    #[inline]
    pub fn support(&self) -> f32 {
        self.h
    }

    /// Offsets k·dx (k ∈ ℤ³, the origin included) of a cubic lattice of spacing `dx` (m)
    /// that lie inside the support, z outermost: the neighbourhood of a lattice particle.
    pub fn lattice_offsets(&self, dx: f32) -> impl Iterator<Item = Vec3> {
        let (h, r) = (self.h, (self.h / dx).ceil() as i32);
        (-r..=r).flat_map(move |z| {
            (-r..=r).flat_map(move |y| {
                (-r..=r)
                    .map(move |x| Vec3::new(x as f32, y as f32, z as f32) * dx)
                    .filter(move |d| d.length() < h)
            })
        })
    }

    /// W(r) for a distance `r` ≥ 0 (1/m³).
    #[inline]
    pub fn w(&self, r: f32) -> f32 {
        let q = r * self.inv_h;
        if q <= 0.5 {
            self.sigma * (6.0 * q * q * (q - 1.0) + 1.0)
        } else if q <= 1.0 {
            let t = 1.0 - q;
            self.sigma * 2.0 * t * t * t
        } else {
            0.0
        }
    }

    /// W(0), the self contribution (1/m³).
    #[inline]
    pub fn w_zero(&self) -> f32 {
        self.sigma
    }

    /// The scalar g(r) = W′(r)/r such that ∇ᵢW(xᵢ − xⱼ) = g · (xᵢ − xⱼ) (1/m⁵).
    /// Zero at r = 0 and beyond the support.
    #[inline]
    pub fn grad_scale(&self, r: f32) -> f32 {
        let q = r * self.inv_h;
        if r <= 1.0e-9 * self.h || q > 1.0 {
            0.0
        } else if q <= 0.5 {
            // dW/dr = grad_sigma/h · q(3q − 2)
            self.grad_sigma * self.inv_h * q * (3.0 * q - 2.0) / r
        } else {
            let t = 1.0 - q;
            -self.grad_sigma * self.inv_h * t * t / r
        }
    }

    /// W(r) for 0 ≤ r < h from r², without branches so that a loop over many pairs vectorises
    /// (the neighbour-list build). Same value as [`Self::w`].
    #[inline(always)]
    pub fn w_inside(&self, r2: f32) -> f32 {
        let q = r2.sqrt() * self.inv_h;
        let t = 1.0 - q;
        let near = 6.0 * q * q * (q - 1.0) + 1.0;
        let far = 2.0 * t * t * t;
        self.sigma * if q <= 0.5 { near } else { far }
    }

    /// g(r) = W′(r)/r for 0 ≤ r < h from r², without branches (see [`Self::w_inside`]). Same
    /// value as [`Self::grad_scale`] except g(0) = −2σ′/h² (finite; g·xᵢⱼ is still 0 there).
    #[inline(always)]
    pub fn grad_scale_inside(&self, r2: f32) -> f32 {
        let r = r2.sqrt();
        let q = r * self.inv_h;
        let t = 1.0 - q;
        // For q ≤ ½: W′/r = σ′/h² · (3q − 2), no division by r.
        let near = self.grad_sigma * self.inv_h * self.inv_h * (3.0 * q - 2.0);
        let far = -self.grad_sigma * self.inv_h * t * t / r.max(1.0e-12);
        if q <= 0.5 { near } else { far }
    }

    /// ∇ᵢW(xᵢ − xⱼ) for the vector `xij` = xᵢ − xⱼ (1/m⁴).
    #[inline]
    pub fn grad(&self, xij: Vec3) -> Vec3 {
        xij * self.grad_scale(xij.length())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ∫W dV = 1 and ∇W is the derivative of W (checked on a fine radial quadrature).
    #[test]
    fn kernel_is_normalised_and_gradient_matches() {
        let k = CubicSpline::new(0.1);
        let n = 20_000;
        let dr = 0.1 / n as f64;
        let mut integral = 0.0f64;
        for s in 0..n {
            let r = (s as f64 + 0.5) * dr;
            integral += k.w(r as f32) as f64 * 4.0 * std::f64::consts::PI * r * r * dr;
        }
        assert!((integral - 1.0).abs() < 1e-4, "∫W = {integral}");
        for &r in &[0.01f32, 0.03, 0.05, 0.07, 0.09] {
            let eps = 1e-5;
            let fd = (k.w(r + eps) - k.w(r - eps)) / (2.0 * eps);
            let an = k.grad_scale(r) * r;
            assert!(
                (fd - an).abs() <= 1e-3 * an.abs().max(1.0),
                "r={r}: {fd} vs {an}"
            );
        }
        assert_eq!(k.w(0.1001), 0.0);
        assert_eq!(k.grad(Vec3::ZERO), Vec3::ZERO);
    }

    /// The branchless pair evaluation equals W and W′/r inside the support.
    #[test]
    fn branchless_pair_matches() {
        let k = CubicSpline::new(0.1);
        for i in 1..1000 {
            let r = i as f32 * 1e-4;
            let (w, g) = (k.w_inside(r * r), k.grad_scale_inside(r * r));
            assert!((w - k.w(r)).abs() <= 1e-5 * k.w_zero(), "w at r={r}");
            let g0 = k.grad_scale(r);
            assert!(
                (g - g0).abs() <= 1e-4 * g0.abs().max(1.0),
                "g at r={r}: {g} vs {g0}"
            );
        }
        let (w0, g0) = (k.w_inside(0.0), k.grad_scale_inside(0.0));
        assert_eq!(w0, k.w_zero());
        assert!(g0.is_finite());
    }
}
