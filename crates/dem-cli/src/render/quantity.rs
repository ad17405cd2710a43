//! The per-particle quantities `dem render` colours by.

use crate::CliError;
use crate::states::coordination_of;
use clap::ValueEnum;
use dem_core::io::Snapshot;

/// What the colour of a particle shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Quantity {
    /// Radius (m): the growth of a GP run.
    Radius,
    /// Coordination number: touching neighbours (within 1.01 (r_i + r_j), as `dem analyze`).
    Cn,
    /// Height of the centre (m).
    Z,
    /// Speed (m/s).
    Speed,
}

impl Quantity {
    /// The name and unit shown on the colour bar.
    pub fn label(self) -> &'static str {
        match self {
            Quantity::Radius => "radius (m)",
            Quantity::Cn => "cn",
            Quantity::Z => "z (m)",
            Quantity::Speed => "speed (m/s)",
        }
    }

    /// The value of every particle of `s`.
    pub fn values(self, s: &Snapshot) -> Result<Vec<f64>, CliError> {
        Ok(match self {
            Quantity::Radius => s.radii.clone(),
            Quantity::Cn => coordination_of(s)?.unwrap_or_default().into_iter().map(|c| c as f64).collect(),
            Quantity::Z => s.positions.iter().map(|p| p.z).collect(),
            Quantity::Speed => s.velocities.iter().map(|v| v.norm()).collect(),
        })
    }

    /// A value as the colour bar writes it.
    pub fn format(self, v: f64) -> String {
        match self {
            Quantity::Cn => format!("{v:.0}"),
            _ => format!("{v:.3e}"),
        }
    }
}

/// The range a colour scale spans: the smallest and largest value seen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Range {
    pub lo: f64,
    pub hi: f64,
}

impl Range {
    /// No value yet.
    pub fn empty() -> Range {
        Range { lo: f64::INFINITY, hi: f64::NEG_INFINITY }
    }

    /// The range widened to hold the finite values of `v`.
    pub fn with(self, v: &[f64]) -> Range {
        v.iter().filter(|x| x.is_finite()).fold(self, |r, &x| Range { lo: r.lo.min(x), hi: r.hi.max(x) })
    }

    /// Where `v` lies in the range, 0..1; the middle when the range is a single value.
    pub fn position(&self, v: f64) -> f64 {
        if self.hi > self.lo { ((v - self.lo) / (self.hi - self.lo)).clamp(0.0, 1.0) } else { 0.5 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_range_holds_its_values_and_places_them() {
        let r = Range::empty().with(&[2.0, f64::NAN, 4.0]).with(&[3.0]);
        assert_eq!(r, Range { lo: 2.0, hi: 4.0 });
        assert_eq!((r.position(3.0), r.position(9.0), r.position(0.0)), (0.5, 1.0, 0.0));
        assert_eq!(Range::empty().with(&[1.5]).position(1.5), 0.5, "one value: the middle");
        assert_eq!(Quantity::Cn.format(12.0), "12");
        assert_eq!(Quantity::Radius.format(1.25e-5), "1.250e-5");
    }
}
