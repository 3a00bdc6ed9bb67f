//! The scenario's ventilation devices (API.md v1.1, "Passive tracers and
//! devices"): fans, which drive the air in a box toward a velocity, and
//! aspirators, which remove a volume flow of air from a box. Boxes are in
//! the model frame. (`Device` is the backend a job asks for; these are
//! `VentilationDevice`s, wire field `devices`.)
//!
//! Checked here: the kind's own field present and the other absent, the
//! numbers finite and bounded, boxes with min < max, names unique, at most
//! [`MAX_DEVICES`]. Checked at submit by the server, which knows the
//! domain and the model: a box inside the domain and clear of the model.

use serde::{Deserialize, Serialize};

use crate::validate::Checker;

/// Most devices one scenario may have (the solver takes at most this many
/// fans and as many aspirators: `aerosph_sph::devices::MAX_FANS`).
pub const MAX_DEVICES: usize = 16;
/// Longest device name, bytes.
pub const MAX_DEVICE_NAME_LEN: usize = 64;
/// Fastest fan velocity accepted, m/s.
pub const MAX_FAN_SPEED_M_S: f64 = 50.0;
/// Largest aspirator flow accepted, m³/s.
pub const MAX_FLOW_M3_S: f64 = 10_000.0;
/// Largest |coordinate| of a device box, m.
pub const MAX_COORD_M: f64 = 100_000.0;

/// What a device does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum VentilationKind {
    Fan,
    Aspirator,
}

/// An axis-aligned box in the model frame, m.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct DeviceBox {
    pub min: [f64; 3],
    pub max: [f64; 3],
}

/// One fan or aspirator.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct VentilationDevice {
    /// Unique within the scenario, 1–64 bytes; the summary's key.
    pub name: String,
    pub kind: VentilationKind,
    /// Where it acts, model frame, m.
    pub box_m: DeviceBox,
    /// Fans only: the velocity the air in the box is driven toward, m/s
    /// (model frame, |v| ≤ 50).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity_m_s: Option<[f64; 3]>,
    /// Aspirators only: the volume flow removed, m³/s (0 < q ≤ 10⁴).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flow_m3_s: Option<f64>,
}

/// Checks the list (`devices[k].field` paths).
pub(crate) fn check(devices: &[VentilationDevice], c: &mut Checker<'_>) {
    if devices.len() > MAX_DEVICES {
        c.errors.push(
            "devices",
            format!("at most {MAX_DEVICES} devices, got {}", devices.len()),
        );
        return;
    }
    for (k, d) in devices.iter().enumerate() {
        let at = |f: &str| format!("devices[{k}].{f}");
        if d.name.is_empty() || d.name.len() > MAX_DEVICE_NAME_LEN {
            c.errors.push(
                at("name"),
                format!("must be 1 to {MAX_DEVICE_NAME_LEN} bytes"),
            );
        } else if devices[..k].iter().any(|e| e.name == d.name) {
            c.errors
                .push(at("name"), format!("{:?} names an earlier device", d.name));
        }
        check_box(&d.box_m, &at("box_m"), c);
        match d.kind {
            VentilationKind::Fan => {
                match d.velocity_m_s {
                    None => c
                        .errors
                        .push(at("velocity_m_s"), "a fan needs velocity_m_s"),
                    Some(v) => check_velocity(v, &at("velocity_m_s"), c),
                }
                if d.flow_m3_s.is_some() {
                    c.errors
                        .push(at("flow_m3_s"), "only an aspirator has flow_m3_s");
                }
            }
            VentilationKind::Aspirator => {
                match d.flow_m3_s {
                    None => c
                        .errors
                        .push(at("flow_m3_s"), "an aspirator needs flow_m3_s"),
                    Some(q) => c.in_open_closed(&at("flow_m3_s"), q, 0.0, MAX_FLOW_M3_S, "m³/s"),
                }
                if d.velocity_m_s.is_some() {
                    c.errors
                        .push(at("velocity_m_s"), "only a fan has velocity_m_s");
                }
            }
        }
    }
}

fn check_box(b: &DeviceBox, field: &str, c: &mut Checker<'_>) {
    for a in 0..3 {
        let (lo, hi) = (b.min[a], b.max[a]);
        let ok =
            c.finite(&format!("{field}.min[{a}]"), lo) & c.finite(&format!("{field}.max[{a}]"), hi);
        if !ok {
            continue;
        }
        if lo.abs() > MAX_COORD_M || hi.abs() > MAX_COORD_M {
            c.errors.push(
                format!("{field}.max[{a}]"),
                format!("coordinates must be within ±{MAX_COORD_M} m"),
            );
        } else if lo >= hi {
            c.errors.push(
                format!("{field}.max[{a}]"),
                format!("must be greater than min[{a}] ({lo} m), got {hi}"),
            );
        }
    }
}

fn check_velocity(v: [f64; 3], field: &str, c: &mut Checker<'_>) {
    if !v.iter().all(|x| x.is_finite()) {
        c.errors.push(field, "must be three finite numbers");
        return;
    }
    let speed = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    if speed > MAX_FAN_SPEED_M_S {
        c.errors.push(
            field,
            format!("speed must be at most {MAX_FAN_SPEED_M_S} m/s, got {speed:.3}"),
        );
    }
}

#[cfg(test)]
mod tests {
    use crate::scenario::Scenario;
    use serde_json::json;

    fn with(devices: serde_json::Value) -> Result<Scenario, crate::ValidationErrors> {
        Scenario::parse(json!({
            "model_id": "00000000-0000-0000-0000-000000000001",
            "wind": {"speed_m_s": 5.0, "direction_deg": 270.0},
            "duration_s": 10.0,
            "devices": devices,
        }))
    }

    fn first(devices: serde_json::Value) -> String {
        match with(devices) {
            Ok(_) => panic!("accepted"),
            Err(e) => e.first_field().unwrap_or_default().to_string(),
        }
    }

    fn fan(name: &str) -> serde_json::Value {
        json!({"name": name, "kind": "fan", "box_m": {"min": [0, 0, 10], "max": [4, 4, 12]},
               "velocity_m_s": [0, -4, 0]})
    }

    fn asp(name: &str, flow: serde_json::Value) -> serde_json::Value {
        json!({"name": name, "kind": "aspirator", "box_m": {"min": [0, 0, 1], "max": [2, 2, 3]},
               "flow_m3_s": flow})
    }

    #[test]
    fn the_contract_example_parses_and_round_trips() {
        let s = with(json!([fan("fan_n1"), asp("asp_1", json!(25.0))]))
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(s.devices.len(), 2);
        assert_eq!(s.devices[1].flow_m3_s, Some(25.0));
        let back = serde_json::to_value(&s).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(back["devices"][0]["kind"], "fan");
        assert!(back["devices"][0].get("flow_m3_s").is_none());
        // No devices: the field is left out, as before v1.1.
        let none = with(json!([])).unwrap_or_else(|e| panic!("{e}"));
        let v = serde_json::to_value(&none).unwrap_or_else(|e| panic!("{e}"));
        assert!(v.get("devices").is_none());
    }

    #[test]
    fn bad_devices_name_their_field() {
        assert_eq!(
            first(json!([fan("a"), asp("b", json!(0.0))])),
            "devices[1].flow_m3_s"
        );
        assert_eq!(
            first(json!([fan("a"), asp("b", json!(1e9))])),
            "devices[1].flow_m3_s"
        );
        assert_eq!(first(json!([fan("a"), fan("a")])), "devices[1].name");
        let mut f = fan("a");
        f["box_m"]["max"][2] = json!(9.0);
        assert_eq!(first(json!([f])), "devices[0].box_m.max[2]");
        let mut f = fan("a");
        f["velocity_m_s"] = json!([0, 80, 0]);
        assert_eq!(first(json!([f])), "devices[0].velocity_m_s");
        let mut f = fan("a");
        if let Some(o) = f.as_object_mut() {
            o.remove("velocity_m_s");
        }
        assert_eq!(first(json!([f])), "devices[0].velocity_m_s");
        let mut a = asp("a", json!(3.0));
        a["velocity_m_s"] = json!([1, 0, 0]);
        assert_eq!(first(json!([a])), "devices[0].velocity_m_s");
        assert_eq!(
            first(json!([{"name": "x", "kind": "heater",
            "box_m": {"min": [0, 0, 0], "max": [1, 1, 1]}}])),
            "devices[0].kind"
        );
        let many: Vec<_> = (0..17).map(|k| fan(&format!("f{k}"))).collect();
        assert_eq!(first(json!(many)), "devices");
    }
}
