//! Tests of the recorder, the colours and the read-back.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use super::colors::*;
use super::recorder::*;
use super::*;
use crate::fracture::Fragment;
use crate::Vec3;

const N: usize = 100;

fn temp_rrd(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join("kcview_recorder_tests");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(format!("{name}_{}.rrd", std::process::id()))
}

fn setup() -> Setup {
    Setup {
        app_id: "kcview".to_owned(),
        scenario_name: "unit test".to_owned(),
        scenario_text: "[scenario]\nname = \"unit test\"\n".to_owned(),
        metadata: vec![
            ("version".to_owned(), "0.1.0".to_owned()),
            ("nodes".to_owned(), N.to_string()),
        ],
        surface_triangles: vec![[0, 1, 2], [2, 3, 0], [97, 98, 99]],
        bounds: [[0.0, -1.0, 0.0], [10.0, 1.0, 1.0]],
        point_radii: vec![0.01; N],
        material_ids: (0..N).map(|i| u16::from(i >= N / 2)).collect(),
        material_names: vec!["steel".to_owned(), "aluminium".to_owned()],
        walls: vec![Wall {
            point: [0.0, 0.0, -0.1],
            normal: [0.0, 0.0, 1.0],
            half_size: 1.0,
        }],
        color_fields: vec![
            "R".to_owned(),
            "plastic_strain".to_owned(),
            "fragment".to_owned(),
        ],
        categorical_fields: vec!["fragment".to_owned()],
        static_fields: Vec::new(),
        body_mass: 2.0,
        fracture: true,
        energy_series: vec!["kinetic".to_owned(), "internal".to_owned()],
    }
}

fn frame(k: usize) -> Frame {
    let t = k as f32;
    let positions = (0..N)
        .map(|i| {
            let i = i as f32;
            [0.1 * i + t, (0.37 * i).sin() * t, 1.0 / (1.0 + i + t)]
        })
        .collect();
    let r = (0..N).map(|i| (i as f32 * 0.123 + t).cos()).collect();
    let ep = (0..N).map(|i| 1e-7 * (i * (k + 1)) as f32).collect();
    let steps: Vec<i64> = (0..5).map(|j| (k * 5 + j) as i64).collect();
    let times: Vec<f64> = steps.iter().map(|&s| s as f64 * 1e-7).collect();
    let kinetic = steps.iter().map(|&s| 1.0 / (1.0 + s as f64)).collect();
    let internal = steps.iter().map(|&s| (s as f64).sqrt()).collect();
    let dt = steps.iter().map(|_| 1e-7).collect();
    Frame {
        step: (k * 5 + 4) as u64,
        time: (k * 5 + 4) as f64 * 1e-7,
        positions,
        fields: vec![
            ("R".to_owned(), r),
            ("plastic_strain".to_owned(), ep),
            (
                "fragment".to_owned(),
                (0..N).map(|i| (i * k / N) as f32).collect(),
            ),
        ],
        history: History {
            steps,
            times,
            series: vec![
                ("energy/kinetic".to_owned(), kinetic),
                ("energy/internal".to_owned(), internal),
                ("dt".to_owned(), dt),
            ],
        },
        fragments: (0..=k)
            .map(|id| Fragment {
                id,
                points: 1,
                mass: 2.0 / (k + 1) as f64,
                centroid: Vec3::new(id as f64, 0.0, 0.0),
                velocity: Vec3::new(0.0, 0.0, id as f64),
                kinetic_energy: (id * id) as f64 / (k + 1) as f64,
            })
            .collect(),
        events: vec![(k as f64 * 5e-7, format!("event {k}"))],
        surface_triangles: (k == 1).then(|| vec![[0, 1, 2]]),
        projectiles: vec![vec![vec![[0.0, 0.0, t], [0.0, 0.0, t + 1.0]]]],
        elements_alive: None,
    }
}

fn check_readback(path: &Path, frames: &[Frame]) {
    let read = read_rrd(path).unwrap();
    for entity in [
        "/world",
        "/world/points",
        "/world/fe_surface",
        "/world/rigid/wall_0",
        "/metrics/energy/kinetic",
        "/metrics/energy/internal",
        "/metrics/dt",
        "/world/debris",
        "/metrics/debris/count",
        "/metrics/debris/mass",
        "/metrics/debris/kinetic_energy",
        "/metrics/fragments/count",
        "/metrics/fragments/mass_histogram",
        "/events",
        "/scenario",
        "/run/metadata",
    ] {
        assert!(
            read.entity_paths.contains(entity),
            "{entity} missing from {:?}",
            read.entity_paths
        );
    }
    assert_eq!(read.frames.len(), frames.len());
    for (got, sent) in read.frames.iter().zip(frames) {
        assert_eq!(got.step, sent.step as i64);
        assert_eq!(got.positions, sent.positions);
        let sent_fields: BTreeMap<String, Vec<f32>> = sent.fields.iter().cloned().collect();
        assert_eq!(got.fields, sent_fields);
    }
    let kinetic = &read.scalars["/metrics/energy/kinetic"];
    let sent_kinetic: Vec<(i64, f64)> = frames
        .iter()
        .flat_map(|f| {
            let values = &f.history.series[0].1;
            f.history.steps.iter().copied().zip(values.iter().copied())
        })
        .collect();
    assert_eq!(kinetic, &sent_kinetic);
    assert_eq!(read.scalars["/metrics/dt"].len(), 5 * frames.len());
    let counts: Vec<(i64, f64)> = frames
        .iter()
        .map(|f| (f.step as i64, f.fragments.len() as f64))
        .collect();
    assert_eq!(read.scalars["/metrics/fragments/count"], counts);
    // The debris: every fragment but the heaviest (equal masses here: the smallest id is the
    // body).
    let series = |value: fn(&Fragment) -> f64| -> Vec<(i64, f64)> {
        frames
            .iter()
            .map(|f| {
                let debris = f.fragments.iter().filter(|g| g.id != 0);
                (f.step as i64, debris.map(value).sum())
            })
            .collect()
    };
    assert_eq!(read.scalars["/metrics/debris/count"], series(|_| 1.0));
    assert_eq!(read.scalars["/metrics/debris/mass"], series(|g| g.mass));
    assert_eq!(
        read.scalars["/metrics/debris/kinetic_energy"],
        series(|g| g.kinetic_energy)
    );
    let events: Vec<(i64, String)> = frames
        .iter()
        .flat_map(|f| f.events.iter().map(|(_, t)| (f.step as i64, t.clone())))
        .collect();
    assert_eq!(read.texts["/events"], events);
}

#[test]
fn mass_histogram_bins_by_decade() {
    let masses = [1.0, 0.5, 0.1, 0.05, 1e-3, 2e-6, 0.0];
    assert_eq!(mass_histogram(masses.into_iter(), 1.0), [2, 0, 1, 0, 2, 2]);
}

fn record(name: &str, finish: bool) {
    let path = temp_rrd(name);
    let (tx, rx) = crossbeam::channel::bounded(4);
    let handle = spawn(Sink::File(path.clone()), setup(), rx).unwrap();
    let frames: Vec<Frame> = (0..3).map(frame).collect();
    for f in &frames {
        tx.send(Message::Frame(Box::new(f.clone()))).unwrap();
    }
    if finish {
        tx.send(Message::Finish {
            metadata: vec![("status".to_owned(), "ok".to_owned())],
        })
        .unwrap();
    }
    drop(tx);
    let stats = handle.join().unwrap().unwrap();
    assert_eq!(stats.frames, 3);
    assert_eq!(stats.path, path);
    assert_eq!(stats.bytes, std::fs::metadata(&path).unwrap().len());
    check_readback(&path, &frames);
    if std::env::var_os("KCVIEW_KEEP_RRD").is_none() {
        std::fs::remove_file(&path).unwrap();
    }
}

#[test]
fn records_three_frames_with_finish() {
    record("finish", true);
}

#[test]
fn records_three_frames_when_sender_dropped() {
    record("dropped", false);
}

/// A field named static is logged once, from the first frame, and read back in every
/// frame; the others keep their own values per frame. (The frames here send different `R`
/// each time: the recorder keeps the first, as a field constant by construction has it.)
#[test]
fn a_static_field_is_logged_once_and_read_back_in_every_frame() {
    let path = temp_rrd("static");
    let (tx, rx) = crossbeam::channel::bounded(4);
    let setup = Setup {
        static_fields: vec!["R".to_owned()],
        ..setup()
    };
    let handle = spawn(Sink::File(path.clone()), setup, rx).unwrap();
    let frames: Vec<Frame> = (0..3).map(frame).collect();
    for f in &frames {
        tx.send(Message::Frame(Box::new(f.clone()))).unwrap();
    }
    drop(tx);
    handle.join().unwrap().unwrap();
    let read = read_rrd(&path).unwrap();
    assert_eq!(read.frames.len(), 3);
    let first_r = &frames[0].fields[0].1;
    for (got, sent) in read.frames.iter().zip(&frames) {
        assert_eq!(&got.fields["R"], first_r, "step {}", got.step);
        assert_eq!(got.fields["plastic_strain"], sent.fields[1].1);
    }
    assert_ne!(frames[1].fields[0].1, *first_r, "the frames' R differ");
    std::fs::remove_file(&path).unwrap();
}

#[test]
fn bad_frame_ends_recording_with_error_and_valid_file() {
    let path = temp_rrd("bad_frame");
    let (tx, rx) = crossbeam::channel::bounded(4);
    let handle = spawn(Sink::File(path.clone()), setup(), rx).unwrap();
    tx.send(Message::Frame(Box::new(frame(0)))).unwrap();
    let mut bad = frame(1);
    bad.fields[1].1.pop();
    tx.send(Message::Frame(Box::new(bad))).unwrap();
    let err = handle.join().unwrap().unwrap_err();
    assert!(matches!(err, RecordError::InvalidData { .. }), "{err}");
    assert!(err.to_string().contains(&path.display().to_string()));
    assert!(tx.send(Message::Frame(Box::new(frame(2)))).is_err());
    assert_eq!(read_rrd(&path).unwrap().frames.len(), 1);
    std::fs::remove_file(&path).unwrap();
}

#[test]
fn missing_file_is_an_io_error_with_path() {
    let path = Path::new("/nonexistent/kcview/x.rrd");
    let err = read_rrd(path).unwrap_err();
    assert!(matches!(err, RecordError::Io { .. }));
    assert!(err.to_string().contains("/nonexistent/kcview/x.rrd"));
}

#[test]
fn unwritable_path_fails_in_spawn() {
    let (_tx, rx) = crossbeam::channel::bounded(1);
    let sink = Sink::File(PathBuf::from("/nonexistent/kcview/x.rrd"));
    let err = spawn(sink, setup(), rx).unwrap_err();
    assert!(
        err.to_string().contains("/nonexistent/kcview/x.rrd"),
        "{err}"
    );
}

#[test]
fn live_without_viewer_fails_fast_without_file() {
    let addr = std::net::SocketAddr::from(([127, 0, 0, 1], rerun::DEFAULT_SERVER_PORT));
    if std::net::TcpStream::connect_timeout(&addr, Duration::from_millis(200)).is_ok() {
        eprintln!("a viewer is listening on {addr}: skipped");
        return;
    }
    let path = temp_rrd("live_no_viewer");
    let (_tx, rx) = crossbeam::channel::bounded(1);
    let start = Instant::now();
    let err = spawn(Sink::FileAndLive(path.clone()), setup(), rx).unwrap_err();
    assert!(matches!(err, RecordError::NoViewer { .. }), "{err}");
    assert!(start.elapsed() < VIEWER_CONNECT_TIMEOUT);
    assert!(!path.exists());
}

#[test]
fn color_range_runs_and_normalizes() {
    let mut range = ColorRange::default();
    range.extend(&[2.0, f32::NAN, 4.0]);
    assert_eq!(range.normalize(3.0), Some(0.5));
    assert_eq!(range.normalize(f32::INFINITY), None);
    range.extend(&[0.0]);
    assert_eq!(range.normalize(0.0), Some(0.0));
    assert_eq!(range.normalize(5.0), Some(1.0));
    let flat = ColorRange { min: 1.0, max: 1.0 };
    assert_eq!(flat.normalize(1.0), Some(0.0));
}

#[test]
fn turbo_endpoints() {
    let lo = turbo(0.0);
    let mid = turbo(0.5);
    let hi = turbo(1.0);
    assert_eq!(lo, [48, 18, 59]);
    assert_eq!(turbo(1.0 / 32.0), [57, 42, 115]);
    assert!(mid[1] > 200, "{mid:?} is not greenish");
    assert_eq!(hi, [122, 4, 3]);
    assert_eq!(turbo(-3.0), lo);
    assert_eq!(turbo(f32::NAN), lo);
}

#[test]
fn variant_names() {
    assert_eq!(
        variant_archetype_name("plastic_strain"),
        "PlasticStrainColors"
    );
    assert_eq!(variant_archetype_name("R"), "RColors");
    assert_eq!(variant_archetype_name("von mises [Pa]"), "VonMisesPaColors");
    assert_eq!(variant_archetype_name("__"), "FieldColors");
}

#[test]
fn wall_corners_lie_in_plane() {
    let wall = Wall {
        point: [1.0, 2.0, 3.0],
        normal: [0.0, 2.0, 0.0],
        half_size: 0.5,
    };
    let corners = wall_corners(&wall).unwrap();
    for c in corners {
        assert!((c[1] - 2.0).abs() < 1e-6);
        let d = [c[0] - 1.0, c[2] - 3.0];
        assert!((d[0].abs() - 0.5).abs() < 1e-6 && (d[1].abs() - 0.5).abs() < 1e-6);
    }
    assert!(wall_corners(&Wall {
        normal: [0.0; 3],
        ..wall
    })
    .is_none());
}

#[test]
fn metadata_table_escapes_pipes() {
    let md = metadata_markdown("s", &[("a|b".to_owned(), "x\ny".to_owned())]);
    assert!(md.contains("| a\\|b | x y |"), "{md}");
}
