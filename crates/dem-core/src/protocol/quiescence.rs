//! "At rest": the stated, settable criterion that ends the settle and relax stages.
//!
//! A bed is quiescent when, at `hold` consecutive checks `check_interval` apart, the
//! fastest particle moves slower than `max_speed` and the root-mean-square speed is below
//! `rms_speed`. Holding over several checks keeps a bed that is momentarily slow (a
//! bounce's turning point) from passing.

use crate::error::{Result, require_positive};
use crate::particles::Particles;
use serde::{Deserialize, Serialize};

/// The criterion.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Quiescence {
    /// Largest particle speed allowed, m/s.
    pub max_speed: f64,
    /// Largest root-mean-square speed allowed, m/s.
    pub rms_speed: f64,
    /// Simulated time between checks, s.
    pub check_interval: f64,
    /// Consecutive passing checks required.
    pub hold: u32,
}

impl Default for Quiescence {
    fn default() -> Self {
        Quiescence { max_speed: 5e-3, rms_speed: 5e-4, check_interval: 2e-4, hold: 3 }
    }
}

impl Quiescence {
    /// Refuses non-physical settings.
    pub fn validate(&self, field: &str) -> Result<()> {
        require_positive(&format!("{field}.max_speed"), self.max_speed)?;
        require_positive(&format!("{field}.rms_speed"), self.rms_speed)?;
        require_positive(&format!("{field}.check_interval"), self.check_interval)?;
        if self.hold == 0 {
            return Err(crate::DemError::invalid(format!("{field}.hold"), "must be at least 1"));
        }
        Ok(())
    }

    /// Whether the particles pass one check.
    pub fn passes(&self, p: &Particles) -> bool {
        if p.is_empty() {
            return true;
        }
        let (mut vmax2, mut sum2) = (0.0f64, 0.0);
        for v in &p.vel {
            let v2 = v.norm_squared();
            vmax2 = vmax2.max(v2);
            sum2 += v2;
        }
        vmax2 <= self.max_speed * self.max_speed && sum2 / p.len() as f64 <= self.rms_speed * self.rms_speed
    }
}

/// Count of consecutive passing checks (part of the serialisable protocol state).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct QuietTracker {
    /// Consecutive passes so far.
    pub passes: u32,
}

impl QuietTracker {
    /// Records one check; true once `hold` consecutive checks passed.
    pub fn check(&mut self, q: &Quiescence, p: &Particles) -> bool {
        if q.passes(p) {
            self.passes += 1
        } else {
            self.passes = 0
        }
        self.passes >= q.hold
    }
}
