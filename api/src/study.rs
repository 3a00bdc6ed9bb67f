//! Comfort studies (API.md v1.1): the site's wind climate and the comfort
//! criteria. The study request, its states and its listing join these here.

use serde::{Deserialize, Serialize};

/// The wind statistics of one direction sector at the site.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct SectorClimate {
    /// Centre of the sector, degrees clockwise from north, where the wind comes from.
    pub direction_deg: f64,
    /// Fraction of the time the wind blows from this sector (all sectors sum to 1).
    pub frequency: f64,
    /// Weibull scale A of the hourly mean speed at the reference height, m/s.
    pub weibull_a_m_s: f64,
    /// Weibull shape k (> 0).
    pub weibull_k: f64,
}

/// The site's wind climate per sector at one reference height.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct Climate {
    /// Height of the statistics above the ground, m (10 m for most weather stations).
    pub reference_height_m: f64,
    pub sectors: Vec<SectorClimate>,
}

/// The comfort and safety criteria a study applies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum Criteria {
    /// Lawson LDDC: V5 classes sitting … uncomfortable, two safety limits.
    LawsonLddc,
    /// The City of London's variant of Lawson (five comfort classes).
    LawsonCityOfLondon,
    /// NEN 8100: classes A–E by P(U > 5 m/s), danger by P(U > 15 m/s).
    Nen8100,
    /// Davenport (1972) by the speed exceeded 5 % of the time (see aerosph-comfort).
    Davenport,
}

impl Criteria {
    pub const ALL: [Criteria; 4] = [
        Criteria::LawsonLddc,
        Criteria::LawsonCityOfLondon,
        Criteria::Nen8100,
        Criteria::Davenport,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            Criteria::LawsonLddc => "lawson_lddc",
            Criteria::LawsonCityOfLondon => "lawson_city_of_london",
            Criteria::Nen8100 => "nen8100",
            Criteria::Davenport => "davenport",
        }
    }

    /// Whether the criteria judge gusts (the aggregation then multiplies
    /// each cell's ratio by its gust factor).
    pub fn uses_gusts(self) -> bool {
        matches!(self, Criteria::LawsonLddc | Criteria::LawsonCityOfLondon)
    }
}

impl std::str::FromStr for Criteria {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Criteria::ALL
            .into_iter()
            .find(|c| c.as_str() == s)
            .ok_or_else(|| {
                format!(
                    "unknown criteria {s:?} (lawson_lddc, lawson_city_of_london, nen8100 or davenport)"
                )
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn criteria_names_round_trip_on_the_wire() {
        for c in Criteria::ALL {
            let json = serde_json::to_string(&c).unwrap();
            assert_eq!(json, format!("\"{}\"", c.as_str()));
            assert_eq!(c.as_str().parse::<Criteria>().unwrap(), c);
        }
        assert!("lawson".parse::<Criteria>().is_err());
    }
}
