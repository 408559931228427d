//! Reading a recording back (tests, studies): entity paths, `world/points` frames with their
//! fields, `Scalars` series and text logs on the `step` timeline.

use std::collections::{BTreeMap, BTreeSet};
use std::fs::File;
use std::io::BufReader;
use std::path::Path;

use rerun::external::re_log_encoding::DecoderApp;
use rerun::log::{Chunk, LogMsg};
use rerun::{ComponentIdentifier, Points3D, Scalars, TextLog, TimelineName};

use super::*;

/// What [`read_rrd`] found in a recording.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ReadBack {
    /// Every entity path seen in recording chunks (e.g. `"/world/points"`).
    pub entity_paths: BTreeSet<String>,
    /// `world/points` rows, sorted by step.
    pub frames: Vec<ReadFrame>,
    /// Entity path → `(step, value)` sorted by step, for every `Scalars` entity.
    pub scalars: BTreeMap<String, Vec<(i64, f64)>>,
    /// Entity path → `(step, text)` in logging order, for every `TextLog` entity.
    pub texts: BTreeMap<String, Vec<(i64, String)>>,
}

/// One `world/points` row read back, with the static fields (logged once) in every frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ReadFrame {
    /// Step of the row.
    pub step: i64,
    /// Point positions.
    pub positions: Vec<[f32; 3]>,
    /// Fields, from the `Sim:*` components.
    pub fields: BTreeMap<String, Vec<f32>>,
}

/// Reads a recording written by [`spawn`]: entity paths, `world/points` frames and every
/// `Scalars` series on the `step` timeline. Blueprint data is skipped; a file without footer is
/// read all the same.
pub fn read_rrd(path: &Path) -> Result<ReadBack, RecordError> {
    let file = File::open(path).map_err(|source| RecordError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let decode_err = |source| RecordError::Decode {
        path: path.to_path_buf(),
        source: Box::new(source),
    };
    let messages = DecoderApp::decode_eager(BufReader::new(file)).map_err(decode_err)?;
    let step = TimelineName::from(STEP_TIMELINE);
    let positions_component = Points3D::descriptor_positions().component;
    let scalars_component = Scalars::descriptor_scalars().component;
    let text_component = TextLog::descriptor_text().component;
    let points_path = format!("/{POINTS_PATH}");
    let mut read = ReadBack::default();
    let mut frames: BTreeMap<i64, ReadFrame> = BTreeMap::new();
    let mut scalars: BTreeMap<String, Vec<(i64, f64)>> = BTreeMap::new();
    let mut static_fields: BTreeMap<String, Vec<f32>> = BTreeMap::new();
    for message in messages {
        let LogMsg::ArrowMsg(store_id, arrow) = message.map_err(decode_err)? else {
            continue;
        };
        if !store_id.is_recording() {
            continue;
        }
        let chunk = Chunk::from_arrow_msg(&arrow).map_err(|source| RecordError::Chunk {
            path: path.to_path_buf(),
            source: Box::new(source),
        })?;
        let entity = chunk.entity_path().to_string();
        read.entity_paths.insert(entity.clone());
        if chunk.is_static() {
            if entity == points_path {
                for (component, field) in sim_components(&chunk) {
                    if let Some(slice) = chunk.iter_slices::<f32>(component).next() {
                        static_fields.insert(field, slice.to_vec());
                    }
                }
            }
            continue;
        }
        if entity == points_path {
            for ((time, _), slice) in chunk
                .iter_component_indices(step, positions_component)
                .zip(chunk.iter_slices::<[f32; 3]>(positions_component))
            {
                frame_entry(&mut frames, time.as_i64()).positions = slice.to_vec();
            }
            for (component, field) in sim_components(&chunk) {
                for ((time, _), slice) in chunk
                    .iter_component_indices(step, component)
                    .zip(chunk.iter_slices::<f32>(component))
                {
                    frame_entry(&mut frames, time.as_i64())
                        .fields
                        .insert(field.clone(), slice.to_vec());
                }
            }
        }
        for ((time, _), slice) in chunk
            .iter_component_indices(step, text_component)
            .zip(chunk.iter_slices::<String>(text_component))
        {
            read.texts
                .entry(entity.clone())
                .or_default()
                .extend(slice.iter().map(|t| (time.as_i64(), t.to_string())));
        }
        let series = scalars.entry(entity.clone()).or_default();
        for ((time, _), slice) in chunk
            .iter_component_indices(step, scalars_component)
            .zip(chunk.iter_slices::<f64>(scalars_component))
        {
            series.extend(slice.iter().map(|&v| (time.as_i64(), v)));
        }
        if series.is_empty() {
            scalars.remove(&entity);
        }
    }
    for series in scalars.values_mut() {
        series.sort_by_key(|&(step, _)| step);
    }
    // A static field holds in every frame.
    for frame in frames.values_mut() {
        for (field, values) in &static_fields {
            frame
                .fields
                .entry(field.clone())
                .or_insert_with(|| values.clone());
        }
    }
    read.frames = frames.into_values().collect();
    read.scalars = scalars;
    Ok(read)
}

/// The `Sim:*` components of a `world/points` chunk, with their field names.
fn sim_components(chunk: &Chunk) -> Vec<(ComponentIdentifier, String)> {
    chunk
        .component_descriptors()
        .filter(|d| d.archetype.is_some_and(|a| a.as_str() == SIM_ARCHETYPE))
        .filter_map(|d| {
            let field = d.component.as_str().strip_prefix("Sim:")?;
            Some((d.component, field.to_owned()))
        })
        .collect()
}

/// The frame read back at `step`, created empty if new.
fn frame_entry(frames: &mut BTreeMap<i64, ReadFrame>, step: i64) -> &mut ReadFrame {
    frames.entry(step).or_insert_with(|| ReadFrame {
        step,
        ..ReadFrame::default()
    })
}
