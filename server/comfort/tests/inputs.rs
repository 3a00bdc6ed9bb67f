//! Bad inputs come back as errors naming their field or line (issue 18):
//! frequencies not summing to 1, k ≤ 0, an unknown criteria, duplicate
//! directions, a file that is not EPW.

mod common;

use aerosph_api::Criteria;
use aerosph_comfort::{
    ComfortError, StudyInputs, parse_epw, run, validate_climate, validate_directions,
};
use common::*;

fn ats(errors: &[aerosph_comfort::InputError]) -> Vec<&str> {
    errors.iter().map(|e| e.at.as_str()).collect()
}

#[test]
fn climate_errors_name_their_field_paths() {
    let mut c = climate(vec![
        sector(0.0, 0.5, 5.0, 2.0),
        sector(90.0, 0.3, 5.0, 2.0),
    ]);
    let e = validate_climate(&c).unwrap_err();
    assert_eq!(ats(&e), ["climate.sectors"]);
    assert!(e[0].message.contains("sum to 0.8"), "{}", e[0]);
    c.sectors.push(sector(90.0, 0.2, 0.0, -1.0));
    c.sectors.push(sector(360.0, 0.0, 5.0, 0.0));
    c.reference_height_m = 0.0;
    let e = validate_climate(&c).unwrap_err();
    assert_eq!(
        ats(&e),
        [
            "climate.reference_height_m",
            "climate.sectors[2].direction_deg",
            "climate.sectors[3].direction_deg",
            "climate.sectors[2].weibull_a_m_s",
            "climate.sectors[2].weibull_k",
            "climate.sectors[3].weibull_k",
        ]
    );
    assert!(
        e[1].message.contains("duplicates climate.sectors[1]"),
        "{}",
        e[1]
    );
    // Within the tolerance is fine.
    validate_climate(&climate(vec![
        sector(0.0, 0.505, 5.0, 2.0),
        sector(180.0, 0.5, 5.0, 2.0),
    ]))
    .unwrap();
}

#[test]
fn duplicate_directions_are_named() {
    let e = validate_directions(&[0.0, 90.0, 180.0, 90.0]).unwrap_err();
    assert_eq!(ats(&e), ["directions_deg[3]"]);
    assert_eq!(
        ats(&validate_directions(&[]).unwrap_err()),
        ["directions_deg"]
    );
    validate_directions(&[0.0, 22.5, 359.9]).unwrap();
}

#[test]
fn not_an_epw_file_is_refused_at_line_1() {
    let e = parse_epw("LOCATIONS are nice\n").unwrap_err();
    assert_eq!(e.at, "line 1");
    assert!(e.to_string().starts_with("line 1: not an EPW file"), "{e}");
}

#[test]
fn an_unknown_criteria_name_is_refused() {
    let e = "lawson".parse::<Criteria>().unwrap_err();
    assert!(e.contains("unknown criteria"), "{e}");
}

fn inputs() -> StudyInputs {
    StudyInputs {
        title: "t".into(),
        climate: climate(vec![
            sector(0.0, 0.5, 5.0, 2.0),
            sector(180.0, 0.5, 5.0, 2.0),
        ]),
        criteria: Criteria::LawsonLddc,
        directions: vec![uniform(0.0, 5.0), uniform(180.0, 5.0)],
        probes: vec![],
        areas: vec![],
        outline: vec![],
    }
}

#[test]
fn run_refuses_bad_studies_naming_every_field() {
    let mut i = inputs();
    i.criteria = Criteria::Davenport;
    i.directions[1].wind_direction_deg = 0.0;
    i.directions[0].reference_height_m = 30.0;
    i.climate.sectors[0].weibull_k = -2.0;
    i.areas.push(aerosph_comfort::ReportArea {
        name: "a".into(),
        min_m: [1.0, 1.0],
        max_m: [0.0, 2.0],
    });
    let Err(ComfortError::Input(e)) = run(&i) else {
        panic!("accepted")
    };
    assert_eq!(
        ats(&e),
        [
            "criteria",
            "climate.sectors[0].weibull_k",
            "directions[1].wind_direction_deg",
            "directions[0].reference_height_m",
            "areas[0]",
        ]
    );
    let mut i = inputs();
    i.directions[1].mean_speed_m_s.pop();
    let Err(ComfortError::Input(e)) = run(&i) else {
        panic!("accepted")
    };
    assert_eq!(ats(&e), ["directions[1]"]);
    let mut i = inputs();
    i.directions[0].mean_speed_m_s[3] = Some(f32::NAN);
    i.directions[1].gem_m_s = Some(vec![Some(-1.0); 100]);
    let Err(ComfortError::Input(e)) = run(&i) else {
        panic!("accepted")
    };
    assert_eq!(
        ats(&e),
        ["directions[0].mean_speed_m_s", "directions[1].gem_m_s"]
    );
    let mut i = inputs();
    i.directions[0].v_axis = [0.0, 0.0, 1.0];
    let Err(ComfortError::Input(e)) = run(&i) else {
        panic!("accepted")
    };
    assert_eq!(ats(&e), ["directions[0].u_axis"]);
    let mut i = inputs();
    i.directions[1].origin_m = [100.0, 100.0, 1.75];
    let Err(ComfortError::Input(e)) = run(&i) else {
        panic!("accepted")
    };
    assert_eq!(ats(&e), ["directions"]);
    assert!(run(&inputs()).is_ok());
}

#[test]
fn the_common_grid_is_bounded() {
    let big = field(0.0, [0.0, 0.0], 1.0, (1001, 1000), |_, _| Some(1.0));
    let Err(ComfortError::Input(e)) = aerosph_comfort::grid::common_grid(&[big]) else {
        panic!("accepted")
    };
    assert_eq!(ats(&e), ["directions"]);
    assert!(e[0].message.contains("1001 × 1000"), "{}", e[0]);
}
