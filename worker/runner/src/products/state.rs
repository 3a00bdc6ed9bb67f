//! What a checkpoint keeps of the field products: the averages' sums, the
//! probes' series, the frozen slice extent and the last snapshot's grids
//! (the stand-in average of a run with none in its window), so that a
//! resumed job's averages and `summary.json` cover the whole run.

use aerosph_fields::average::TimeAverager;
use aerosph_fields::{Grid, ProbeRecorder};
use serde::{Deserialize, Serialize};

use super::Products;

/// A grid with its field values as f32 bit patterns: exact, and NaN (a
/// cell that is not fluid) survives JSON.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StoredGrid {
    /// The grid without field values.
    pub grid: Grid,
    /// (name, unit, values' bits) of each field.
    pub fields: Vec<(String, String, Vec<u32>)>,
}

impl StoredGrid {
    fn from_grid(g: &Grid) -> StoredGrid {
        let fields = g
            .fields
            .iter()
            .map(|f| {
                let bits = f.values.iter().map(|v| v.to_bits()).collect();
                (f.name.clone(), f.unit.clone(), bits)
            })
            .collect();
        StoredGrid {
            grid: Grid {
                fields: Vec::new(),
                ..g.clone()
            },
            fields,
        }
    }

    fn into_grid(self) -> Grid {
        let fields = self
            .fields
            .into_iter()
            .map(|(name, unit, bits)| aerosph_fields::GridField {
                name,
                unit,
                values: bits.into_iter().map(f32::from_bits).collect(),
            })
            .collect();
        Grid {
            fields,
            ..self.grid
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProductsState {
    pub bounds: Option<([f64; 3], [f64; 3])>,
    pub probes: ProbeRecorder,
    pub averager: TimeAverager,
    pub snapshots: u64,
    pub last_grids: Vec<StoredGrid>,
}

impl Products {
    /// The accumulated state, for a checkpoint.
    pub fn state(&self) -> ProductsState {
        ProductsState {
            bounds: self.cfg.bounds,
            probes: self.probes.clone(),
            averager: self.averager.clone(),
            snapshots: self.snapshots,
            last_grids: self.last_grids.iter().map(StoredGrid::from_grid).collect(),
        }
    }

    /// Continues from a checkpoint's state (the configuration stays this
    /// job's own).
    pub fn restore(&mut self, s: ProductsState) {
        self.cfg.bounds = s.bounds;
        self.probes = s.probes;
        self.averager = s.averager;
        self.snapshots = s.snapshots;
        self.last_grids = s
            .last_grids
            .into_iter()
            .map(StoredGrid::into_grid)
            .collect();
    }
}
