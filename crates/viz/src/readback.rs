//! Reading an `.rrd` back into a ChunkStore: which entities exist, how many rows each has on
//! each timeline, their scalar values, and whether the file ends with its footer.

use crate::error::VizError;
use rerun::ChunkStore;
use std::collections::BTreeMap;
use std::path::Path;

/// Rows of one entity.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EntityRows {
    /// Temporal rows per timeline name.
    pub rows: BTreeMap<String, usize>,
    /// Static rows.
    pub static_rows: usize,
    /// `Scalars` values by `step` time (each row's batch), when the entity has any.
    pub scalars: BTreeMap<i64, Vec<f64>>,
}

/// What a recording holds.
#[derive(Debug, Clone, Default)]
pub struct RrdSummary {
    /// The file ends with an RRD stream footer (`RRF2` `FOOT`): the writer finished.
    pub complete: bool,
    /// Number of stores (the recording and its blueprint).
    pub stores: usize,
    /// Whether a blueprint store is present.
    pub has_blueprint: bool,
    /// Entities of the recording store (not the blueprint), by path (`/action`).
    pub entities: BTreeMap<String, EntityRows>,
}

impl RrdSummary {
    /// Rows of `entity` on `timeline` (0 when absent).
    pub fn rows(&self, entity: &str, timeline: &str) -> usize {
        self.entity(entity)
            .and_then(|e| e.rows.get(timeline).copied())
            .unwrap_or(0)
    }

    /// An entity by path, with or without the leading `/`.
    pub fn entity(&self, entity: &str) -> Option<&EntityRows> {
        let key = if entity.starts_with('/') {
            entity.to_owned()
        } else {
            format!("/{entity}")
        };
        self.entities.get(&key)
    }
}

/// Reads `path`: decodes every message, loads them into ChunkStores and summarises the
/// recording store.
pub fn read_rrd(path: &Path) -> Result<RrdSummary, VizError> {
    let err = |reason: String| VizError::Read {
        path: path.to_owned(),
        reason,
    };
    let bytes = std::fs::read(path).map_err(|e| err(e.to_string()))?;
    let n = bytes.len();
    let complete = n >= 12 && &bytes[n - 12..n - 8] == b"RRF2" && &bytes[n - 8..n - 4] == b"FOOT";
    let stores =
        ChunkStore::from_rrd_reader(&rerun::ChunkStoreConfig::ALL_DISABLED, &mut &bytes[..])
            .map_err(|e| err(format!("{e:#}")))?;
    let mut summary = RrdSummary {
        complete,
        stores: stores.len(),
        ..RrdSummary::default()
    };
    let scalar_component = rerun::Scalars::descriptor_scalars().component;
    for (id, store) in &stores {
        if id.kind() == rerun::StoreKind::Blueprint {
            summary.has_blueprint = true;
            continue;
        }
        for chunk in store.iter_physical_chunks() {
            let e = summary
                .entities
                .entry(chunk.entity_path().to_string())
                .or_default();
            if chunk.is_static() {
                e.static_rows += chunk.num_rows();
                continue;
            }
            for name in chunk.timelines().keys() {
                *e.rows.entry(name.to_string()).or_default() += chunk.num_rows();
            }
            if let Some(steps) = chunk
                .timelines()
                .get(&rerun::TimelineName::from_static_str("step"))
            {
                let times = steps.times_raw().to_vec();
                for (t, v) in times.iter().zip(chunk.iter_slices::<f64>(scalar_component)) {
                    e.scalars.insert(*t, v.to_vec());
                }
            }
        }
    }
    Ok(summary)
}
