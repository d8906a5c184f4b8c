//! The smoothing kernel W of every SPH sum, 3D, with support radius h = 2 × particle spacing
//! (paper, Table 1). Two shapes ([`KernelShape`], chosen by [`crate::SphConfig::kernel`]),
//! with q = r/h:
//! - the paper's cubic B-spline, σ = 8/(π h³): W = σ(6q³ − 6q² + 1) for q ≤ ½,
//!   W = 2σ(1 − q)³ for ½ < q ≤ 1 (the normalisation of SPlisHSPlasH's `CubicKernel`);
//! - Wendland's C2 function (Wendland 1995; Dehnen & Aly 2012), σ = 21/(2π h³):
//!   W = σ(1 − q)⁴(1 + 4q) for q ≤ 1 (SPlisHSPlasH's `WendlandQuinticC2Kernel`).
//!
//! Both are 0 beyond h.

use bevy::math::Vec3;
use bevy::reflect::Reflect;

/// The shape of the smoothing kernel.
///
/// Why there are two: under pressure, the cubic lattice the fluid starts on is unstable with
/// the cubic B-spline at h = 2Δ. Neighbouring columns slide past each other (the wave
/// k = (0, π, π)/Δ): such a motion leaves every density unchanged to first order, so no
/// pressure resists it, and the pressure force's curvature term pushes it further. Its
/// stiffness is −0.136 κV/Δ⁵, so it grows at √(0.27 p/ρ0)/Δ under a pressure p. With
/// Wendland C2 at h = 2Δ every such wave has a positive stiffness, so the pressurised lattice
/// is a stable rest state (`docs/quiet_rest.md`, fifth session). Wendland C2's sums over the
/// lattice are less exact than the cubic spline's (`docs/quiet_rest.md`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Reflect)]
pub enum KernelShape {
    /// Cubic B-spline, the paper's kernel. Default. A particle of a full cubic lattice of
    /// spacing Δ reads Σⱼ Δ³Wᵢⱼ = 1.0000, so a particle's volume is Δ³.
    #[default]
    CubicSpline,
    /// Wendland C2. A particle of a full cubic lattice reads Σⱼ Δ³Wᵢⱼ = 1.034, so a particle's
    /// volume is 1/ΣⱼWᵢⱼ = 0.967 Δ³ ([`crate::SphConfig::particle_volume`]) and the lattice starts at
    /// the rest density.
    WendlandC2,
}

/// A smoothing kernel of one [`KernelShape`] with support radius `h` (m). Units: W in 1/m³,
/// ∇W in 1/m⁴.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Kernel {
    shape: KernelShape,
    h: f32,
    inv_h: f32,
    sigma: f32,
    grad_sigma: f32,
}

impl Kernel {
    /// Kernel of `shape` and support radius `h` (m), `h > 0`.
    pub fn new(shape: KernelShape, h: f32) -> Self {
        let pi = std::f32::consts::PI;
        // (π·h·h·h in this order: the cubic spline's values stay those of earlier releases.)
        let (sigma, grad_sigma) = match shape {
            KernelShape::CubicSpline => (8.0 / (pi * h * h * h), 48.0 / (pi * h * h * h)),
            // W′/r = −20σ(1 − q)³/h².
            KernelShape::WendlandC2 => {
                let sigma = 21.0 / (2.0 * pi * h * h * h);
                (sigma, 20.0 * sigma)
            }
        };
        Self {
            shape,
            h,
            inv_h: 1.0 / h,
            sigma,
            grad_sigma,
        }
    }

    /// The cubic B-spline of support radius `h` (m).
    pub fn cubic(h: f32) -> Self {
        Self::new(KernelShape::CubicSpline, h)
    }

    /// The kernel's shape.
    #[inline]
    pub fn shape(&self) -> KernelShape {
        self.shape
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

    /// Rest volume of a fluid particle on the cubic lattice of spacing `dx` (m³): Δ³ for the
    /// cubic B-spline (its lattice sum is 1 within 1e-4), 1/Σⱼ W over the full lattice for
    /// Wendland C2, so that a particle with a full neighbourhood reads the rest density.
    pub fn particle_volume(&self, dx: f32) -> f32 {
        match self.shape {
            KernelShape::CubicSpline => dx.powi(3),
            KernelShape::WendlandC2 => self.lattice_volume(dx),
        }
    }

    /// The symmetric pressure force's gradient moment on the cubic lattice of spacing `dx`:
    /// c = −Σⱼ V (W′(r)/r) y², V the rest volume [`Self::particle_volume`]. The force
    /// −Σⱼ V(κᵢ + κⱼ)∇Wᵢⱼ of a linear κ is c times its gradient there (1 is exact): 1.020 for
    /// the cubic B-spline and 0.950 for Wendland C2 at h = 2Δ.
    pub fn lattice_gradient_moment(&self, dx: f32) -> f32 {
        let volume = self.particle_volume(dx) as f64;
        let sum: f64 = self
            .lattice_offsets(dx)
            .map(|d| -(self.grad_scale(d.length()) as f64) * (d.y as f64).powi(2))
            .sum();
        (volume * sum) as f32
    }

    /// 1/Σ_k W over the cubic lattice of spacing `dx` around a point of it, self included
    /// (m³): eq. 14's volume of a sample inside a full lattice.
    pub fn lattice_volume(&self, dx: f32) -> f32 {
        let sum: f64 = self
            .lattice_offsets(dx)
            .map(|d| self.w(d.length()) as f64)
            .sum();
        (1.0 / sum) as f32
    }

    /// W(r) for a distance `r` ≥ 0 (1/m³).
    #[inline]
    pub fn w(&self, r: f32) -> f32 {
        let q = r * self.inv_h;
        match self.shape {
            KernelShape::CubicSpline => {
                if q <= 0.5 {
                    self.sigma * (6.0 * q * q * (q - 1.0) + 1.0)
                } else if q <= 1.0 {
                    let t = 1.0 - q;
                    self.sigma * 2.0 * t * t * t
                } else {
                    0.0
                }
            }
            KernelShape::WendlandC2 => {
                if q < 1.0 {
                    self.wendland_w(q)
                } else {
                    0.0
                }
            }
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
            return 0.0;
        }
        match self.shape {
            KernelShape::CubicSpline => {
                if q <= 0.5 {
                    // dW/dr = grad_sigma/h · q(3q − 2)
                    self.grad_sigma * self.inv_h * q * (3.0 * q - 2.0) / r
                } else {
                    let t = 1.0 - q;
                    -self.grad_sigma * self.inv_h * t * t / r
                }
            }
            KernelShape::WendlandC2 => self.wendland_g(q),
        }
    }

    /// W(r) for 0 ≤ r < h from r², without branches so that a loop over many pairs vectorises
    /// (the neighbour-list build). Same value as [`Self::w`]. The shape's branch is hoisted
    /// out of such loops by [`Self::fill_pairs`].
    #[inline(always)]
    pub fn w_inside(&self, r2: f32) -> f32 {
        match self.shape {
            KernelShape::CubicSpline => self.cubic_w_inside(r2),
            KernelShape::WendlandC2 => self.wendland_w(r2.sqrt() * self.inv_h),
        }
    }

    /// g(r) = W′(r)/r for 0 ≤ r < h from r², without branches (see [`Self::w_inside`]). Same
    /// value as [`Self::grad_scale`] except g(0), which is finite (g·xᵢⱼ is still 0 there).
    #[inline(always)]
    pub fn grad_scale_inside(&self, r2: f32) -> f32 {
        match self.shape {
            KernelShape::CubicSpline => self.cubic_grad_scale_inside(r2),
            KernelShape::WendlandC2 => self.wendland_g(r2.sqrt() * self.inv_h),
        }
    }

    /// Writes W and W′/r of every squared distance of `r2` (each inside the support) into `w`
    /// and `g`, with the shape's branch outside the loops so that they vectorise.
    pub fn fill_pairs(&self, r2: &[f32], w: &mut [f32], g: &mut [f32]) {
        match self.shape {
            KernelShape::CubicSpline => {
                for (w, &r2) in w.iter_mut().zip(r2) {
                    *w = self.cubic_w_inside(r2);
                }
                for (g, &r2) in g.iter_mut().zip(r2) {
                    *g = self.cubic_grad_scale_inside(r2);
                }
            }
            KernelShape::WendlandC2 => {
                for ((w, g), &r2) in w.iter_mut().zip(g.iter_mut()).zip(r2) {
                    let q = r2.sqrt() * self.inv_h;
                    *w = self.wendland_w(q);
                    *g = self.wendland_g(q);
                }
            }
        }
    }

    /// ∇ᵢW(xᵢ − xⱼ) for the vector `xij` = xᵢ − xⱼ (1/m⁴).
    #[inline]
    pub fn grad(&self, xij: Vec3) -> Vec3 {
        xij * self.grad_scale(xij.length())
    }

    #[inline(always)]
    fn cubic_w_inside(&self, r2: f32) -> f32 {
        let q = r2.sqrt() * self.inv_h;
        let t = 1.0 - q;
        let near = 6.0 * q * q * (q - 1.0) + 1.0;
        let far = 2.0 * t * t * t;
        self.sigma * if q <= 0.5 { near } else { far }
    }

    #[inline(always)]
    fn cubic_grad_scale_inside(&self, r2: f32) -> f32 {
        let r = r2.sqrt();
        let q = r * self.inv_h;
        let t = 1.0 - q;
        // For q ≤ ½: W′/r = σ′/h² · (3q − 2), no division by r.
        let near = self.grad_sigma * self.inv_h * self.inv_h * (3.0 * q - 2.0);
        let far = -self.grad_sigma * self.inv_h * t * t / r.max(1.0e-12);
        if q <= 0.5 { near } else { far }
    }

    /// Wendland C2's W at q < 1.
    #[inline(always)]
    fn wendland_w(&self, q: f32) -> f32 {
        let t = 1.0 - q;
        let t2 = t * t;
        self.sigma * t2 * t2 * (1.0 + 4.0 * q)
    }

    /// Wendland C2's W′/r at q < 1: −20σ(1 − q)³/h² (finite at r = 0).
    #[inline(always)]
    fn wendland_g(&self, q: f32) -> f32 {
        let t = 1.0 - q;
        -self.grad_sigma * self.inv_h * self.inv_h * t * t * t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ∫W dV = 1 and ∇W is the derivative of W (checked on a fine radial quadrature).
    #[test]
    fn kernel_is_normalised_and_gradient_matches() {
        for shape in [KernelShape::CubicSpline, KernelShape::WendlandC2] {
            normalised_and_gradient_matches(Kernel::new(shape, 0.1));
        }
    }

    fn normalised_and_gradient_matches(k: Kernel) {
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
        for shape in [KernelShape::CubicSpline, KernelShape::WendlandC2] {
            branchless_matches(Kernel::new(shape, 0.1));
        }
    }

    fn branchless_matches(k: Kernel) {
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
        let r2: Vec<f32> = (0..1000).map(|i| (i as f32 * 1e-4).powi(2)).collect();
        let (mut w, mut g) = (vec![0.0; r2.len()], vec![0.0; r2.len()]);
        k.fill_pairs(&r2, &mut w, &mut g);
        for (i, &r2) in r2.iter().enumerate() {
            assert_eq!((w[i], g[i]), (k.w_inside(r2), k.grad_scale_inside(r2)));
        }
    }

    /// The lattice sums the particle volumes are chosen from: 1.0000 for the cubic B-spline
    /// (so V = Δ³), 1.034 for Wendland C2 (so V = 0.967Δ³), and with the chosen volume a full
    /// lattice reads 1 for both.
    #[test]
    fn the_lattice_gradient_moments_are_the_measured_ones() {
        let dx = 0.05;
        for (shape, moment) in [
            (KernelShape::CubicSpline, 1.020),
            (KernelShape::WendlandC2, 0.950),
        ] {
            let c = Kernel::new(shape, 2.0 * dx).lattice_gradient_moment(dx);
            assert!((c - moment).abs() < 1.5e-3, "{shape:?}: c = {c}");
        }
    }

    #[test]
    fn particle_volume_makes_the_lattice_read_the_rest_density() {
        let dx = 0.05;
        for (shape, sum) in [
            (KernelShape::CubicSpline, 1.0001),
            (KernelShape::WendlandC2, 1.0338),
        ] {
            let k = Kernel::new(shape, 2.0 * dx);
            let lattice: f64 = k.lattice_offsets(dx).map(|d| k.w(d.length()) as f64).sum();
            let raw = lattice * (dx as f64).powi(3);
            assert!((raw - sum).abs() < 5e-4, "{shape:?}: Σ Δ³W = {raw}");
            let v = k.particle_volume(dx) as f64;
            let read = lattice * v;
            let tolerance = if shape == KernelShape::CubicSpline {
                2e-4
            } else {
                1e-6
            };
            assert!((read - 1.0).abs() < tolerance, "{shape:?}: Σ VW = {read}");
        }
    }
}
