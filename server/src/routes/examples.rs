//! Example bodies that the OpenAPI annotations show (`example = …`); the
//! tests parse them, so the document's examples are valid requests.

use serde_json::{Value, json};

/// A Scenario for `POST /v1/jobs`: the README's quick example (a south-west
/// wind around the sample stadium, a short coarse run) with every section.
pub fn scenario() -> Value {
    json!({
        "model_id": "0193a2f0-7c1e-7d2a-9f00-5b1c2d3e4f50",
        "name": "SW 10 m/s",
        "wind": {
            "speed_m_s": 10.0,
            "direction_deg": 225.0,
            "reference_height_m": 10.0,
            "profile": {"kind": "log", "roughness_length_m": 0.3}
        },
        "air": {"temperature_c": 25.0, "pressure_pa": 101325.0, "lapse_rate_k_per_km": 6.5},
        "resolution": {"target_particles": 80000},
        "domain": {"upstream_m": null, "downstream_m": null, "lateral_m": null, "height_m": null},
        "duration_s": 5.0,
        "outputs": {
            "snapshot_interval_s": 1.0,
            "slice_heights_m": [2.0, 12.0],
            "vertical_slices": [{"axis": "y", "offset_m": 0.0}],
            "point_cloud_stride": 8,
            "probes": [{"name": "pitch_centre", "position_m": [0.0, 0.0, 2.0]}]
        },
        "backend": "auto"
    })
}

/// A Scenario for `POST /v1/comparisons`: the stadium's scenario with an
/// aspirator and a fan, midges released south of it and two zones.
pub fn comparison() -> Value {
    let mut s = scenario();
    s["name"] = json!("SW 10 m/s, aspirators");
    s["devices"] = json!([
        {"name": "fan_n1", "kind": "fan", "box_m": {"min": [-20.0, 60.0, 2.0], "max": [-10.0, 64.0, 6.0]},
         "velocity_m_s": [0.0, -4.0, 0.0]},
        {"name": "asp_1", "kind": "aspirator", "box_m": {"min": [90.0, -10.0, 1.0], "max": [96.0, 10.0, 5.0]},
         "flow_m3_s": 25.0}
    ]);
    s["tracers"] = json!({
        "releases": [{"name": "midges_south", "box_m": {"min": [-300.0, -250.0, 0.5], "max": [-200.0, 250.0, 6.0]},
                      "count": 20000, "start_s": 0.0, "end_s": 3.0}],
        "zones": [{"name": "bowl", "box_m": {"min": [-80.0, -55.0, 0.0], "max": [80.0, 55.0, 25.0]}},
                  {"name": "inside", "inside_model": true}]
    });
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scenario_example_is_a_valid_scenario() {
        let parsed = aerosph_api::Scenario::parse(scenario());
        assert!(parsed.is_ok(), "{parsed:?}");
    }

    #[test]
    fn the_comparison_example_has_devices_tracers_and_zones() {
        let parsed = aerosph_api::Scenario::parse(comparison());
        let s = parsed.unwrap_or_else(|e| panic!("{e:?}"));
        assert_eq!(s.devices.len(), 2);
        assert_eq!(s.tracers.map(|t| t.zones.len()), Some(2));
    }
}
