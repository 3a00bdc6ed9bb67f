//! The job's `fields/pedestrian.json` ([`PedestrianField`], API.md v1.1
//! comfort studies): the time-averaged `pedestrian` slice as numbers, in the
//! model frame, for a study's aggregation to read.

use aerosph_api::{PEDESTRIAN_FIELD_ARTIFACT, PEDESTRIAN_FIELD_VERSION, PedestrianField};
use aerosph_fields::{CellClass, Grid};

use super::PEDESTRIAN_SLICE;

/// What the field records about the run besides the grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PedestrianMeta {
    /// The scenario's `wind.direction_deg`.
    pub wind_direction_deg: f64,
    /// The scenario's `wind.speed_m_s` (U_ref).
    pub reference_speed_m_s: f64,
    /// The scenario's `wind.reference_height_m`.
    pub reference_height_m: f64,
    /// The plane's height above ground, m.
    pub height_m: f64,
}

/// The mean pedestrian grid among `means` as a [`PedestrianField`];
/// `None` when the run produced none (the plane missed the domain).
/// Cells that are not fluid, or hold no finite mean, are `None`; so are
/// those cells of `gem` (the statistics' gust-equivalent mean speed, row
/// for row as the mean grid), which is dropped whole if its size differs.
pub fn from_means(
    means: &[Grid],
    gem: Option<&[f32]>,
    meta: PedestrianMeta,
    samples: u32,
) -> Option<PedestrianField> {
    let name = format!("mean_{PEDESTRIAN_SLICE}");
    let g = means.iter().find(|g| g.name == name)?;
    let speed = g.fields.iter().find(|f| f.name == "mean_speed")?;
    let fluid = |values: &[f32]| -> Vec<Option<f32>> {
        values
            .iter()
            .zip(&g.cells)
            .map(|(&v, &c)| (c == CellClass::Fluid && v.is_finite()).then_some(v))
            .collect()
    };
    let mean_speed_m_s = fluid(&speed.values);
    let gem_m_s = gem.filter(|v| v.len() == speed.values.len()).map(fluid);
    Some(PedestrianField {
        version: PEDESTRIAN_FIELD_VERSION,
        wind_direction_deg: meta.wind_direction_deg,
        reference_speed_m_s: meta.reference_speed_m_s,
        reference_height_m: meta.reference_height_m,
        height_m: meta.height_m,
        origin_m: g.origin,
        u_axis: g.u_axis,
        v_axis: g.v_axis,
        cell_m: g.cell_size,
        columns: g.columns as u32,
        rows: g.rows as u32,
        mean_speed_m_s,
        gem_m_s,
        samples,
    })
}

/// The artifact's name and bytes.
pub fn encode(field: &PedestrianField) -> (&'static str, Vec<u8>) {
    // Serialising plain numbers and options cannot fail.
    let bytes = serde_json::to_vec(field).unwrap_or_default();
    (PEDESTRIAN_FIELD_ARTIFACT, bytes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use aerosph_fields::GridField;

    fn grid() -> Grid {
        Grid {
            name: "mean_pedestrian".into(),
            plane_label: "z = 1.75 m above ground".into(),
            axis_names: ['x', 'y'],
            origin: [-4.0, -2.0, 1.75],
            u_axis: [1.0, 0.0, 0.0],
            v_axis: [0.0, 1.0, 0.0],
            cell_size: 2.0,
            columns: 3,
            rows: 2,
            fields: vec![GridField {
                name: "mean_speed".into(),
                unit: "m/s".into(),
                values: vec![1.0, f32::NAN, 3.0, 4.0, 5.0, 6.5],
            }],
            cells: vec![
                CellClass::Fluid,
                CellClass::Fluid,
                CellClass::Solid,
                CellClass::Fluid,
                CellClass::Empty,
                CellClass::Fluid,
            ],
            sim_time_s: 4.0,
        }
    }

    #[test]
    fn the_mean_pedestrian_grid_reads_back_with_its_shape_and_values() {
        let meta = PedestrianMeta {
            wind_direction_deg: 90.0,
            reference_speed_m_s: 8.0,
            reference_height_m: 10.0,
            height_m: 1.75,
        };
        let f = from_means(&[grid()], None, meta, 5).unwrap();
        let (name, bytes) = encode(&f);
        assert_eq!(name, "fields/pedestrian.json");
        let back: PedestrianField = serde_json::from_slice(&bytes).unwrap();
        back.check().unwrap();
        assert_eq!((back.columns, back.rows, back.samples), (3, 2, 5));
        assert_eq!(
            back.mean_speed_m_s,
            [Some(1.0), None, None, Some(4.0), None, Some(6.5)]
        );
        assert_eq!(back.cell_centre(2, 1), [1.0, 1.0, 1.75]);
        assert_eq!(back.wind_direction_deg, 90.0);
        assert_eq!(back.gem_m_s, None);
        assert!(from_means(&[], None, meta, 0).is_none());
    }

    #[test]
    fn the_gust_speeds_follow_the_mean_grid_s_cells_or_are_dropped() {
        let meta = PedestrianMeta {
            wind_direction_deg: 0.0,
            reference_speed_m_s: 8.0,
            reference_height_m: 10.0,
            height_m: 1.75,
        };
        let gem = [2.0, 2.5, 3.0, 5.0, 6.0, f32::NAN];
        let f = from_means(&[grid()], Some(&gem), meta, 5).unwrap();
        f.check().unwrap();
        assert_eq!(
            f.gem_m_s.unwrap(),
            [Some(2.0), Some(2.5), None, Some(5.0), None, None]
        );
        let short = from_means(&[grid()], Some(&gem[..3]), meta, 5).unwrap();
        assert_eq!(short.gem_m_s, None);
    }
}
