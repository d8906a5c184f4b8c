//! xᵢ − xⱼ with and without periodic axes ([`Image`]: [`Open`], [`Periodic`]).

use super::*;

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
