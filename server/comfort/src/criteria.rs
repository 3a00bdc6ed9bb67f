//! The comfort and safety categories of each criteria: labels, the
//! thresholds as printed in legends, colours, and the classification.
//!
//! Lawson LDDC and the City of London variant classify the gust-equivalent
//! speed exceeded 5 % of the time (V5); NEN 8100 (2006) classifies
//! P(U > 5 m/s) into A–E and P(U > 15 m/s) into danger levels. Thresholds
//! are API.md's. Davenport is not implemented: [`scheme`] refuses it.

use crate::error::InputError;
use aerosph_api::Criteria;

/// Lawson's safety limit: a speed may be exceeded at most this fraction of
/// the time (about 2 hours a year).
pub const LAWSON_SAFETY_P: f64 = 0.00022;
/// NEN 8100's comfort speed and its danger speed, m/s.
pub const NEN_COMFORT_SPEED_M_S: f64 = 5.0;
pub const DANGER_SPEED_M_S: f64 = 15.0;
pub const ALL_UNSAFE_SPEED_M_S: f64 = 20.0;
/// The exceedance that defines V5.
pub const V5_PROBABILITY: f64 = 0.05;

/// One category of a map's legend.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Category {
    pub label: &'static str,
    /// The category's range as the legend prints it.
    pub range: &'static str,
    pub colour: [u8; 3],
}

/// What a criteria classifies comfort by.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Measure {
    /// The speed exceeded 5 % of the time, m/s.
    V5,
    /// P(U > 5 m/s).
    PExceed5,
}

/// A criteria's categories: comfort classes (upper bounds ascending,
/// the last open) and safety classes (0 = safe).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scheme {
    pub criteria: Criteria,
    pub name: &'static str,
    pub measure: Measure,
    pub comfort: &'static [Category],
    comfort_upper: &'static [f64],
    pub safety: &'static [Category],
}

const BLUE: [u8; 3] = [49, 130, 189];
const GREEN: [u8; 3] = [65, 171, 93];
const LIME: [u8; 3] = [173, 221, 142];
const YELLOW: [u8; 3] = [254, 224, 79];
const ORANGE: [u8; 3] = [253, 141, 60];
const RED: [u8; 3] = [215, 25, 28];
const PURPLE: [u8; 3] = [122, 1, 119];
const SAFE: [u8; 3] = [222, 235, 247];

const fn cat(label: &'static str, range: &'static str, colour: [u8; 3]) -> Category {
    Category {
        label,
        range,
        colour,
    }
}

const LAWSON_SAFETY: [Category; 3] = [
    cat("safe", "P(>15), P(>20) <= 0.022%", SAFE),
    cat("unsafe frail/cyclists", "P(>15 m/s) > 0.022%", ORANGE),
    cat("unsafe for all", "P(>20 m/s) > 0.022%", PURPLE),
];

static LAWSON_LDDC: Scheme = Scheme {
    criteria: Criteria::LawsonLddc,
    name: "Lawson LDDC",
    measure: Measure::V5,
    comfort: &[
        cat("sitting", "V5 < 4 m/s", BLUE),
        cat("standing", "4 - 6 m/s", GREEN),
        cat("strolling", "6 - 8 m/s", YELLOW),
        cat("business walking", "8 - 10 m/s", ORANGE),
        cat("uncomfortable", ">= 10 m/s", RED),
    ],
    comfort_upper: &[4.0, 6.0, 8.0, 10.0],
    safety: &LAWSON_SAFETY,
};

static CITY_OF_LONDON: Scheme = Scheme {
    criteria: Criteria::LawsonCityOfLondon,
    name: "Lawson City of London",
    measure: Measure::V5,
    comfort: &[
        cat("frequent sitting", "V5 < 2.5 m/s", BLUE),
        cat("occasional sitting", "2.5 - 4 m/s", GREEN),
        cat("standing", "4 - 6 m/s", YELLOW),
        cat("walking", "6 - 8 m/s", ORANGE),
        cat("uncomfortable", ">= 8 m/s", RED),
    ],
    comfort_upper: &[2.5, 4.0, 6.0, 8.0],
    safety: &LAWSON_SAFETY,
};

static NEN_8100: Scheme = Scheme {
    criteria: Criteria::Nen8100,
    name: "NEN 8100",
    measure: Measure::PExceed5,
    comfort: &[
        cat("A good", "P(>5 m/s) < 2.5%", BLUE),
        cat("B", "2.5 - 5%", GREEN),
        cat("C", "5 - 10%", LIME),
        cat("D", "10 - 20%", ORANGE),
        cat("E poor", ">= 20%", RED),
    ],
    comfort_upper: &[0.025, 0.05, 0.10, 0.20],
    safety: &[
        cat("no danger", "P(>15 m/s) < 0.05%", SAFE),
        cat("limited risk", "0.05 - 0.3%", ORANGE),
        cat("dangerous", ">= 0.3%", PURPLE),
    ],
};

/// The scheme of a criteria; Davenport is refused (422 at `criteria`).
pub fn scheme(c: Criteria) -> Result<&'static Scheme, InputError> {
    match c {
        Criteria::LawsonLddc => Ok(&LAWSON_LDDC),
        Criteria::LawsonCityOfLondon => Ok(&CITY_OF_LONDON),
        Criteria::Nen8100 => Ok(&NEN_8100),
        Criteria::Davenport => Err(InputError::new(
            "criteria",
            "davenport is not implemented; use lawson_lddc, lawson_city_of_london or nen8100",
        )),
    }
}

impl Scheme {
    /// The comfort class (index into `comfort`) of a cell's V5 (m/s) or
    /// P(>5) by [`Measure`]: a value on a boundary is in the upper class.
    pub fn comfort_class(&self, v5_m_s: f64, p_exceed_5: f64) -> usize {
        let x = match self.measure {
            Measure::V5 => v5_m_s,
            Measure::PExceed5 => p_exceed_5,
        };
        self.comfort_upper.iter().take_while(|&&u| x >= u).count()
    }

    /// The safety class (index into `safety`, 0 = safe).
    pub fn safety_class(&self, p_exceed_15: f64, p_exceed_20: f64) -> usize {
        match self.measure {
            Measure::V5 if p_exceed_20 > LAWSON_SAFETY_P => 2,
            Measure::V5 if p_exceed_15 > LAWSON_SAFETY_P => 1,
            Measure::V5 => 0,
            Measure::PExceed5 => [0.0005, 0.003]
                .iter()
                .take_while(|&&u| p_exceed_15 >= u)
                .count(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classes_follow_the_published_thresholds() {
        let l = scheme(Criteria::LawsonLddc).unwrap();
        let v5: Vec<usize> = [3.99, 4.0, 7.9, 9.99, 10.0, 30.0]
            .iter()
            .map(|&v| l.comfort_class(v, 0.0))
            .collect();
        assert_eq!(v5, [0, 1, 2, 3, 4, 4]);
        assert_eq!(l.safety_class(0.00022, 0.0), 0);
        assert_eq!(l.safety_class(0.00023, 0.0), 1);
        assert_eq!(l.safety_class(0.01, 0.00023), 2);
        let c = scheme(Criteria::LawsonCityOfLondon).unwrap();
        assert_eq!(c.comfort_class(2.4, 0.0), 0);
        assert_eq!(c.comfort_class(8.0, 0.0), 4);
        let n = scheme(Criteria::Nen8100).unwrap();
        let p: Vec<usize> = [0.02, 0.025, 0.07, 0.15, 0.2]
            .iter()
            .map(|&p| n.comfort_class(99.0, p))
            .collect();
        assert_eq!(p, [0, 1, 2, 3, 4]);
        assert_eq!(n.safety_class(0.0004, 1.0), 0);
        assert_eq!(n.safety_class(0.001, 0.0), 1);
        assert_eq!(n.safety_class(0.003, 0.0), 2);
        assert_eq!(scheme(Criteria::Davenport).unwrap_err().at, "criteria");
    }
}
