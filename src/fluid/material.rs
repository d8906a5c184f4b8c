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

/// Temperature dependence of a fluid (butter, wax, lava): heat conduction and a viscosity
/// that rises steeply as the fluid cools below its melting point.
///
/// ν(M, T) = f(T)·ν_Cross(M) with f(T) = min(exp(b·(T_m − T)), f_max) below T_m and 1 above:
/// the whole Cross curve (ν0 and ν∞) is scaled, so a cold block stays solid-like under shear
/// too, and a melted one has the paper's values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThermalModel {
    /// Thermal diffusivity a = k/(ρc_p) (m²/s).
    pub diffusivity: f32,
    /// Temperature T_m at and above which the Cross parameters apply unchanged (K).
    pub melting_point: f32,
    /// Growth rate b of the viscosity factor below T_m (1/K).
    pub hardening: f32,
    /// Largest viscosity factor f_max ≥ 1 (the solid-like limit).
    pub max_factor: f32,
}

impl ThermalModel {
    /// f(T) ≥ 1, the factor on the Cross viscosity at temperature `t` (K).
    #[inline]
    pub fn viscosity_factor(&self, t: f32) -> f32 {
        if t >= self.melting_point {
            1.0
        } else {
            (self.hardening * (self.melting_point - t))
                .exp()
                .min(self.max_factor)
        }
    }

    pub fn validate(&self) -> Result<(), SphError> {
        non_negative("material.thermal.diffusivity", self.diffusivity)?;
        positive("material.thermal.melting_point", self.melting_point)?;
        non_negative("material.thermal.hardening", self.hardening)?;
        if !(self.max_factor >= 1.0 && self.max_factor.is_finite()) {
            return Err(SphError::param(
                "material.thermal.max_factor",
                self.max_factor as f64,
                "must be finite and >= 1",
            ));
        }
        Ok(())
    }
}

/// A fluid: rest density ρ0 (kg/m³), its rheology, and optionally its temperature dependence.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FluidMaterial {
    pub rest_density: f32,
    pub rheology: CrossModel,
    /// `None`: temperature plays no part (no heat pass for this fluid).
    pub thermal: Option<ThermalModel>,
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
            thermal: None,
        }
    }

    pub fn cross(rest_density: f32, nu0: f32, nu_inf: f32, i: f32, n: f32) -> Self {
        Self {
            rest_density,
            rheology: CrossModel { nu0, nu_inf, i, n },
            thermal: None,
        }
    }

    /// The same fluid with a temperature dependence.
    pub fn with_thermal(mut self, thermal: ThermalModel) -> Self {
        self.thermal = Some(thermal);
        self
    }

    /// ν(M, T) (m²/s): eq. 4 at shear rate `m` (1/s), times f(T) of the thermal model at
    /// temperature `t` (K) if there is one.
    #[inline]
    pub fn viscosity(&self, m: f32, t: f32) -> f32 {
        let nu = self.rheology.viscosity(m);
        match &self.thermal {
            Some(th) => nu * th.viscosity_factor(t),
            None => nu,
        }
    }

    pub fn validate(&self) -> Result<(), SphError> {
        positive("material.rest_density", self.rest_density)?;
        self.rheology.validate()?;
        if let Some(t) = &self.thermal {
            t.validate()?;
        }
        Ok(())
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
