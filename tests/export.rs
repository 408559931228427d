//! The ParaView export (`--vtu DIR`): the `.vtu` series read back by vtkio and compared with
//! the recording of the same run, the fragment table of every frame, and the files read by an
//! independent reader (meshio, in a pinned virtual environment) against what is known without
//! the solver.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use kcview::record::read_rrd;
use kcview::run::{run_scenario, Outcome, RunOptions, RunSummary};
use kcview::scenario::{self, Loaded};
use vtkio::model::{Attribute, CellType, DataSet, Piece, UnstructuredGridPiece, VertexNumbers};

/// Runs `loaded` on 2 threads, recording to `dir/NAME.rrd` and exporting to `dir/vtu`.
fn run_with_export(loaded: &Loaded, dir: &Path) -> RunSummary {
    std::fs::create_dir_all(dir).unwrap();
    let options = RunOptions {
        threads: 2,
        output: dir.join(format!("{}.rrd", loaded.name)),
        live: false,
        progress: false,
        vtu: Some(dir.join("vtu")),
    };
    let summary = run_scenario(loaded, &options, Arc::new(AtomicBool::new(false))).unwrap();
    assert_eq!(summary.outcome, Outcome::Completed);
    summary
}

/// The `(time, file)` data sets of a `.pvd` collection.
fn collection(pvd: &Path) -> Vec<(f64, PathBuf)> {
    let text = std::fs::read_to_string(pvd).unwrap();
    text.lines()
        .filter(|l| l.trim_start().starts_with("<DataSet"))
        .map(|l| {
            let attribute = |name: &str| {
                let start = l.find(&format!("{name}=\"")).unwrap() + name.len() + 2;
                let end = start + l[start..].find('"').unwrap();
                l[start..end].to_string()
            };
            (
                attribute("timestep").parse().unwrap(),
                pvd.parent().unwrap().join(attribute("file")),
            )
        })
        .collect()
}

/// The unstructured grid of a `.vtu` file, read by vtkio.
fn grid(path: &Path) -> UnstructuredGridPiece {
    let vtk = vtkio::Vtk::import(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let DataSet::UnstructuredGrid { mut pieces, .. } = vtk.data else {
        panic!("{}: not an unstructured grid", path.display());
    };
    assert_eq!(pieces.len(), 1);
    match pieces.remove(0) {
        Piece::Inline(piece) => *piece,
        _ => panic!("{}: piece not inline", path.display()),
    }
}

/// A point-data array of a grid as f32 values.
fn point_data(grid: &UnstructuredGridPiece, name: &str) -> Vec<f32> {
    let found = grid.data.point.iter().find_map(|a| match a {
        Attribute::DataArray(d) if d.name == name => Some(&d.data),
        _ => None,
    });
    let data = found.unwrap_or_else(|| panic!("no point data {name}"));
    data.cast_into::<f32>()
        .unwrap_or_else(|| panic!("{name}: not numeric"))
}

/// Every frame of a fracturing bar (elements die, debris flies) exported, read back by vtkio
/// and compared with the recording of the same run: the positions and every field to the
/// bit, the displacement x − X, the living hexahedra and one vertex cell per point they do
/// not hold; the fragment rows of the last frame are the end-of-run fragment table's.
#[test]
fn the_vtu_series_holds_what_the_recording_holds() {
    let dir = tempfile::tempdir().unwrap();
    let loaded = scenario::load("bar-pull-apart", &[]).unwrap();
    let summary = run_with_export(&loaded, dir.path());
    let back = read_rrd(&summary.path).unwrap();
    let (pvd, exported) = summary.export.clone().unwrap();
    let sets = collection(&pvd);
    assert_eq!(exported, back.frames.len());
    assert_eq!(sets.len(), back.frames.len());

    let (model, _) = loaded.build().unwrap();
    let n = model.points();
    let mut hexahedra = Vec::new();
    for ((time, file), frame) in sets.iter().zip(&back.frames) {
        let grid = grid(file);
        let points = grid.points.cast_into::<f32>().unwrap();
        let positions: Vec<f32> = frame.positions.iter().flatten().copied().collect();
        assert_eq!(points, positions, "{} at t = {time:e} s", file.display());
        for (name, values) in &frame.fields {
            assert_eq!(
                &point_data(&grid, name),
                values,
                "{name} in {}",
                file.display()
            );
        }
        let displacement = point_data(&grid, "displacement");
        for (i, x) in frame.positions.iter().enumerate() {
            let reference = kcview::frame::to_f32(&model.mesh.nodes[i]);
            for k in 0..3 {
                assert_eq!(displacement[3 * i + k], x[k] - reference[k]);
            }
        }
        let material = point_data(&grid, "material");
        assert!(material
            .iter()
            .zip(&model.point_material)
            .all(|(&a, &b)| a == f32::from(b)));

        let VertexNumbers::XML {
            connectivity,
            offsets,
        } = &grid.cells.cell_verts
        else {
            panic!("legacy cells in {}", file.display());
        };
        let mut held = vec![0usize; n];
        let mut alone = vec![0usize; n];
        let mut start = 0;
        let mut hexes = 0;
        for (kind, &end) in grid.cells.types.iter().zip(offsets) {
            let nodes = &connectivity[start as usize..end as usize];
            match kind {
                CellType::Hexahedron => {
                    assert_eq!(nodes.len(), 8);
                    assert!(model
                        .mesh
                        .hexes
                        .iter()
                        .any(|h| h.iter().zip(nodes).all(|(&a, &b)| a as u64 == b)));
                    nodes.iter().for_each(|&i| held[i as usize] += 1);
                    hexes += 1;
                }
                CellType::Vertex => {
                    assert_eq!(nodes.len(), 1);
                    alone[nodes[0] as usize] += 1;
                }
                other => panic!("cell {other:?} in {}", file.display()),
            }
            start = end;
        }
        for i in 0..n {
            assert_eq!(
                alone[i],
                usize::from(held[i] == 0),
                "point {i} in {}",
                file.display()
            );
        }
        hexahedra.push(hexes);
    }
    // The run breaks the bar: elements die between the first frame and the last.
    assert_eq!(hexahedra[0], model.mesh.hexes.len());
    assert!(
        hexahedra.last().unwrap() < &hexahedra[0],
        "no element died: {hexahedra:?}"
    );
    assert!(hexahedra.windows(2).all(|w| w[1] <= w[0]));

    // The fragments of every frame; the last frame's rows are the end-of-run table's.
    let table = std::fs::read_to_string(pvd.with_extension("fragments.csv")).unwrap();
    let mut lines = table.lines();
    assert_eq!(
        lines.next().unwrap(),
        format!("step,time_s,{}", kcview::fracture::CSV_HEADER)
    );
    let rows: Vec<(i64, String)> = lines
        .map(|l| {
            let mut parts = l.splitn(3, ',');
            let step = parts.next().unwrap().parse().unwrap();
            parts.next().unwrap();
            (step, parts.next().unwrap().to_string())
        })
        .collect();
    let steps: std::collections::BTreeSet<i64> = rows.iter().map(|r| r.0).collect();
    assert_eq!(
        steps,
        back.frames.iter().map(|f| f.step).collect(),
        "a fragment row for every frame"
    );
    let last_step = back.frames.last().unwrap().step;
    let last: Vec<&str> = rows
        .iter()
        .filter(|r| r.0 == last_step)
        .map(|r| r.1.as_str())
        .collect();
    let end_table = std::fs::read_to_string(&summary.fracture.as_ref().unwrap().table).unwrap();
    assert_eq!(last, end_table.lines().skip(1).collect::<Vec<_>>());
    // Every frame's fragments hold the body's mass.
    let body: f64 = model.mass.iter().sum();
    for step in steps {
        let mass: f64 = rows
            .iter()
            .filter(|r| r.0 == step)
            .map(|r| r.1.split(',').nth(2).unwrap().parse::<f64>().unwrap())
            .sum();
        assert!((mass / body - 1.0).abs() < 1e-8, "step {step}: {mass} kg");
    }
}

/// A run stopped by a numerical failure keeps every frame exported before it, with the
/// collection naming them all.
#[test]
fn a_failed_run_keeps_its_exported_frames() {
    let dir = tempfile::tempdir().unwrap();
    // The elastic bar driven onto the wall at 3000 m/s inverts within a few microseconds
    // (tests/stability.rs).
    let loaded = scenario::load(
        "elastic-bar",
        &[
            "condition.0.velocity=[0.0, 0.0, -3000.0]".into(),
            "output.interval=0.1e-6".into(),
        ],
    )
    .unwrap();
    let options = RunOptions {
        threads: 1,
        output: dir.path().join("bar.rrd"),
        live: false,
        progress: false,
        vtu: Some(dir.path().join("vtu")),
    };
    let summary = run_scenario(&loaded, &options, Arc::new(AtomicBool::new(false))).unwrap();
    assert!(
        matches!(summary.outcome, Outcome::Failed(_)),
        "{:?}",
        summary.outcome
    );
    let (pvd, exported) = summary.export.unwrap();
    let sets = collection(&pvd);
    assert_eq!(sets.len(), exported);
    assert_eq!(exported, summary.frames);
    for (_, file) in &sets {
        grid(file);
    }
}

/// The export read by meshio (PyPI, pinned in tests/python/requirements.txt, installed in a
/// virtual environment under target/): a freely drifting block against x = X + v t and the
/// block's volume, and the fracturing bar's cells (tests/python/check_vtu.py). Without a
/// `python3` on the machine the check cannot run and says so; with one, a failed install
/// fails the test.
#[test]
fn meshio_reads_the_export() {
    if Command::new("python3").arg("--version").output().is_err() {
        eprintln!(
            "meshio_reads_the_export: no python3 on this machine; the meshio check did not run"
        );
        return;
    }
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    let venv = Path::new(env!("CARGO_TARGET_TMPDIR")).join("meshio-venv");
    let python = venv.join("bin/python");
    let requirements = here.join("tests/python/requirements.txt");
    let stamp = venv.join("requirements.txt");
    let installed = std::fs::read(&stamp).ok() == std::fs::read(&requirements).ok();
    if !installed {
        let run = |command: &mut Command| {
            let out = command.output().unwrap();
            assert!(
                out.status.success(),
                "{command:?}: {}",
                String::from_utf8_lossy(&out.stderr)
            );
        };
        run(Command::new("python3")
            .args(["-m", "venv", "--clear"])
            .arg(&venv));
        run(Command::new(&python)
            .args([
                "-m",
                "pip",
                "install",
                "--quiet",
                "--disable-pip-version-check",
                "-r",
            ])
            .arg(&requirements));
        std::fs::copy(&requirements, &stamp).unwrap();
    }
    let dir = tempfile::tempdir().unwrap();
    let script = here.join("tests/python/check_vtu.py");
    let check = |args: &[String]| {
        let out = Command::new(&python)
            .arg(&script)
            .args(args)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "check_vtu.py {args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        eprint!("{}", String::from_utf8_lossy(&out.stdout));
    };

    let drift = scenario::load(
        here.join("tests/data/drifting-block.toml")
            .to_str()
            .unwrap(),
        &[],
    )
    .unwrap();
    let summary = run_with_export(&drift, &dir.path().join("drift"));
    let pvd = summary.export.unwrap().0;
    let mut args = vec!["drift".to_string(), pvd.display().to_string()];
    args.extend(["3", "-4", "12", "10e-3", "4e-3", "6e-3"].map(String::from));
    check(&args);

    let bar = scenario::load("bar-pull-apart", &[]).unwrap();
    let summary = run_with_export(&bar, &dir.path().join("bar"));
    check(&[
        "fracture".to_string(),
        summary.export.unwrap().0.display().to_string(),
    ]);
}
