//! Snapshot tests on recorded data: short fe, rk and coupled runs are written to `.rrd`, read
//! back, and summarised (frames, converted fraction over time, fragment count and masses,
//! energies at a few times). The summaries are committed under `tests/snapshots/`; a change
//! to what a run records is a visible diff there (review it with `cargo insta review`, or
//! rerun with `INSTA_UPDATE=always` and read the diff in git).
//!
//! Values are printed to 6 significant digits: enough to see a change in the method, not so
//! many that a harmless change in round-off order shows.

use crate::common;

use std::fmt::Write;

use kcview::record::{self, ReadBack};
use kcview::run;
use kcview::scenario;

/// Runs `name` with `overrides` to a recording in a fresh folder; returns the summary of the
/// recording read back, and the fragment table if the run wrote one.
fn record(name: &str, overrides: &[&str]) -> String {
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let loaded = scenario::load(name, &overrides).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.rrd");
    let summary = common::record_to(&loaded, &path);
    let back = record::read_rrd(&path).unwrap();
    let mut out = summarise(&back);
    writeln!(out, "outcome: {}", run::outcome_text(&summary.outcome)).unwrap();
    if let Some(f) = &summary.fracture {
        let table = std::fs::read_to_string(&f.table).unwrap();
        let rows: Vec<&str> = table.lines().skip(1).collect();
        writeln!(out, "fragment table: {} rows; the heaviest:", rows.len()).unwrap();
        for row in rows.iter().take(3) {
            let cells: Vec<&str> = row.split(',').collect();
            writeln!(
                out,
                "  fragment {} points {} mass {} kg",
                cells[0],
                cells[1],
                g6(cells[2].parse().unwrap())
            )
            .unwrap();
        }
    }
    out
}

/// 6 significant digits (and exactly 0 as 0).
fn g6(v: f64) -> String {
    if v == 0.0 {
        "0".to_string()
    } else {
        format!("{v:.5e}")
    }
}

/// The value of a recorded series at the last sample at or before `step`.
fn at(series: &[(i64, f64)], step: i64) -> Option<f64> {
    series
        .iter()
        .rev()
        .find(|(s, _)| *s <= step)
        .map(|&(_, v)| v)
}

/// Frames, and at the first, middle and last frame: energies, converted fractions, fragment
/// count; the number of events and the first and last of them.
fn summarise(back: &ReadBack) -> String {
    let mut out = String::new();
    let steps: Vec<i64> = back.frames.iter().map(|f| f.step).collect();
    writeln!(out, "frames: {}", steps.len()).unwrap();
    writeln!(out, "entities: {:?}", back.entity_paths).unwrap();
    let picks = [0, steps.len() / 2, steps.len() - 1];
    for &k in &picks {
        let step = steps[k];
        writeln!(out, "frame {k} (step {step}):").unwrap();
        for name in [
            "energy/kinetic",
            "energy/internal",
            "energy/total",
            "coupling/rk_fraction",
            "coupling/coupled_fraction",
            "fragments/count",
        ] {
            if let Some(series) = back.scalars.get(&format!("/metrics/{name}")) {
                let value = at(series, step).map_or("-".to_string(), g6);
                writeln!(out, "  {name}: {value}").unwrap();
            }
        }
        let frame = &back.frames[k];
        for field in ["R", "plastic_strain", "fragment"] {
            if let Some(values) = frame.fields.get(field) {
                let max = values.iter().copied().fold(f32::MIN, f32::max);
                let distinct: std::collections::BTreeSet<u32> =
                    values.iter().map(|v| v.to_bits()).collect();
                writeln!(
                    out,
                    "  field {field}: max {} ({} distinct values)",
                    g6(f64::from(max)),
                    distinct.len()
                )
                .unwrap();
            }
        }
    }
    if let Some(events) = back.texts.get("/events") {
        writeln!(out, "events: {}", events.len()).unwrap();
        for (step, text) in events.iter().take(2).chain(events.last()) {
            writeln!(out, "  step {step}: {text}").unwrap();
        }
    }
    out
}

#[test]
fn fe_bar_pulled_apart() {
    insta::assert_snapshot!(record(
        "bar-pull-apart",
        &["end_time=10e-6", "output.interval=1e-6"]
    ));
}

#[test]
fn coupled_bar_pulled_apart() {
    insta::assert_snapshot!(record(
        "bar-pull-apart",
        &[
            "method=\"coupled\"",
            "end_time=10e-6",
            "output.interval=1e-6"
        ]
    ));
}

#[test]
fn rk_elastic_bar() {
    insta::assert_snapshot!(record(
        "elastic-bar",
        &[
            "method=\"rk\"",
            "end_time=10e-6",
            "output.interval=2e-6",
            "mesh.divisions=[2,2,40]"
        ]
    ));
}
