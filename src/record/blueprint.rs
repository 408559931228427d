//! The viewer layout (blueprint), written into the recording.

use nalgebra::Vector3;
use rerun::blueprint::components::{PanelState, PlayState};
use rerun::blueprint::{
    BarChartView, Blueprint, BlueprintActivation, BlueprintPanel, ContainerLike, Horizontal,
    SelectionPanel, Spatial3DView, Tabs, TextDocumentView, TextLogView, TimePanel, TimeSeriesView,
    Vertical, Visualizer, VisualizerComponentMapping,
};
use rerun::external::re_log_types::BlueprintActivationCommand;
use rerun::external::re_sdk_types::blueprint::archetypes::EyeControls3D;
use rerun::log::{Chunk, LogMsg};
use rerun::{ComponentIdentifier, Points3D, RecordingStreamBuilder, RecordingStreamError};

use super::recorder::Coloring;
use super::*;

/// The viewer layout: 3D view(s) on the left, energy and `dt` plots and text on the right;
/// with `fracture` a "Debris" 3D view below them (the debris and the rigid bodies, without the
/// body) and a "Debris" tab of plots of its count, mass and kinetic energy.
pub(super) fn build_blueprint(colorings: &[Coloring], fracture: bool) -> Blueprint {
    let world = format!("/{WORLD_PATH}");
    let default_name = colorings
        .first()
        .map_or_else(|| "3D".to_owned(), |c| format!("3D: {}", c.field));
    let mut views: Vec<ContainerLike> = vec![Spatial3DView::new(default_name)
        .with_origin(world.as_str())
        .with_contents(["$origin/**", &format!("- /{DEBRIS_PATH}")])
        .into()];
    for coloring in colorings {
        let Some(archetype) = coloring.variant else {
            continue;
        };
        let mapping = VisualizerComponentMapping::new_source_component(
            Points3D::descriptor_colors().component.as_str(),
            format!("{}:colors", archetype.as_str()),
        );
        views.push(
            Spatial3DView::new(format!("3D: {}", coloring.field))
                .with_origin(world.as_str())
                .with_contents([
                    "$origin/**",
                    &format!("- /{FE_SURFACE_PATH}"),
                    &format!("- /{DEBRIS_PATH}"),
                ])
                .with_override(
                    format!("/{POINTS_PATH}").as_str(),
                    Visualizer::new("Points3D").with_mappings([mapping.into()]),
                )
                .into(),
        );
    }
    let energy =
        TimeSeriesView::new("Energy").with_origin(format!("/{METRICS_PATH}/energy").as_str());
    let dt = TimeSeriesView::new("dt").with_origin(format!("/{METRICS_PATH}/dt").as_str());
    let other_metrics = TimeSeriesView::new("Other metrics")
        .with_origin(format!("/{METRICS_PATH}").as_str())
        .with_contents([
            "$origin/**",
            "- $origin/energy/**",
            "- $origin/dt",
            &format!("- /{DEBRIS_SERIES_PATH}/**"),
        ]);
    let mut tabs: Vec<ContainerLike> = vec![
        TextDocumentView::new("Run metadata")
            .with_origin(format!("/{RUN_METADATA_PATH}").as_str())
            .into(),
        TextLogView::new("Events")
            .with_origin(format!("/{EVENTS_PATH}").as_str())
            .into(),
        other_metrics.into(),
        BarChartView::new("Fragment masses")
            .with_origin(format!("/{FRAGMENT_HISTOGRAM_PATH}").as_str())
            .into(),
        TextDocumentView::new("Scenario")
            .with_origin(format!("/{SCENARIO_PATH}").as_str())
            .into(),
    ];
    if fracture {
        // One plot per series: a count, a mass and an energy share no scale.
        let plot = |name: &str, series: &str| -> ContainerLike {
            TimeSeriesView::new(name)
                .with_origin(format!("/{DEBRIS_SERIES_PATH}/{series}").as_str())
                .into()
        };
        tabs.insert(
            2,
            Vertical::new([
                plot("Debris count", "count"),
                plot("Debris mass (kg)", "mass"),
                plot("Debris kinetic energy (J)", "kinetic_energy"),
            ])
            .with_name("Debris")
            .into(),
        );
    }
    let texts = Tabs::new(tabs);
    let right =
        Vertical::new([energy.into(), dt.into(), texts.into()]).with_row_shares([2.0, 1.0, 1.2]);
    // With fracture the debris view sits below the body's tabs, so both are in sight.
    let left: ContainerLike = if fracture {
        let debris = Spatial3DView::new("Debris")
            .with_origin(world.as_str())
            .with_contents([format!("/{DEBRIS_PATH}"), format!("/{RIGID_PATH}/**")]);
        Vertical::new([Tabs::new(views).into(), debris.into()])
            .with_row_shares([3.0, 2.0])
            .into()
    } else {
        Tabs::new(views).into()
    };
    let root = Horizontal::new([left, right.into()]).with_column_shares([3.0, 2.0]);
    Blueprint::new(root)
        .with_auto_views(false)
        .with_blueprint_panel(BlueprintPanel::from_state(PanelState::Collapsed))
        .with_selection_panel(SelectionPanel::from_state(PanelState::Collapsed))
        .with_time_panel(
            // Following: the time cursor goes to the newest data, the end of a file (its last
            // frame, where the debris is) or the present of a live run.
            TimePanel::new()
                .with_timeline(SIM_TIME_TIMELINE)
                .with_state(PanelState::Collapsed)
                .with_play_state(PlayState::Following),
        )
}

/// Where the 3D views look from at the start: at the body's bounding box from the front
/// right, a little above, far enough that the box's bounding sphere fits the view.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Eye {
    pub(super) position: [f32; 3],
    pub(super) look_target: [f32; 3],
}

impl Eye {
    /// The eye for a body in the box `[lo, hi]`, or none for an empty or non-finite box.
    pub(super) fn framing(lo: [f32; 3], hi: [f32; 3]) -> Option<Eye> {
        let centre = Vector3::from(lo).lerp(&Vector3::from(hi), 0.5);
        let radius = 0.5 * (Vector3::from(hi) - Vector3::from(lo)).norm();
        if !(radius.is_finite() && radius > 0.0 && centre.iter().all(|c| c.is_finite())) {
            return None;
        }
        // The viewer's vertical field of view is about 55°: a sphere of radius r fills it
        // from r / sin(27.5°) = 2.17 r; a little farther leaves a margin.
        let direction = Vector3::new(1.0f32, -1.6, 0.9).normalize();
        Some(Eye {
            position: (centre + 2.4 * radius * direction).into(),
            look_target: centre.into(),
        })
    }
}

/// The blueprint as the messages the viewer takes, with `eye` set on every 3D view, and the
/// command that activates it. The Rust blueprint builder of Rerun 0.36 has no eye controls, so
/// the blueprint is built into memory, its 3D views (`view/<id>` with class "3D") are found,
/// and an `EyeControls3D` property is logged for each into the same blueprint store, as the
/// Python SDK's `Spatial3DView(eye_controls=...)` does.
pub(super) fn blueprint_messages(
    blueprint: &Blueprint,
    app_id: &rerun::ApplicationId,
    eye: Option<Eye>,
    path: &Path,
) -> Result<(Vec<LogMsg>, BlueprintActivationCommand), RecordError> {
    let stream_err = |source: RecordingStreamError| RecordError::Create {
        path: path.to_path_buf(),
        source: Box::new(source),
    };
    let flush_err = |source| RecordError::Flush {
        path: path.to_path_buf(),
        source,
    };
    let (capture, storage) = RecordingStreamBuilder::new(app_id.clone())
        .memory()
        .map_err(stream_err)?;
    blueprint
        .send(
            &capture,
            BlueprintActivation {
                make_active: true,
                make_default: true,
            },
        )
        .map_err(stream_err)?;
    capture.flush_blocking().map_err(flush_err)?;
    let mut messages = Vec::new();
    let mut activation = None;
    for message in storage.take() {
        match message {
            LogMsg::BlueprintActivationCommand(command) => activation = Some(command),
            m if m.store_id().is_blueprint() => messages.push(m),
            _ => {}
        }
    }
    let activation = activation.ok_or_else(|| RecordError::InvalidData {
        path: path.to_path_buf(),
        message: "the blueprint came without its activation command".to_owned(),
    })?;
    let Some(eye) = eye else {
        return Ok((messages, activation));
    };
    let class = ComponentIdentifier::from("ViewBlueprint:class_identifier");
    let views: Vec<String> = messages
        .iter()
        .filter_map(|m| match m {
            LogMsg::ArrowMsg(_, arrow) => Chunk::from_arrow_msg(arrow).ok(),
            _ => None,
        })
        .filter(|chunk| {
            chunk
                .iter_slices::<String>(class)
                .any(|names| names.iter().any(|n| n.as_str() == "3D"))
        })
        .map(|chunk| chunk.entity_path().to_string())
        .collect();
    let (eyes, eye_storage) = RecordingStreamBuilder::new(app_id.clone())
        .recording_id(activation.blueprint_id.recording_id().clone())
        .blueprint()
        .memory()
        .map_err(stream_err)?;
    eyes.set_time_sequence("blueprint", 0);
    for view in &views {
        eyes.log(
            format!("{}/EyeControls3D", view.trim_start_matches('/')),
            &EyeControls3D::new()
                .with_position(eye.position)
                .with_look_target(eye.look_target)
                .with_eye_up([0.0, 0.0, 1.0]),
        )
        .map_err(stream_err)?;
    }
    eyes.flush_blocking().map_err(flush_err)?;
    messages.extend(
        eye_storage
            .take()
            .into_iter()
            .filter(|m| matches!(m, LogMsg::ArrowMsg(..))),
    );
    Ok((messages, activation))
}
