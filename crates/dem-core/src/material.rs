//! Materials and the mixing rules that turn two of them into the effective constants of a
//! contact (E*, G*, damping factors, friction, work of adhesion).
//!
//! Mixing is done once, at setup, into a [`PairTable`]; the force loop only reads it.
//! Quantities that depend on the particles' current sizes (R*, m*) are formed per contact,
//! because growth changes them every step.

use crate::error::{DemError, Result, require_non_negative, require_positive};
use serde::{Deserialize, Serialize};

/// Bulk properties of a particle material (SI units).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Density, kg/m3.
    pub density: f64,
    /// Young's modulus E, Pa.
    pub youngs_modulus: f64,
    /// Poisson's ratio nu, in (-1, 0.5).
    pub poisson_ratio: f64,
    /// Coefficient of restitution e, in (0, 1].
    pub restitution: f64,
    /// Coulomb friction coefficient against the same material.
    #[serde(default)]
    pub friction: f64,
    /// Surface energy gamma, J/m2 (0 = no adhesion). Identical surfaces adhere with the
    /// work of adhesion w = 2 gamma (Dupré), which is the reading of the paper's eq 10.
    #[serde(default)]
    pub surface_energy: f64,
    /// Rolling-resistance coefficient mu_r against the same material (dimensionless: the
    /// largest rolling torque is mu_r R* F_n); acts only with `contact.rolling` set.
    #[serde(default)]
    pub rolling_friction: f64,
}

impl Material {
    /// The paper's glass-like powder (SPEC section 1).
    pub fn paper() -> Self {
        Material {
            density: 2500.0,
            youngs_modulus: 6.3e9,
            poisson_ratio: 0.24,
            restitution: 0.95,
            friction: 0.1,
            surface_energy: 0.0199,
            rolling_friction: 0.0,
        }
    }

    /// Shear modulus G = E / (2 (1 + nu)).
    pub fn shear_modulus(&self) -> f64 {
        self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))
    }

    /// Refuses non-physical values; `field` prefixes the names in the message.
    pub fn validate(&self, field: &str) -> Result<()> {
        require_positive(&format!("{field}.density"), self.density)?;
        require_positive(&format!("{field}.youngs_modulus"), self.youngs_modulus)?;
        let nu = self.poisson_ratio;
        if !(nu.is_finite() && nu > -1.0 && nu < 0.5) {
            return Err(DemError::invalid(
                format!("{field}.poisson_ratio"),
                format!("must lie in (-1, 0.5), got {nu}"),
            ));
        }
        validate_restitution(&format!("{field}.restitution"), self.restitution)?;
        require_non_negative(&format!("{field}.friction"), self.friction)?;
        require_non_negative(&format!("{field}.surface_energy"), self.surface_energy)?;
        require_non_negative(&format!("{field}.rolling_friction"), self.rolling_friction)?;
        Ok(())
    }
}

pub(crate) fn validate_restitution(field: &str, e: f64) -> Result<()> {
    if e.is_finite() && e > 0.0 && e <= 1.0 {
        Ok(())
    } else {
        Err(DemError::invalid(field, format!("must lie in (0, 1], got {e}")))
    }
}

/// How a wall face behaves in contact. A wall is a body of infinite radius and mass; by
/// default it has the elastic constants of the particle it touches.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WallMaterial {
    /// Young's modulus, Pa; `None` = that of the particle.
    pub youngs_modulus: Option<f64>,
    /// Poisson's ratio; `None` = that of the particle.
    pub poisson_ratio: Option<f64>,
    /// Restitution of a particle-wall impact; `None` = the particle's.
    pub restitution: Option<f64>,
    /// Coulomb friction coefficient particle-wall.
    pub friction: f64,
    /// Work of adhesion particle-wall, J/m2 (0 = off, the default).
    pub work_of_adhesion: f64,
    /// Rolling-resistance coefficient particle-wall (0, the default: none against this wall).
    pub rolling_friction: f64,
}

impl Default for WallMaterial {
    fn default() -> Self {
        WallMaterial {
            youngs_modulus: None,
            poisson_ratio: None,
            restitution: None,
            friction: 0.0,
            work_of_adhesion: 0.0,
            rolling_friction: 0.0,
        }
    }
}

impl WallMaterial {
    /// Refuses non-physical values.
    pub fn validate(&self, field: &str) -> Result<()> {
        if let Some(e) = self.youngs_modulus {
            require_positive(&format!("{field}.youngs_modulus"), e)?;
        }
        if let Some(nu) = self.poisson_ratio
            && !(nu.is_finite() && nu > -1.0 && nu < 0.5)
        {
            return Err(DemError::invalid(
                format!("{field}.poisson_ratio"),
                format!("must lie in (-1, 0.5), got {nu}"),
            ));
        }
        if let Some(e) = self.restitution {
            validate_restitution(&format!("{field}.restitution"), e)?;
        }
        require_non_negative(&format!("{field}.friction"), self.friction)?;
        require_non_negative(&format!("{field}.work_of_adhesion"), self.work_of_adhesion)?;
        require_non_negative(&format!("{field}.rolling_friction"), self.rolling_friction)?;
        Ok(())
    }
}

/// How the damping coefficient is derived from the requested restitution e.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum DampingMapping {
    /// The paper's closed forms: eq 7 for the linear law (exact for it), and
    /// `2 sqrt(5/6) beta` for Hertz (eq 8), which gives back e only approximately at low e.
    #[default]
    Paper,
    /// The damping factor solved numerically once at setup so that a 1-D impact with the
    /// chosen normal law and tension rule rebounds with exactly e.
    RestitutionExact,
}

/// Effective constants of one kind of contact (a material pair, or a material and a wall).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PairParams {
    /// Effective Young's modulus E*, Pa.
    pub e_star: f64,
    /// Effective shear modulus G*, Pa (Mindlin: St = 8 G* a).
    pub g_star: f64,
    /// Requested restitution of this pair.
    pub restitution: f64,
    /// Normal damping factor eta_n: damping force = eta_n sqrt(S m*) v_n.
    pub eta_n: f64,
    /// Tangential damping factor eta_t: damping force = eta_t sqrt(kt m*) v_t.
    pub eta_t: f64,
    /// Coulomb friction coefficient.
    pub friction: f64,
    /// Rolling-resistance coefficient mu_r: the rolling torque is at most mu_r R* F_n.
    #[serde(default)]
    pub rolling_friction: f64,
    /// Work of adhesion w, J/m2 (JKR); pull-off force is 1.5 pi w R*.
    pub work_of_adhesion: f64,
    /// Characteristic impact velocity of the linear law's stiffness (paper eq 6), m/s.
    pub impact_velocity: f64,
    /// Linear law: tangential over normal stiffness.
    pub kt_ratio: f64,
    /// Linear law: tangential over normal damping coefficient.
    pub ct_ratio: f64,
    /// sqrt(2 E*), of the Hertz and JKR dashpots (derived: [`PairParams::with_roots`]).
    pub sqrt_2e_star: f64,
    /// sqrt(8 G*), of Mindlin's dashpot (derived: [`PairParams::with_roots`]).
    pub sqrt_8g_star: f64,
    /// sqrt(2 pi w / E*), JKR's c in its contact radius's quartic (derived:
    /// [`PairParams::with_roots`]).
    pub jkr_c: f64,
}

impl PairParams {
    /// Sets the derived square roots from E*, G* and w, so that no contact takes them.
    pub fn with_roots(self) -> Self {
        PairParams {
            sqrt_2e_star: (2.0 * self.e_star).sqrt(),
            sqrt_8g_star: (8.0 * self.g_star).sqrt(),
            jkr_c: (2.0 * std::f64::consts::PI * self.work_of_adhesion / self.e_star).sqrt(),
            ..self
        }
    }
}

/// beta = ln e / sqrt(ln^2 e + pi^2), negative for e < 1 (paper, after eq 8).
pub fn beta(e: f64) -> f64 {
    if e >= 1.0 {
        return 0.0;
    }
    let l = e.ln();
    l / (l * l + std::f64::consts::PI.powi(2)).sqrt()
}

/// E* of two elastic bodies: 1/E* = (1-nu1^2)/E1 + (1-nu2^2)/E2.
pub fn effective_modulus(e1: f64, nu1: f64, e2: f64, nu2: f64) -> f64 {
    1.0 / ((1.0 - nu1 * nu1) / e1 + (1.0 - nu2 * nu2) / e2)
}

/// G* of two elastic bodies: 1/G* = (2-nu1)/G1 + (2-nu2)/G2 (G/(2(2-nu)) for equal bodies).
pub fn effective_shear_modulus(e1: f64, nu1: f64, e2: f64, nu2: f64) -> f64 {
    let g1 = e1 / (2.0 * (1.0 + nu1));
    let g2 = e2 / (2.0 * (1.0 + nu2));
    1.0 / ((2.0 - nu1) / g1 + (2.0 - nu2) / g2)
}

/// Effective radius R* = r1 r2 / (r1 + r2).
#[inline(always)]
pub fn effective_radius(r1: f64, r2: f64) -> f64 {
    r1 * r2 / (r1 + r2)
}

/// Effective mass m* = m1 m2 / (m1 + m2).
#[inline(always)]
pub fn effective_mass(m1: f64, m2: f64) -> f64 {
    m1 * m2 / (m1 + m2)
}

/// Options of the contact law that enter the pair constants.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MixingOptions {
    /// Characteristic velocity of the linear law's stiffness (eq 6), m/s.
    pub impact_velocity: f64,
    /// Linear law: kt / kn.
    pub kt_ratio: f64,
    /// Linear law: ct / cn.
    pub ct_ratio: f64,
}

impl Default for MixingOptions {
    fn default() -> Self {
        MixingOptions { impact_velocity: 0.1, kt_ratio: 1.0, ct_ratio: 1.0 }
    }
}

/// Effective constants of every pair of materials and of every material against each of the
/// six wall faces and the side wall of a container that has one, precomputed at setup.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PairTable {
    n_materials: usize,
    pairs: Vec<PairParams>,
    walls: Vec<[PairParams; 6]>,
    /// Per material, against the side wall (`crate::container`); empty for a box.
    #[serde(default)]
    side: Vec<PairParams>,
}

impl PairTable {
    /// Mixes `materials` with each other and with `walls` (faces in the order -x, +x, -y,
    /// +y, -z, +z). `eta` maps a restitution to the normal and tangential damping factors
    /// of the chosen law (see [`crate::contact::ContactLaw::damping_factors`]).
    pub fn new(
        materials: &[Material],
        walls: &[WallMaterial; 6],
        opts: MixingOptions,
        eta: impl Fn(f64) -> (f64, f64),
    ) -> Result<Self> {
        Self::with_side(materials, walls, None, opts, eta)
    }

    /// [`PairTable::new`] with a side wall of material `side` (a cylinder's or a mesh's).
    pub fn with_side(
        materials: &[Material],
        walls: &[WallMaterial; 6],
        side: Option<&WallMaterial>,
        opts: MixingOptions,
        eta: impl Fn(f64) -> (f64, f64),
    ) -> Result<Self> {
        if materials.is_empty() {
            return Err(DemError::invalid("materials", "at least one material is needed"));
        }
        if materials.len() > u16::MAX as usize {
            return Err(DemError::invalid("materials", "at most 65535 materials"));
        }
        for (k, m) in materials.iter().enumerate() {
            m.validate(&format!("materials[{k}]"))?;
        }
        for (k, w) in walls.iter().enumerate() {
            w.validate(&format!("walls[{k}]"))?;
        }
        require_positive("contact.impact_velocity", opts.impact_velocity)?;
        require_positive("contact.kt_ratio", opts.kt_ratio)?;
        require_non_negative("contact.ct_ratio", opts.ct_ratio)?;
        let n = materials.len();
        // The damping map may integrate an impact per call: solve each distinct e once.
        let memo = std::cell::RefCell::new(Vec::<(f64, (f64, f64))>::new());
        let eta = |e: f64| {
            if let Some(&(_, v)) = memo.borrow().iter().find(|(k, _)| *k == e) {
                return v;
            }
            let v = eta(e);
            memo.borrow_mut().push((e, v));
            v
        };
        let mix = |e1, nu1, e2, nu2, e: f64, (mu, mu_r), w| {
            let (eta_n, eta_t) = eta(e);
            PairParams {
                e_star: effective_modulus(e1, nu1, e2, nu2),
                g_star: effective_shear_modulus(e1, nu1, e2, nu2),
                restitution: e,
                eta_n,
                eta_t,
                friction: mu,
                rolling_friction: mu_r,
                work_of_adhesion: w,
                impact_velocity: opts.impact_velocity,
                kt_ratio: opts.kt_ratio,
                ct_ratio: opts.ct_ratio,
                sqrt_2e_star: 0.0,
                sqrt_8g_star: 0.0,
                jkr_c: 0.0,
            }
            .with_roots()
        };
        let mut pairs = Vec::with_capacity(n * n);
        for a in materials {
            for b in materials {
                // Geometric means: exact for identical materials, symmetric otherwise (the
                // rolling coefficient as the sliding one, LAMMPS GRANULAR's rule for both).
                let e = (a.restitution * b.restitution).sqrt();
                let mu = (a.friction * b.friction).sqrt();
                let mu_r = (a.rolling_friction * b.rolling_friction).sqrt();
                let w = 2.0 * (a.surface_energy * b.surface_energy).sqrt();
                pairs.push(mix(a.youngs_modulus, a.poisson_ratio, b.youngs_modulus, b.poisson_ratio, e, (mu, mu_r), w));
            }
        }
        let against = |m: &Material, w: &WallMaterial| {
            mix(
                m.youngs_modulus,
                m.poisson_ratio,
                w.youngs_modulus.unwrap_or(m.youngs_modulus),
                w.poisson_ratio.unwrap_or(m.poisson_ratio),
                w.restitution.unwrap_or(m.restitution),
                (w.friction, w.rolling_friction),
                w.work_of_adhesion,
            )
        };
        let faces = materials.iter().map(|m| std::array::from_fn(|f| against(m, &walls[f]))).collect();
        let side = match side {
            Some(w) => {
                w.validate("walls.side")?;
                materials.iter().map(|m| against(m, w)).collect()
            }
            None => Vec::new(),
        };
        Ok(PairTable { n_materials: n, pairs, walls: faces, side })
    }

    /// Number of materials.
    pub fn n_materials(&self) -> usize {
        self.n_materials
    }

    /// Constants of the pair of materials `a`, `b`.
    #[inline(always)]
    pub fn pair(&self, a: u16, b: u16) -> &PairParams {
        &self.pairs[a as usize * self.n_materials + b as usize]
    }

    /// Constants of material `a` against wall face `face`.
    #[inline(always)]
    pub fn wall(&self, a: u16, face: usize) -> &PairParams {
        &self.walls[a as usize][face]
    }

    /// Whether the table has a side wall's constants.
    pub fn has_side(&self) -> bool {
        !self.side.is_empty()
    }

    /// Constants of material `a` against the side wall (a table made [`PairTable::with_side`]).
    #[inline(always)]
    pub fn side(&self, a: u16) -> &PairParams {
        &self.side[a as usize]
    }

    /// Overrides the constants of one material pair (both orders), e.g. a measured friction.
    pub fn set_pair(&mut self, a: u16, b: u16, p: PairParams) {
        let n = self.n_materials;
        self.pairs[a as usize * n + b as usize] = p;
        self.pairs[b as usize * n + a as usize] = p;
    }

    /// Every pair's constants (materials x materials, then materials x walls, then the side).
    pub fn all(&self) -> impl Iterator<Item = &PairParams> {
        self.pairs.iter().chain(self.walls.iter().flatten()).chain(&self.side)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_derived_numbers() {
        // SPEC section 1, "Derived numbers".
        let m = Material::paper();
        assert!((m.shear_modulus() / 2.5403e9 - 1.0).abs() < 1e-4);
        let es = effective_modulus(m.youngs_modulus, 0.24, m.youngs_modulus, 0.24);
        assert!((es / 3.3425e9 - 1.0).abs() < 1e-4);
        let gs = effective_shear_modulus(m.youngs_modulus, 0.24, m.youngs_modulus, 0.24);
        assert!((gs / (m.shear_modulus() / (2.0 * (2.0 - 0.24))) - 1.0).abs() < 1e-12);
        assert!((effective_radius(12.5e-6, 12.5e-6) - 6.25e-6).abs() < 1e-18);
    }

    #[test]
    fn refuses_bad_material() {
        let mut m = Material::paper();
        m.restitution = 1.5;
        let err = m.validate("material").unwrap_err();
        assert_eq!(err.to_string(), "material.restitution: must lie in (0, 1], got 1.5");
        m.restitution = 0.5;
        m.poisson_ratio = 0.5;
        assert!(m.validate("material").unwrap_err().to_string().contains("poisson_ratio"));
    }

    #[test]
    fn beta_sign_and_limits() {
        assert_eq!(beta(1.0), 0.0);
        assert!(beta(0.5) < 0.0);
        assert!(beta(1e-9) > -1.0);
    }
}
