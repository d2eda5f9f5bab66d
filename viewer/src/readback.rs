//! Reading a saved `.rrd` back: which entities, timelines and rows it holds (for tests and
//! checks; the Rerun viewer itself is the way to look at a file).

use std::collections::{BTreeMap, BTreeSet};
use std::io::BufReader;
use std::path::Path;

use re_log_encoding::DecoderApp;
use rerun::log::{Chunk, LogMsg};
use rerun::{ComponentIdentifier, TimelineName};

use crate::error::{Result, ViewerError};
use crate::paths::TIMELINE_STEP;

/// What one entity holds in the recording store.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EntitySummary {
    /// Rows on timelines (temporal data).
    pub temporal_rows: usize,
    /// Rows of static data.
    pub static_rows: usize,
    /// Chunks of temporal data (one per batch sent).
    pub temporal_chunks: usize,
    /// Most rows in one temporal chunk.
    pub max_rows_per_chunk: usize,
    /// Component identifiers seen (e.g. `Scalars:scalars`, `Transform3D:quaternion`).
    pub components: BTreeSet<String>,
    /// Timeline names the entity's temporal rows carry.
    pub timelines: BTreeSet<String>,
    /// Smallest and largest `step` of its rows, when it has a `step` timeline.
    pub step_range: Option<(i64, i64)>,
}

/// Contents of an `.rrd` file.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RrdSummary {
    /// Entities of the recording store (not the blueprint), by path (`world/deck`, …, without
    /// a leading slash).
    pub entities: BTreeMap<String, EntitySummary>,
    /// Application id of the recording.
    pub application_id: Option<String>,
    /// Whether the file carries a blueprint (layout) store.
    pub has_blueprint: bool,
    /// Entity paths of the blueprint store (`viewport`, `container/…`, `view/…`).
    pub blueprint_entities: BTreeSet<String>,
    /// Whether a blueprint activation command is present.
    pub blueprint_activated: bool,
}

impl RrdSummary {
    /// Whether the recording has this entity (path with or without the leading slash).
    pub fn has(&self, path: &str) -> bool {
        self.entities.contains_key(path.trim_start_matches('/'))
    }
}

/// Decode every message of an `.rrd` file in order (streaming).
fn for_each_msg(path: &Path, mut f: impl FnMut(LogMsg) -> Result<()>) -> Result<()> {
    let file = std::fs::File::open(path).map_err(|e| read_err(path, e.to_string()))?;
    for msg in DecoderApp::decode_lazy(BufReader::new(file)) {
        f(msg.map_err(|e| read_err(path, e.to_string()))?)?;
    }
    Ok(())
}

fn read_err(path: &Path, reason: String) -> ViewerError {
    ViewerError::Read {
        path: path.display().to_string(),
        reason,
    }
}

/// Every chunk of the recording store (not the blueprint) of `entity`.
fn for_each_chunk_of(path: &Path, entity: &str, mut f: impl FnMut(&Chunk)) -> Result<()> {
    let entity = entity.trim_start_matches('/');
    for_each_msg(path, |msg| {
        if let LogMsg::ArrowMsg(store, arrow) = msg {
            if store.is_blueprint() {
                return Ok(());
            }
            let chunk = Chunk::from_arrow_msg(&arrow).map_err(|e| read_err(path, e.to_string()))?;
            if chunk.entity_path().to_string().trim_start_matches('/') == entity {
                f(&chunk);
            }
        }
        Ok(())
    })
}

macro_rules! rows_reader {
    ($(#[$doc:meta])* $name:ident, $t:ty) => {
        $(#[$doc])*
        pub fn $name(path: &Path, entity: &str, component: &str) -> Result<Vec<(i64, Vec<$t>)>> {
            let mut rows = Vec::new();
            let id = ComponentIdentifier::try_new(component)
                .map_err(|e| read_err(path, format!("component {component:?}: {e}")))?;
            for_each_chunk_of(path, entity, |c| {
                if c.is_static() {
                    return;
                }
                let steps = c.iter_component_indices(TimelineName::from(TIMELINE_STEP), id);
                for ((t, _), v) in steps.zip(c.iter_slices::<$t>(id)) {
                    rows.push((t.as_i64(), v.to_vec()));
                }
            })?;
            rows.sort_by_key(|r| r.0);
            Ok(rows)
        }
    };
}

rows_reader!(
    /// The temporal rows of one `f64` component (e.g. `Scalars:scalars`) of an entity, as
    /// (step, values), sorted by step.
    read_rrd_f64_rows,
    f64
);
rows_reader!(
    /// The temporal rows of a 3-vector `f32` component (e.g. `Transform3D:translation`,
    /// `Arrows3D:vectors`) of an entity, as (step, values), sorted by step.
    read_rrd_f32x3_rows,
    [f32; 3]
);
rows_reader!(
    /// The temporal rows of a 4-vector `f32` component (e.g. `Transform3D:quaternion`, x y z w)
    /// of an entity, as (step, values), sorted by step.
    read_rrd_f32x4_rows,
    [f32; 4]
);

/// Read an `.rrd` file completely (streaming, message by message) and summarize it.
pub fn read_rrd_summary(path: &Path) -> Result<RrdSummary> {
    let mut out = RrdSummary::default();
    for_each_msg(path, |msg| {
        match msg {
            LogMsg::SetStoreInfo(info) => {
                let id = &info.info.store_id;
                if id.is_blueprint() {
                    out.has_blueprint = true;
                } else if out.application_id.is_none() {
                    out.application_id = Some(id.application_id().to_string());
                }
            }
            LogMsg::BlueprintActivationCommand(_) => out.blueprint_activated = true,
            LogMsg::ArrowMsg(store, arrow) => {
                let chunk =
                    Chunk::from_arrow_msg(&arrow).map_err(|e| read_err(path, e.to_string()))?;
                let entity = chunk.entity_path().to_string();
                let entity = entity.trim_start_matches('/').to_string();
                if store.is_blueprint() {
                    out.blueprint_entities.insert(entity);
                    return Ok(());
                }
                let e = out.entities.entry(entity).or_default();
                if chunk.is_static() {
                    e.static_rows += chunk.num_rows();
                } else {
                    e.temporal_rows += chunk.num_rows();
                    e.temporal_chunks += 1;
                    e.max_rows_per_chunk = e.max_rows_per_chunk.max(chunk.num_rows());
                }
                for d in chunk.component_descriptors() {
                    e.components.insert(d.display_name().to_string());
                }
                for (name, col) in chunk.timelines() {
                    e.timelines.insert(name.to_string());
                    if name.as_str() == TIMELINE_STEP {
                        let r = col.time_range();
                        let (lo, hi) = (r.min().as_i64(), r.max().as_i64());
                        e.step_range = Some(match e.step_range {
                            None => (lo, hi),
                            Some((a, b)) => (a.min(lo), b.max(hi)),
                        });
                    }
                }
            }
        }
        Ok(())
    })?;
    Ok(out)
}
