//! Fluid materials: rest density and the Cross rheology (eq. 4).

use crate::error::{SphError, non_negative, positive};
use bevy::reflect::Reflect;
use serde::{Deserialize, Serialize};

/// Cross-model kinematic viscosity, eq. 4: ν(M) = ν∞ + (ν0 − ν∞) / (1 + (I·M)ⁿ).
/// ν0, ν∞ in m²/s, I in s, n dimensionless. I = 0 gives a Newtonian fluid of viscosity ν0.
#[derive(Clone, Copy, Debug, PartialEq, Reflect, Serialize, Deserialize)]
pub struct CrossModel {
    /// Zero-shear kinematic viscosity ν0 (m²/s).
    pub nu0: f32,
    /// Infinite-shear kinematic viscosity ν∞ (m²/s), at most ν0.
    pub nu_inf: f32,
    /// Time constant I (s); 0 gives a Newtonian fluid.
    pub i: f32,
    /// Exponent n (dimensionless, > 0).
    pub n: f32,
}

impl CrossModel {
    /// Eq. 4 with ν0 = `zero_shear` and ν∞ = `infinite_shear` (m²/s), `time_constant` I (s)
    /// and `exponent` n: ν = ν∞ + (ν0 − ν∞)/(1 + (I·M)ⁿ).
    pub fn shear_thinning(
        zero_shear: f32,
        infinite_shear: f32,
        time_constant: f32,
        exponent: f32,
    ) -> Self {
        Self {
            nu0: zero_shear,
            nu_inf: infinite_shear,
            i: time_constant,
            n: exponent,
        }
    }

    /// Newtonian fluid of kinematic viscosity `nu` (m²/s): ν0 = ν∞ = `nu`, I = 0.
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

    /// Checks the parameters: ν0, ν∞, I ≥ 0, n > 0 and ν∞ ≤ ν0.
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
#[derive(Clone, Copy, Debug, PartialEq, Reflect, Serialize, Deserialize)]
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

    /// Checks the parameters: diffusivity and hardening ≥ 0, melting point > 0, f_max finite
    /// and ≥ 1.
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
#[derive(Clone, Copy, Debug, PartialEq, Reflect, Serialize, Deserialize)]
pub struct FluidMaterial {
    /// Rest density ρ0 (kg/m³).
    pub rest_density: f32,
    /// Cross-model viscosity (eq. 4).
    pub rheology: CrossModel,
    /// `None`: temperature plays no part (no heat pass for this fluid).
    pub thermal: Option<ThermalModel>,
}

impl FluidMaterial {
    /// Water-like Newtonian fluid: ρ0 = 1000 kg/m³, ν = 1e-6 m²/s.
    pub fn water() -> Self {
        Self::newtonian(1000.0, 1.0e-6)
    }

    /// Honey (the paper's experiment 4, `assets/scenes/honey.ron`): ρ0 = 1420 kg/m³, Cross
    /// ν0 = 2 m²/s, ν∞ = 0.2 m²/s, I = 1 s, n = 0.5.
    pub fn honey() -> Self {
        Self::cross_model(1420.0, CrossModel::shear_thinning(2.0, 0.2, 1.0, 0.5))
    }

    /// Mud or debris (the paper's experiment 6, `assets/scenes/debris_flow.ron`):
    /// ρ0 = 1800 kg/m³, Cross ν0 = 2 m²/s, ν∞ = 0.2 m²/s, I = 1 s, n = 0.5.
    pub fn mud() -> Self {
        Self::cross_model(1800.0, CrossModel::shear_thinning(2.0, 0.2, 1.0, 0.5))
    }

    /// Butter (the paper's experiment 5, `assets/scenes/butter.ron`): ρ0 = 911 kg/m³, Cross
    /// ν0 = 2 m²/s, ν∞ = 0.2 m²/s, I = 1 s, n = 0.5 above its melting point of 305 K, and a
    /// viscosity up to 1000 times that below it (diffusivity 0.06 m²/s, hardening 0.3 1/K). A
    /// block spawned at 278 K stands; a heated wall melts it.
    pub fn butter() -> Self {
        Self::cross_model(911.0, CrossModel::shear_thinning(2.0, 0.2, 1.0, 0.5)).with_thermal(
            ThermalModel {
                diffusivity: 0.06,
                melting_point: 305.0,
                hardening: 0.3,
                max_factor: 1000.0,
            },
        )
    }

    /// A fluid of rest density `rest_density` (kg/m³) and the given rheology.
    pub fn cross_model(rest_density: f32, rheology: CrossModel) -> Self {
        Self {
            rest_density,
            rheology,
            thermal: None,
        }
    }

    /// A Newtonian fluid: rest density (kg/m³) and kinematic viscosity ν (m²/s).
    pub fn newtonian(rest_density: f32, nu: f32) -> Self {
        Self {
            rest_density,
            rheology: CrossModel::newtonian(nu),
            thermal: None,
        }
    }

    /// A Cross fluid from positional parameters (eq. 4): rest density (kg/m³), ν0 and ν∞
    /// (m²/s), I (s) and n. [`Self::cross_model`] with [`CrossModel::shear_thinning`] names
    /// them.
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

    /// Checks the rest density (> 0), the rheology and the thermal model.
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

    /// The presets are valid and equal the materials of the paper's scenes.
    #[test]
    fn presets_match_the_scenes() {
        let cross = |d| FluidMaterial::cross(d, 2.0, 0.2, 1.0, 0.5);
        assert_eq!(FluidMaterial::honey(), cross(1420.0));
        assert_eq!(FluidMaterial::mud(), cross(1800.0));
        let butter = FluidMaterial::butter();
        assert_eq!(butter.rheology, cross(911.0).rheology);
        assert_eq!(butter.rest_density, 911.0);
        let th = butter.thermal.expect("butter melts");
        assert_eq!(th.melting_point, 305.0);
        // Below its melting point butter is much stiffer than above it.
        assert!(butter.viscosity(0.0, 278.0) > 100.0 * butter.viscosity(0.0, 310.0));
        for m in [
            FluidMaterial::water(),
            FluidMaterial::honey(),
            FluidMaterial::mud(),
            butter,
        ] {
            m.validate().expect("preset is valid");
        }
    }
}
