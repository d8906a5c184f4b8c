//! Fluid materials: rest density and the Cross rheology (eq. 4).

use crate::error::{SphError, non_negative, positive};

/// Cross-model kinematic viscosity, eq. 4: ν(M) = ν∞ + (ν0 − ν∞) / (1 + (I·M)ⁿ).
/// ν0, ν∞ in m²/s, I in s, n dimensionless. I = 0 gives a Newtonian fluid of viscosity ν0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CrossModel {
    pub nu0: f32,
    pub nu_inf: f32,
    pub i: f32,
    pub n: f32,
}

impl CrossModel {
    /// Newtonian fluid of kinematic viscosity `nu` (m²/s).
    pub fn newtonian(nu: f32) -> Self {
        Self {
            nu0: nu,
            nu_inf: nu,
            i: 0.0,
            n: 1.0,
        }
    }

    /// Whether ν depends on the shear rate (I > 0 and ν0 ≠ ν∞).
    pub fn is_shear_dependent(&self) -> bool {
        self.i > 0.0 && self.nu0 != self.nu_inf
    }

    /// ν(M), eq. 4, for a shear rate `m` = M ≥ 0 (1/s). Returns m²/s.
    #[inline]
    pub fn viscosity(&self, m: f32) -> f32 {
        if self.i == 0.0 {
            return self.nu0;
        }
        self.nu_inf + (self.nu0 - self.nu_inf) / (1.0 + (self.i * m).powf(self.n))
    }

    pub fn validate(&self) -> Result<(), SphError> {
        non_negative("material.nu0", self.nu0)?;
        non_negative("material.nu_inf", self.nu_inf)?;
        non_negative("material.i", self.i)?;
        positive("material.n", self.n)?;
        if self.nu_inf > self.nu0 {
            return Err(SphError::param(
                "material.nu_inf",
                self.nu_inf as f64,
                "must not exceed nu0 (the Cross model is shear-thinning)",
            ));
        }
        Ok(())
    }
}

/// A fluid: rest density ρ0 (kg/m³) and its rheology.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FluidMaterial {
    pub rest_density: f32,
    pub rheology: CrossModel,
}

impl FluidMaterial {
    /// Water-like Newtonian fluid: ρ0 = 1000 kg/m³, ν = 1e-6 m²/s.
    pub fn water() -> Self {
        Self::newtonian(1000.0, 1.0e-6)
    }

    pub fn newtonian(rest_density: f32, nu: f32) -> Self {
        Self {
            rest_density,
            rheology: CrossModel::newtonian(nu),
        }
    }

    pub fn cross(rest_density: f32, nu0: f32, nu_inf: f32, i: f32, n: f32) -> Self {
        Self {
            rest_density,
            rheology: CrossModel { nu0, nu_inf, i, n },
        }
    }

    pub fn validate(&self) -> Result<(), SphError> {
        positive("material.rest_density", self.rest_density)?;
        self.rheology.validate()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cross_model_limits() {
        let c = CrossModel {
            nu0: 15.0,
            nu_inf: 2.0,
            i: 1.0,
            n: 0.5,
        };
        assert_eq!(c.viscosity(0.0), 15.0);
        // (I·M)^n = 1 at M = 1: halfway.
        assert!((c.viscosity(1.0) - 8.5).abs() < 1e-5);
        assert!((c.viscosity(1e12) - 2.0).abs() < 1e-3);
        assert_eq!(CrossModel::newtonian(1e-6).viscosity(1e6), 1e-6);
    }
}
