//! The recorder thread: creates the stream with its blueprint, logs the setup statically and
//! then every frame, and closes the file with its footer.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use crossbeam::channel::Receiver;
use nalgebra::Vector3;
use rerun::external::arrow::array::Float32Array;
use rerun::sink::{FileSink, GrpcSink, GrpcSinkConnectionState};
use rerun::{
    AnnotationContext, ArchetypeName, AsComponents, BarChart, ComponentIdentifier,
    DynamicArchetype, LineStrips3D, Mesh3D, Points3D, RecordingStream, RecordingStreamBuilder,
    RecordingStreamError, Rgba32, Scalars, SeriesLines, TextDocument, TextLog, TimeColumn,
    ViewCoordinates,
};

use super::blueprint::{blueprint_messages, build_blueprint, Eye};
use super::colors::{category_color, variant_archetype_name, ColorRange, PALETTE};
use super::*;

/// How long [`Sink::FileAndLive`] waits for the viewer's gRPC connection.
pub(super) const VIEWER_CONNECT_TIMEOUT: Duration = Duration::from_secs(2);
/// How long the final flush may wait for the sinks.
const FLUSH_TIMEOUT: Duration = Duration::from_secs(120);
/// Colour of the rigid walls (outline and semi-opaque face).
const WALL_COLOR: [u8; 4] = [150, 150, 150, 110];

/// Connects to the viewer of [`Sink::FileAndLive`], waiting at most [`VIEWER_CONNECT_TIMEOUT`].
///
/// Rerun's gRPC sink retries connecting forever and, once its 100-message queue is full,
/// blocks every log call (and its own drop) until a viewer appears; with no viewer the
/// recording would hang. So the sink is only used once it is connected. A viewer that goes
/// away later makes the sink fail fast, which does not disturb the file.
fn connect_viewer(path: &Path) -> Result<GrpcSink, RecordError> {
    let no_viewer = || RecordError::NoViewer {
        path: path.to_path_buf(),
        url: rerun::DEFAULT_CONNECT_URL.to_owned(),
    };
    // Fast path: a refused TCP connection means no viewer, and dropping a never-connected
    // gRPC sink takes seconds.
    let addr = std::net::SocketAddr::from(([127, 0, 0, 1], rerun::DEFAULT_SERVER_PORT));
    std::net::TcpStream::connect_timeout(&addr, VIEWER_CONNECT_TIMEOUT).map_err(|_| no_viewer())?;
    let viewer = GrpcSink::default();
    let start = Instant::now();
    loop {
        match viewer.status() {
            GrpcSinkConnectionState::Connected => return Ok(viewer),
            GrpcSinkConnectionState::Connecting { .. }
                if start.elapsed() < VIEWER_CONNECT_TIMEOUT =>
            {
                std::thread::sleep(Duration::from_millis(20));
            }
            GrpcSinkConnectionState::Connecting { .. }
            | GrpcSinkConnectionState::Disconnected(_) => return Err(no_viewer()),
        }
    }
}

/// Recorder state, owned by the recorder thread.
pub(super) struct Recorder {
    rec: RecordingStream,
    path: PathBuf,
    live: bool,
    scenario_name: String,
    metadata: Vec<(String, String)>,
    point_count: Option<usize>,
    max_point_index: Option<u32>,
    /// The surface's triangles, logged with the first frame.
    first_triangles: Option<Vec<[u32; 3]>>,
    static_len_checks: Vec<(&'static str, usize)>,
    colorings: Vec<Coloring>,
    /// Fields logged once, static, with the first frame.
    static_fields: BTreeSet<String>,
    frames: usize,
    body_mass: f64,
    /// Running range of the debris speeds (m/s), from 0.
    debris_speed: ColorRange,
}

/// One colour field: its running range and, except for the default, its variant archetype.
pub(super) struct Coloring {
    pub(super) field: String,
    pub(super) range: ColorRange,
    pub(super) variant: Option<ArchetypeName>,
    pub(super) categorical: bool,
}

impl Recorder {
    /// Creates the stream and logs everything static.
    pub(super) fn start(sink: &Sink, setup: Setup) -> Result<Self, RecordError> {
        let path = sink.path().to_path_buf();
        let invalid = |message: String| RecordError::InvalidData {
            path: path.clone(),
            message,
        };
        let app_id = rerun::ApplicationId::try_new(setup.app_id.clone())
            .map_err(|e| invalid(format!("app_id {:?}: {e}", setup.app_id)))?;
        let mut colorings = Vec::with_capacity(setup.color_fields.len());
        let mut used_names = BTreeSet::new();
        for (i, field) in setup.color_fields.iter().enumerate() {
            if field.is_empty() {
                return Err(invalid(format!("colour field {i} has an empty name")));
            }
            let variant = if i == 0 {
                None
            } else {
                let mut name = variant_archetype_name(field);
                if !used_names.insert(name.clone()) {
                    name = format!("{name}{i}");
                    used_names.insert(name.clone());
                }
                Some(ArchetypeName::try_new(&name).map_err(|e| invalid(e.to_string()))?)
            };
            colorings.push(Coloring {
                field: field.clone(),
                range: ColorRange::default(),
                variant,
                categorical: setup.categorical_fields.contains(field),
            });
        }
        let blueprint = build_blueprint(&colorings, setup.fracture);
        let eye = Eye::framing(setup.bounds[0], setup.bounds[1]);
        let (blueprint, activation) = blueprint_messages(&blueprint, &app_id, eye, &path)?;

        let builder =
            RecordingStreamBuilder::new(app_id).recording_name(setup.scenario_name.clone());
        let live = matches!(sink, Sink::FileAndLive(_));
        let viewer = if live {
            Some(connect_viewer(&path)?)
        } else {
            None
        };
        let file_sink = FileSink::new(&path).map_err(|e| RecordError::Create {
            path: path.clone(),
            source: Box::new(e.into()),
        })?;
        let rec = match viewer {
            Some(viewer) => builder.set_sinks((file_sink, viewer)),
            None => builder.set_sinks((file_sink,)),
        }
        .map_err(|source| RecordError::Create {
            path: path.clone(),
            source: Box::new(source),
        })?;
        rec.set_log_time_enabled(false);
        rec.send_blueprint(blueprint, activation);

        let mut recorder = Self {
            rec,
            path,
            live,
            scenario_name: setup.scenario_name.clone(),
            metadata: setup.metadata.clone(),
            point_count: None,
            max_point_index: setup.surface_triangles.iter().flatten().copied().max(),
            first_triangles: (!setup.surface_triangles.is_empty())
                .then(|| setup.surface_triangles.clone()),
            static_len_checks: vec![
                ("point_radii", setup.point_radii.len()),
                ("material_ids", setup.material_ids.len()),
            ],
            colorings,
            static_fields: setup.static_fields.iter().cloned().collect(),
            frames: 0,
            body_mass: setup.body_mass,
            debris_speed: ColorRange::default(),
        };
        recorder.log_setup(setup)?;
        Ok(recorder)
    }

    /// Receives and logs messages, then finalizes the file.
    pub(super) fn run(mut self, rx: &Receiver<Message>) -> Result<RecordStats, RecordError> {
        let result = loop {
            match rx.recv() {
                Ok(Message::Frame(frame)) => {
                    if let Err(err) = self.log_frame(*frame) {
                        break Err(err);
                    }
                }
                Ok(Message::Finish { metadata }) => {
                    self.metadata.extend(metadata);
                    break self.log_metadata();
                }
                Err(crossbeam::channel::RecvError) => {
                    self.metadata.push((
                        "recorder".to_owned(),
                        "stopped: channel closed before Finish".to_owned(),
                    ));
                    break self.log_metadata();
                }
            }
        };
        let finished = self.finish();
        result.and(finished)
    }

    /// Flushes, disconnects (writes the footer) and measures the file.
    fn finish(self) -> Result<RecordStats, RecordError> {
        let Self {
            rec,
            path,
            live,
            frames,
            ..
        } = self;
        let flushed = rec.flush_with_timeout(FLUSH_TIMEOUT);
        rec.disconnect();
        drop(rec);
        if let Err(source) = flushed {
            if !live {
                return Err(RecordError::Flush { path, source });
            }
        }
        let bytes = std::fs::metadata(&path)
            .map_err(|source| RecordError::Io {
                path: path.clone(),
                source,
            })?
            .len();
        Ok(RecordStats {
            frames,
            bytes,
            path,
        })
    }

    /// Maps a logging error on `entity` to [`RecordError::Log`].
    fn log_err(&self, entity: &str) -> impl FnOnce(RecordingStreamError) -> RecordError + '_ {
        let entity = entity.to_owned();
        move |source| RecordError::Log {
            path: self.path.clone(),
            entity,
            source: Box::new(source),
        }
    }

    /// A [`RecordError::InvalidData`] for this recording.
    fn invalid(&self, message: String) -> RecordError {
        RecordError::InvalidData {
            path: self.path.clone(),
            message,
        }
    }

    /// Logs `data` at `entity` as static (timeless) data.
    fn log_static(&self, entity: &str, data: &dyn AsComponents) -> Result<(), RecordError> {
        self.rec
            .log_static(entity, data)
            .map_err(self.log_err(entity))
    }

    /// Logs everything that does not change during the run.
    fn log_setup(&mut self, setup: Setup) -> Result<(), RecordError> {
        self.log_static(WORLD_PATH, &ViewCoordinates::RIGHT_HAND_Z_UP())?;
        if setup.material_names.len() > usize::from(u16::MAX) + 1 {
            return Err(self.invalid("more than 65536 materials".to_owned()));
        }
        let classes: Vec<(u16, &str, Rgba32)> = setup
            .material_names
            .iter()
            .enumerate()
            .map(|(id, name)| {
                let [r, g, b] = PALETTE[id % PALETTE.len()];
                let id = u16::try_from(id).unwrap_or(u16::MAX);
                (id, name.as_str(), Rgba32::from_rgb(r, g, b))
            })
            .collect();
        self.log_static(WORLD_PATH, &AnnotationContext::new(classes))?;

        let mut points = Points3D::update_fields();
        if !setup.point_radii.is_empty() {
            points = points.with_radii(setup.point_radii);
        }
        if !setup.material_ids.is_empty() {
            points = points.with_class_ids(setup.material_ids);
        }
        self.log_static(POINTS_PATH, &points)?;

        for (i, wall) in setup.walls.iter().enumerate() {
            let Some(corners) = wall_corners(wall) else {
                return Err(self.invalid(format!("wall {i} has a zero or non-finite normal")));
            };
            let [r, g, b, a] = WALL_COLOR;
            let mut outline = corners.to_vec();
            outline.push(corners[0]);
            let strips = LineStrips3D::new([outline]).with_colors([Rgba32::from_rgb(r, g, b)]);
            let face = Mesh3D::new(corners)
                .with_triangle_indices([[0, 1, 2], [0, 2, 3]])
                .with_albedo_factor(Rgba32::from_unmultiplied_rgba(r, g, b, a));
            self.log_static(
                &format!("{RIGID_PATH}/wall_{i}"),
                &[&strips as &dyn AsComponents, &face],
            )?;
        }

        for (i, name) in setup.energy_series.iter().enumerate() {
            let [r, g, b] = PALETTE[i % PALETTE.len()];
            self.log_static(
                &format!("{METRICS_PATH}/energy/{name}"),
                &SeriesLines::new()
                    .with_names([name.as_str()])
                    .with_colors([Rgba32::from_rgb(r, g, b)])
                    .with_widths([2.0]),
            )?;
        }

        self.log_static(
            SCENARIO_PATH,
            &TextDocument::new(setup.scenario_text).with_media_type(rerun::MediaType::plain_text()),
        )?;
        self.log_metadata()
    }

    /// (Re-)logs the run metadata table.
    fn log_metadata(&self) -> Result<(), RecordError> {
        let markdown = metadata_markdown(&self.scenario_name, &self.metadata);
        self.log_static(RUN_METADATA_PATH, &TextDocument::from_markdown(markdown))
    }

    /// Checks a frame against the setup and against itself.
    fn validate(&mut self, frame: &Frame) -> Result<(), RecordError> {
        let n = frame.positions.len();
        match self.point_count {
            None => {
                for (what, len) in &self.static_len_checks {
                    if *len != 0 && *len != n {
                        return Err(self.invalid(format!(
                            "setup has {len} {what} but frame at step {} has {n} points",
                            frame.step
                        )));
                    }
                }
                if let Some(max) = self.max_point_index {
                    if usize::try_from(max).unwrap_or(usize::MAX) >= n {
                        return Err(self.invalid(format!(
                            "surface triangle index {max} out of range for {n} points"
                        )));
                    }
                }
                self.point_count = Some(n);
            }
            Some(expected) if expected != n => {
                return Err(self.invalid(format!(
                    "frame at step {} has {n} points, earlier frames had {expected}",
                    frame.step
                )));
            }
            Some(_) => {}
        }
        for (name, values) in &frame.fields {
            if name.is_empty() {
                return Err(self.invalid(format!("empty field name at step {}", frame.step)));
            }
            if values.len() != n {
                return Err(self.invalid(format!(
                    "field {name} has {} values for {n} points at step {}",
                    values.len(),
                    frame.step
                )));
            }
        }
        for coloring in &self.colorings {
            if !frame.fields.iter().any(|(name, _)| *name == coloring.field) {
                return Err(self.invalid(format!(
                    "colour field {} missing from frame at step {}",
                    coloring.field, frame.step
                )));
            }
        }
        let history = &frame.history;
        let samples = history.steps.len();
        if history.times.len() != samples {
            return Err(self.invalid(format!(
                "history has {samples} steps but {} times at step {}",
                history.times.len(),
                frame.step
            )));
        }
        for (name, values) in &history.series {
            if name.is_empty() {
                return Err(self.invalid(format!("empty series name at step {}", frame.step)));
            }
            if values.len() != samples {
                return Err(self.invalid(format!(
                    "series {name} has {} values for {samples} samples at step {}",
                    values.len(),
                    frame.step
                )));
            }
        }
        Ok(())
    }

    /// Logs one frame: points with fields and colours, surface mesh, history columns.
    fn log_frame(&mut self, frame: Frame) -> Result<(), RecordError> {
        self.validate(&frame)?;
        let point_count = frame.positions.len();
        let step = i64::try_from(frame.step)
            .map_err(|_| self.invalid(format!("step {} does not fit in i64", frame.step)))?;
        self.rec.set_time_sequence(STEP_TIMELINE, step);
        self.rec.set_duration_secs(SIM_TIME_TIMELINE, frame.time);

        let mut colors: Vec<Vec<Rgba32>> = Vec::with_capacity(self.colorings.len());
        for coloring in &mut self.colorings {
            let values = frame
                .fields
                .iter()
                .find(|(name, _)| *name == coloring.field)
                .map(|(_, values)| values.as_slice())
                .unwrap_or_default();
            if coloring.categorical {
                colors.push(
                    values
                        .iter()
                        .map(|&v| {
                            let [r, g, b] = category_color(v);
                            Rgba32::from_rgb(r, g, b)
                        })
                        .collect(),
                );
            } else {
                coloring.range.extend(values);
                colors.push(coloring.range.colors(values));
            }
        }

        let mut points = Points3D::update_fields().with_positions(frame.positions.iter().copied());
        if let Some(default_colors) = colors.first() {
            points = points.with_colors(default_colors.iter().copied());
        }
        // The constant fields and their colour variants go out once, static, with the first
        // frame; the others with every frame.
        let first = self.frames == 0;
        let mut sim = DynamicArchetype::new(SIM_ARCHETYPE);
        let mut constant = DynamicArchetype::new(SIM_ARCHETYPE);
        for (name, values) in frame.fields {
            let is_static = self.static_fields.contains(&name);
            if is_static && !first {
                continue;
            }
            let component = ComponentIdentifier::try_new(&name)
                .map_err(|e| self.invalid(format!("field {name:?}: {e}")))?;
            let data = Arc::new(Float32Array::from(values));
            if is_static {
                constant = constant.with_component_from_data(component, data);
            } else {
                sim = sim.with_component_from_data(component, data);
            }
        }
        let mut variants: Vec<DynamicArchetype> = Vec::new();
        let mut static_variants: Vec<DynamicArchetype> = Vec::new();
        for (coloring, colors) in self.colorings.iter().zip(&colors) {
            let Some(archetype) = coloring.variant else {
                continue;
            };
            let is_static = self.static_fields.contains(&coloring.field);
            if is_static && !first {
                continue;
            }
            let variant = DynamicArchetype::new(archetype)
                .with_component::<rerun::components::Color>("colors", colors.iter().copied());
            if is_static {
                static_variants.push(variant);
            } else {
                variants.push(variant);
            }
        }
        let mut parts: Vec<&dyn AsComponents> = vec![&points, &sim];
        parts.extend(variants.iter().map(|v| v as &dyn AsComponents));
        self.rec
            .log(POINTS_PATH, &parts)
            .map_err(self.log_err(POINTS_PATH))?;
        if first && !self.static_fields.is_empty() {
            let mut parts: Vec<&dyn AsComponents> = vec![&constant];
            parts.extend(static_variants.iter().map(|v| v as &dyn AsComponents));
            self.rec
                .log_static(POINTS_PATH, &parts)
                .map_err(self.log_err(POINTS_PATH))?;
        }

        if self.max_point_index.is_some() {
            let mut mesh = Mesh3D::update_fields().with_vertex_positions(frame.positions);
            if let Some(default_colors) = colors.first() {
                mesh = mesh.with_vertex_colors(default_colors.iter().copied());
            }
            self.rec
                .log(FE_SURFACE_PATH, &mesh)
                .map_err(self.log_err(FE_SURFACE_PATH))?;
        }

        for (k, strips) in frame.projectiles.iter().enumerate() {
            let [r, g, b, _] = WALL_COLOR;
            let path = format!("{RIGID_PATH}/projectile_{k}");
            self.rec
                .log(
                    path.as_str(),
                    &LineStrips3D::new(strips.iter().cloned())
                        .with_colors([Rgba32::from_rgb(r, g, b)]),
                )
                .map_err(self.log_err(&path))?;
        }

        let first = self.first_triangles.take();
        if let Some(triangles) = frame.surface_triangles.or(first) {
            if let Some(&bad) = triangles
                .iter()
                .flatten()
                .find(|&&i| i as usize >= point_count)
            {
                return Err(self.invalid(format!(
                    "surface triangle index {bad} out of range for {point_count} points at step {}",
                    frame.step
                )));
            }
            self.rec
                .log(
                    FE_SURFACE_PATH,
                    &Mesh3D::update_fields().with_triangle_indices(triangles),
                )
                .map_err(self.log_err(FE_SURFACE_PATH))?;
        }

        if !frame.fragments.is_empty() {
            self.log_fragments(&frame.fragments)?;
        }
        self.log_history(frame.history)?;
        self.log_events(frame.events, step, frame.time)?;
        self.frames += 1;
        Ok(())
    }

    /// Logs the fragments: the debris (every fragment but the heaviest, the body) at its
    /// centroid, sized by its mass (in screen points, so that a one-point fragment stays in
    /// sight at any zoom; the area grows as m^⅔, like a sphere's) and coloured by its speed over
    /// the running range of debris speeds from 0; the debris series (count, mass, kinetic
    /// energy); the fragment count and the mass histogram.
    fn log_fragments(
        &mut self,
        fragments: &[crate::fracture::Fragment],
    ) -> Result<(), RecordError> {
        let body = fragments
            .iter()
            .max_by(|a, b| a.mass.total_cmp(&b.mass).then(b.id.cmp(&a.id)))
            .map(|f| f.id);
        let debris: Vec<_> = fragments.iter().filter(|f| Some(f.id) != body).collect();
        let speeds: Vec<f32> = debris.iter().map(|f| f.velocity.norm() as f32).collect();
        self.debris_speed.extend(&[0.0]);
        self.debris_speed.extend(&speeds);
        let body_mass = self.body_mass.max(f64::MIN_POSITIVE);
        let centroids = Points3D::new(debris.iter().map(|f| crate::frame::to_f32(&f.centroid)))
            .with_colors(self.debris_speed.colors(&speeds))
            .with_radii(debris.iter().map(|f| {
                rerun::components::Radius::new_ui_points(
                    (2.5 + 25.0 * (f.mass / body_mass).cbrt()) as f32,
                )
            }))
            .with_labels(debris.iter().zip(&speeds).map(|(f, v)| {
                // Single points unlabelled: there may be thousands.
                if f.points > 1 {
                    format!(
                        "fragment {}: {:.3e} kg, {} points, {v:.0} m/s",
                        f.id, f.mass, f.points
                    )
                } else {
                    String::new()
                }
            }));
        self.rec
            .log(DEBRIS_PATH, &centroids)
            .map_err(self.log_err(DEBRIS_PATH))?;
        let series = [
            ("count", debris.len() as f64),
            ("mass", debris.iter().map(|f| f.mass).sum()),
            (
                "kinetic_energy",
                debris.iter().map(|f| f.kinetic_energy).sum(),
            ),
        ];
        for (name, value) in series {
            let entity = format!("{DEBRIS_SERIES_PATH}/{name}");
            self.rec
                .log(entity.as_str(), &Scalars::single(value))
                .map_err(self.log_err(&entity))?;
        }
        self.rec
            .log(
                FRAGMENT_COUNT_PATH,
                &Scalars::single(fragments.len() as f64),
            )
            .map_err(self.log_err(FRAGMENT_COUNT_PATH))?;
        let histogram = mass_histogram(fragments.iter().map(|f| f.mass), self.body_mass);
        self.rec
            .log(
                FRAGMENT_HISTOGRAM_PATH,
                &BarChart::new(histogram.as_slice()),
            )
            .map_err(self.log_err(FRAGMENT_HISTOGRAM_PATH))
    }

    /// Logs each event at its own simulated time (and the frame's step), then restores the
    /// frame's time.
    fn log_events(
        &self,
        events: Vec<(f64, String)>,
        step: i64,
        time: f64,
    ) -> Result<(), RecordError> {
        if events.is_empty() {
            return Ok(());
        }
        for (at, text) in events {
            self.rec.set_duration_secs(SIM_TIME_TIMELINE, at);
            self.rec
                .log(EVENTS_PATH, &TextLog::new(text))
                .map_err(self.log_err(EVENTS_PATH))?;
        }
        self.rec.set_time_sequence(STEP_TIMELINE, step);
        self.rec.set_duration_secs(SIM_TIME_TIMELINE, time);
        Ok(())
    }

    /// Sends every history series as columns on `step` and `sim_time`.
    fn log_history(&self, history: History) -> Result<(), RecordError> {
        if history.steps.is_empty() {
            return Ok(());
        }
        for (name, values) in history.series {
            let entity = format!("{METRICS_PATH}/{name}");
            let columns = Scalars::new(values)
                .columns_of_unit_batches()
                .map_err(|source| RecordError::Serialize {
                    path: self.path.clone(),
                    entity: entity.clone(),
                    source: Box::new(source),
                })?;
            self.rec
                .send_columns(
                    entity.as_str(),
                    [
                        TimeColumn::new_sequence(STEP_TIMELINE, history.steps.iter().copied()),
                        TimeColumn::new_duration_secs(
                            SIM_TIME_TIMELINE,
                            history.times.iter().copied(),
                        ),
                    ],
                    columns,
                )
                .map_err(self.log_err(&entity))?;
        }
        Ok(())
    }
}

/// The number of fragments per decade of mass over the body's mass `total`: bins
/// m/M ≤ 1e-5, (1e-5, 1e-4], (1e-4, 1e-3], (1e-3, 1e-2], (1e-2, 0.1], (0.1, 1].
pub fn mass_histogram(masses: impl Iterator<Item = f64>, total: f64) -> [u32; 6] {
    const EDGES: [f64; 5] = [1e-5, 1e-4, 1e-3, 1e-2, 0.1];
    let mut bins = [0u32; 6];
    for m in masses {
        let fraction = m / total;
        bins[EDGES.iter().filter(|&&edge| fraction > edge).count()] += 1;
    }
    bins
}

/// The four corners of a wall's square, counter-clockwise around its normal; `None` if the
/// normal is zero or not finite.
pub(super) fn wall_corners(wall: &Wall) -> Option<[[f32; 3]; 4]> {
    let n = Vector3::from(wall.normal);
    let len = n.norm();
    if !(len.is_finite() && len > 0.0) {
        return None;
    }
    let n = n / len;
    // Helper axis: the coordinate axis least aligned with the normal.
    let helper = if n.x.abs() <= n.y.abs() && n.x.abs() <= n.z.abs() {
        Vector3::x()
    } else if n.y.abs() <= n.z.abs() {
        Vector3::y()
    } else {
        Vector3::z()
    };
    let u = helper.cross(&n).normalize();
    let v = n.cross(&u);
    let (h, p) = (wall.half_size, Vector3::from(wall.point));
    let corner = |a: f32, b: f32| (p + h * (a * u + b * v)).into();
    Some([
        corner(-1.0, -1.0),
        corner(1.0, -1.0),
        corner(1.0, 1.0),
        corner(-1.0, 1.0),
    ])
}

/// The run metadata as a markdown table.
pub(super) fn metadata_markdown(scenario_name: &str, metadata: &[(String, String)]) -> String {
    let cell = |s: &str| s.replace('|', "\\|").replace('\n', " ");
    let mut md = format!("## {}\n\n| key | value |\n|---|---|\n", cell(scenario_name));
    for (key, value) in metadata {
        md.push_str(&format!("| {} | {} |\n", cell(key), cell(value)));
    }
    md
}
