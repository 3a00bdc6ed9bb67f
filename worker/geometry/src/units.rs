//! Length units of an STL file; everything downstream works in metres.

use std::fmt;
use std::str::FromStr;

/// The unit the coordinates of an STL file are written in.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum Units {
    #[default]
    M,
    Cm,
    Mm,
    Ft,
}

impl Units {
    /// Metres per file unit.
    pub fn to_metres(self) -> f64 {
        match self {
            Units::M => 1.0,
            Units::Cm => 0.01,
            Units::Mm => 0.001,
            Units::Ft => 0.3048,
        }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            Units::M => "m",
            Units::Cm => "cm",
            Units::Mm => "mm",
            Units::Ft => "ft",
        }
    }
}

impl fmt::Display for Units {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A unit string that is none of m, cm, mm, ft.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown length unit {0:?} (expected m, cm, mm or ft)")]
pub struct UnknownUnits(pub String);

impl FromStr for Units {
    type Err = UnknownUnits;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "m" => Ok(Units::M),
            "cm" => Ok(Units::Cm),
            "mm" => Ok(Units::Mm),
            "ft" => Ok(Units::Ft),
            _ => Err(UnknownUnits(s.to_string())),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_scales() {
        assert_eq!("MM".parse::<Units>(), Ok(Units::Mm));
        assert_eq!(" ft".parse::<Units>(), Ok(Units::Ft));
        assert!("inch".parse::<Units>().is_err());
        assert_eq!(Units::Cm.to_metres(), 0.01);
        assert_eq!(Units::Ft.to_metres(), 0.3048);
        for u in [Units::M, Units::Cm, Units::Mm, Units::Ft] {
            assert_eq!(u.as_str().parse::<Units>(), Ok(u));
        }
    }
}
