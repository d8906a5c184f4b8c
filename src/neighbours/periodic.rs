//! xᵢ − xⱼ with and without periodic axes ([`Image`]: [`Open`], [`Periodic`]).

use super::*;

/// xᵢ − xⱼ as the passes see it: [`Open`] for a domain without periodic axes, [`Periodic`]
/// otherwise. Hot loops are generic over it so that the common open case carries no
/// per-pair check.
pub trait Image: Copy + Sync {
    /// xᵢ − xⱼ (m), wrapped to the nearest image along periodic axes.
    fn delta(&self, xi: Vec3, xj: Vec3) -> Vec3;

    /// [`Image::delta`] of glam's 16-byte [`Vec3A`] (one SSE register, which the hot loops
    /// read positions as).
    #[inline(always)]
    fn delta_a(&self, xi: Vec3A, xj: Vec3A) -> Vec3A {
        self.delta(xi.into(), xj.into()).into()
    }
}

/// A vector as the hot loops read it: as glam's [`Vec3A`], whose arithmetic is one SSE (or
/// NEON) instruction per operation where [`Vec3`]'s is three scalar ones. Implemented for
/// both, so that a loop written over `Vec3A` reads either storage (a `Vec3` read is converted).
pub trait Lanes: Copy + Send + Sync {
    /// The vector as a [`Vec3A`].
    fn a(self) -> Vec3A;
    /// A [`Vec3A`] back in this storage.
    fn from_a(v: Vec3A) -> Self;
}

impl Lanes for Vec3 {
    #[inline(always)]
    fn a(self) -> Vec3A {
        self.into()
    }
    #[inline(always)]
    fn from_a(v: Vec3A) -> Self {
        v.into()
    }
}

impl Lanes for Vec3A {
    #[inline(always)]
    fn a(self) -> Vec3A {
        self
    }
    #[inline(always)]
    fn from_a(v: Vec3A) -> Self {
        v
    }
}

/// `out[i] = x[i]` as [`Vec3A`] (the hot loops' copy of a `Vec3` array), in parallel.
pub fn fill_lanes(x: &[Vec3], out: &mut Vec<Vec3A>) {
    out.resize(x.len(), Vec3A::ZERO);
    out.par_iter_mut()
        .zip(x.par_iter())
        .for_each(|(o, &p)| *o = p.into());
}

/// No periodic axis: xᵢ − xⱼ.
#[derive(Clone, Copy, Debug, Default)]
pub struct Open;

impl Image for Open {
    #[inline(always)]
    fn delta(&self, xi: Vec3, xj: Vec3) -> Vec3 {
        xi - xj
    }

    #[inline(always)]
    fn delta_a(&self, xi: Vec3A, xj: Vec3A) -> Vec3A {
        xi - xj
    }
}

impl Image for Periodic {
    #[inline(always)]
    fn delta(&self, xi: Vec3, xj: Vec3) -> Vec3 {
        Periodic::delta(self, xi, xj)
    }

    #[inline(always)]
    fn delta_a(&self, xi: Vec3A, xj: Vec3A) -> Vec3A {
        if self.any {
            Periodic::delta(self, xi.into(), xj.into()).into()
        } else {
            xi - xj
        }
    }
}

/// Minimum-image difference for periodic axes.
#[derive(Clone, Copy, Debug)]
pub struct Periodic {
    pub(super) any: bool,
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
