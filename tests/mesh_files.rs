//! Meshes read from files (`kcview::keyword`, `mesh.type = "file"`): an LS-DYNA keyword deck
//! written by hand as LS-PrePost writes one (`tests/data/one-brick.k`), its free and long
//! forms, every refusal with its file and line, truncated and corrupted copies, and the
//! built-in Taylor bar written as a deck from its own nodes, which runs bit for bit as the
//! built-in one.

use crate::common;

use std::path::{Path, PathBuf};

use kcview::keyword::{self, FileMesh};
use kcview::scenario;

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn brick_text() -> String {
    std::fs::read_to_string(data("one-brick.k")).unwrap()
}

/// The volume of a hexahedron by its 2 × 2 × 2 Gauss points.
fn hex_volume(x: &[kcview::Vec3; 8]) -> f64 {
    kcview::fe::characteristic_length(x).0
}

/// An elastic steel for the scenarios on decks.
const STEEL: &str = "[[material]]\nname = \"steel\"\nmodel = \"elastic\"\ndensity = 7850.0\nyoungs_modulus = 200e9\npoisson_ratio = 0.3\n";

/// The start of a 1 µs scenario on the deck `path` (in millimetres), up to its mesh's
/// material.
fn file_mesh(path: &str) -> String {
    format!("end_time = 1e-6\n[mesh]\ntype = \"file\"\npath = \"{path}\"\nscale = 1e-3\n")
}

/// The built-in Taylor bar's scenario with its mesh read from a file: `mesh` gives the
/// `[mesh]` table's path (and scale) after `type = "file"`.
fn taylor_bar_on(mesh: &str) -> String {
    let original = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/taylor-bar.toml"),
    )
    .unwrap();
    let start = original.find("[mesh]").unwrap();
    let end = start + original[start..].find("\n\n").unwrap();
    format!(
        "{}[mesh]\ntype = \"file\"\n{mesh}\nmaterial = \"copper\"{}",
        &original[..start],
        &original[end..]
    )
}

fn read(text: &str) -> Result<FileMesh, keyword::MeshFileError> {
    keyword::parse(text, Path::new("deck.k"), 1e-3)
}

/// The hand-written deck (fixed width, millimetres, scale 1e-3): 8 nodes, one element of
/// 2 × 3 × 4 mm, 24e−9 m³ to 1e-12, in part 1 'brick', the node set 7 'base' of the four
/// nodes at z = 0, the segment set 3 'top' of the face at z = 4 mm (outward normal +z), and
/// the keywords kcview does not read named once each.
#[test]
fn a_fixed_width_deck_gives_its_brick() {
    let deck = keyword::read(&data("one-brick.k"), 1e-3).unwrap();
    assert_eq!(deck.mesh.nodes.len(), 8);
    assert_eq!(deck.mesh.hexes, vec![[0, 1, 2, 3, 4, 5, 6, 7]]);
    let x = deck.mesh.hexes[0].map(|i| deck.mesh.nodes[i]);
    assert!(
        (hex_volume(&x) / 24e-9 - 1.0).abs() < 1e-12,
        "{}",
        hex_volume(&x)
    );
    assert_eq!(deck.element_parts, vec![1]);
    assert_eq!(deck.parts[&1], "brick");
    assert_eq!(deck.node_set(Some(7), None), Some(&[0, 1, 2, 3][..]));
    assert_eq!(deck.node_set(None, Some("base")), Some(&[0, 1, 2, 3][..]));
    let top = deck.segment_set(None, Some("top")).unwrap();
    assert_eq!(top.len(), 1);
    let x = top[0].map(|i| deck.mesh.nodes[i]);
    let normal = (x[2] - x[0]).cross(&(x[3] - x[1]));
    assert!(
        normal.z > 0.0 && x.iter().all(|p| (p.z - 4e-3).abs() < 1e-15),
        "{x:?}"
    );
    let skipped: Vec<&str> = deck.skipped.iter().map(String::as_str).collect();
    assert_eq!(skipped, ["*MAT_ELASTIC", "*SECTION_SOLID", "*TITLE"]);
    let diagonal = brick_text().replace(
        "         5         6         7         8       0.0",
        "         1         2         7         8       0.0",
    );
    let e = read(&diagonal).err().unwrap().to_string();
    assert!(
        e.starts_with(
            "deck.k:40: segment set 3: the segment of nodes [1, 2, 7, 8] is not a boundary face"
        ),
        "{e}"
    );
}

/// The same brick in free format (commas) and in long format (`LONG=Y`, 20-character fields)
/// reads the same.
#[test]
fn free_and_long_formats_read_the_same() {
    let fixed = read(&brick_text()).unwrap();
    let free = "*KEYWORD\n*NODE\n1,0,0,0\n2,2,0,0\n3,2,3,0\n4,0,3,0\n5,0,0,4\n6,2,0,4\n7,2,3,4\n8,0,3,4\n*ELEMENT_SOLID\n1,1,1,2,3,4,5,6,7,8\n*END\n";
    let free = read(free).unwrap();
    assert_eq!(free.mesh.nodes, fixed.mesh.nodes);
    assert_eq!(free.mesh.hexes, fixed.mesh.hexes);
    let mut long = String::from("*KEYWORD LONG=Y\n*NODE\n");
    for (k, x) in fixed.mesh.nodes.iter().enumerate() {
        long += &format!(
            "{:>20}{:>20}{:>20}{:>20}\n",
            k + 1,
            x.x * 1e3,
            x.y * 1e3,
            x.z * 1e3
        );
    }
    long += "*ELEMENT_SOLID\n";
    long += &format!("{:>20}{:>20}\n", 1, 1);
    for n in 1..=8 {
        long += &format!("{n:>20}");
    }
    long += "\n*END\n";
    let long = read(&long).unwrap();
    assert_eq!(long.mesh.nodes, fixed.mesh.nodes);
    assert_eq!(long.mesh.hexes, fixed.mesh.hexes);
}

/// Refusals name the file, the line and the id: a mirrored element (N1–N4 swapped with
/// N5–N8), a degenerate one (a repeated node), a node referenced but not defined, a node and
/// an element defined twice, a part without elements, a number that is not one, an element
/// without its card of nodes.
#[test]
fn bad_decks_are_refused_with_file_line_and_reason() {
    let brick = brick_text();
    let nodes_line = "       1       2       3       4       5       6       7       8";
    let cases: Vec<(String, &str)> = vec![
        (
            brick.replace(
                nodes_line,
                "       5       6       7       8       1       2       3       4",
            ),
            "deck.k:26: element 1 is inverted or flat",
        ),
        (
            brick.replace(
                nodes_line,
                "       1       2       3       4       5       6       7       7",
            ),
            "deck.k:26: element 1 repeats a node",
        ),
        (
            brick.replace(
                nodes_line,
                "       1       2       3       4       5       6       7       9",
            ),
            "deck.k:26: element 1 uses node 9, which no *NODE card defines",
        ),
        (
            brick.replace("       8        0.000000", "       7        0.000000"),
            "deck.k:23: node 7 is defined twice (first at deck.k:22)",
        ),
        (
            brick.replace(
                "*SET_NODE_LIST_TITLE",
                "*ELEMENT_SOLID\n       1       1\n       1       2       3       4       5       6       7       8\n*SET_NODE_LIST_TITLE",
            ),
            "deck.k:30: element 1 is defined twice (first at deck.k:26)",
        ),
        (
            brick.replace(
                "*SECTION_SOLID",
                "*PART\nspare\n         2         1         1\n*SECTION_SOLID",
            ),
            "deck.k:12: part 2 ('spare') has no element",
        ),
        (
            brick.replace("        2.000000        3.000000        4.000000", "        2.000000        3.0x0000        4.000000"),
            "deck.k:22: Y (field 3) is not a number: '3.0x0000'",
        ),
        (
            brick.replace(nodes_line, ""),
            "deck.k:26: element 1 has no card of nodes N1…N8",
        ),
    ];
    // From the command line: a scenario on each bad deck is refused by `kcview check` with
    // exit code 2 and the same message, naming the deck's path and line.
    let dir = tempfile::tempdir().unwrap();
    let scenario = std::fs::read_to_string(data("brick-from-deck.toml"))
        .unwrap()
        .replace("path = \"one-brick.k\"", "path = \"deck.k\"");
    let scenario_path = dir.path().join("brick.toml");
    std::fs::write(&scenario_path, scenario).unwrap();
    for (text, expected) in cases {
        let e = read(&text).expect_err(expected).to_string();
        assert!(e.starts_with(expected), "{e}\n  expected: {expected}");
        std::fs::write(dir.path().join("deck.k"), &text).unwrap();
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_kcview"))
            .arg("check")
            .arg(&scenario_path)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{expected}: {stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
        let deck = dir.path().join("deck.k").display().to_string();
        let expected = expected.replace("deck.k", &deck);
        assert!(
            stderr.contains(&expected),
            "{stderr}\n  expected: {expected}"
        );
    }
}

/// Truncated and corrupted copies of the deck never panic: each reads or is refused.
#[test]
fn truncated_and_corrupted_decks_never_panic() {
    let bytes = brick_text().into_bytes();
    let mut seed = common::Noise::new(7);
    for cut in 0..bytes.len() {
        let text = String::from_utf8_lossy(&bytes[..cut]).into_owned();
        let _ = read(&text);
    }
    for _ in 0..2000 {
        let mut copy = bytes.clone();
        for _ in 0..3 {
            let at = ((seed.next() + 1.0) * 0.5 * copy.len() as f64) as usize % copy.len();
            let junk = b"*$,-+.0123456789eE \nX";
            copy[at] = junk[((seed.next() + 1.0) * 0.5 * junk.len() as f64) as usize % junk.len()];
        }
        let _ = read(&String::from_utf8_lossy(&copy));
    }
}

/// `*INCLUDE` reads another file beside the including one.
#[test]
fn include_reads_the_file_beside_it() {
    let dir = tempfile::tempdir().unwrap();
    let brick = brick_text();
    let start = brick.find("*NODE").unwrap();
    let end = brick.find("*ELEMENT_SOLID").unwrap();
    std::fs::write(dir.path().join("nodes.k"), &brick[start..end]).unwrap();
    let main = format!("{}*INCLUDE\nnodes.k\n{}", &brick[..start], &brick[end..]);
    std::fs::write(dir.path().join("main.k"), main).unwrap();
    let deck = keyword::read(&dir.path().join("main.k"), 1e-3).unwrap();
    assert_eq!(deck.mesh.nodes, read(&brick).unwrap().mesh.nodes);
}

/// The built-in Taylor bar's own mesh written as a free-format deck (coordinates in Rust's
/// shortest round-trip form) gives the same mesh, and a scenario on it runs bit for bit as
/// the built-in one (40 steps); a condition on the deck's node set picks its nodes.
#[test]
fn the_taylor_bar_from_a_deck_runs_as_the_built_in_one() {
    let sets = ["end_time=2e-6".to_string()];
    let built_in = scenario::load("taylor-bar", &sets).unwrap();
    let mesh = built_in.mesh();
    let mut deck = String::from("*KEYWORD\n*PART\nrod\n1,1,1\n*NODE\n");
    for (k, x) in mesh.nodes.iter().enumerate() {
        deck += &format!("{},{},{},{}\n", k + 1, x.x, x.y, x.z);
    }
    deck += "*ELEMENT_SOLID\n";
    for (e, hex) in mesh.hexes.iter().enumerate() {
        let nodes: Vec<String> = hex.iter().map(|i| (i + 1).to_string()).collect();
        deck += &format!("{},1\n{}\n", e + 1, nodes.join(","));
    }
    deck += "*END\n";
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("rod.key"), deck).unwrap();
    let text = taylor_bar_on("path = \"rod.key\"");
    let file = dir.path().join("rod.toml");
    std::fs::write(&file, &text).unwrap();
    let from_deck = scenario::load_file(&file, &sets).unwrap();
    let read = from_deck.mesh();
    assert_eq!(read.nodes, mesh.nodes);
    assert_eq!(read.hexes, mesh.hexes);
    let run = |loaded: &scenario::Loaded| {
        let (model, mut state) = loaded.build().unwrap();
        let (outcome, _) = common::run_to_end(loaded, &model, &mut state, |_| {});
        assert_eq!(outcome, kcview::run::Outcome::Completed);
        (
            state.clock.step,
            state.motion.x.clone(),
            state.points.stress.clone(),
        )
    };
    let (a, b) = (run(&built_in), run(&from_deck));
    assert!(a.0 > 10, "{} steps", a.0);
    assert_eq!(a, b);
}

/// A scenario on the hand-written deck: `mesh.type = "file"` with the path relative to the
/// scenario, `scale` from millimetres; a condition on the deck's node set `'base'` (by title
/// and by id) picks its four nodes; an unknown set is refused naming the field and listing
/// the deck's sets; a set with a generated mesh is refused; a missing deck names
/// `mesh.path` and the file.
#[test]
fn a_scenario_takes_the_deck_and_its_node_sets() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(data("one-brick.k"), dir.path().join("one-brick.k")).unwrap();
    let scenario = |nodes: &str, path: &str| {
        format!(
            "{}material = \"steel\"\n{STEEL}[[condition]]\ntype = \"fixed\"\nnodes = {nodes}\n",
            file_mesh(path)
        )
    };
    let load = |nodes: &str, path: &str| {
        let file = dir.path().join("brick.toml");
        std::fs::write(&file, scenario(nodes, path)).unwrap();
        scenario::load_file(&file, &[])
    };
    for nodes in [r#"{ set = "base" }"#, "{ set = 7 }"] {
        let loaded = load(nodes, "one-brick.k").unwrap();
        assert_eq!(loaded.warnings.len(), 1, "{:?}", loaded.warnings);
        assert!(loaded.warnings[0].contains("*MAT_ELASTIC"));
        let (model, _) = loaded.build().unwrap();
        assert_eq!(model.conditions.kinematic[0].nodes, [0, 1, 2, 3]);
    }
    // The segment set 'top' as faces of a pressure load, and as nodes.
    let file = dir.path().join("brick.toml");
    let text = scenario(r#"{ set = "top" }"#, "one-brick.k")
        + "[[condition]]\ntype = \"pressure\"\nfaces = { set = 3 }\npressure = 1e6\n";
    std::fs::write(&file, text).unwrap();
    let (model, _) = scenario::load_file(&file, &[]).unwrap().build().unwrap();
    assert_eq!(model.conditions.kinematic[0].nodes, [4, 5, 6, 7]);
    let mut face = model.conditions.pressures[0].faces.clone();
    assert_eq!(face.len(), 1);
    face[0].sort_unstable();
    assert_eq!(face[0], [4, 5, 6, 7]);
    let e = load(r#"{ set = "bottom" }"#, "one-brick.k")
        .unwrap()
        .build()
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains(
            "condition[0].nodes.set: no node or segment set 'bottom' in the mesh file (its sets: 7 'base', 3 'top')"
        ),
        "{e}"
    );
    let e = load(r#"{ set = "base" }"#, "missing.k")
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("mesh.path") && e.contains("missing.k"), "{e}");
    let generated = scenario::load("elastic-bar", &["condition.0.nodes={ set = 1 }".into()]);
    let e = match generated {
        Ok(loaded) => loaded.build().err().unwrap().to_string(),
        Err(e) => e.to_string(),
    };
    assert!(e.contains("names a node set of a mesh file"), "{e}");
}

/// One material per part (`mesh.parts`): two bricks apart get their parts' materials per node;
/// two bricks sharing a face in parts of different materials are refused naming a shared node
/// and both parts; a part of the deck without a material, a part the deck lacks, and both
/// `material` and `parts` are refused naming the field.
#[test]
fn each_part_takes_its_material() {
    let dir = tempfile::tempdir().unwrap();
    // Two unit bricks along x, in parts 1 and 2; `gap` moves the second one away.
    let deck = |gap: f64| {
        let mut d = String::from("*KEYWORD\n*NODE\n");
        for (n, (x, y, z)) in [
            (0.0, 0.0, 0.0),
            (1.0, 0.0, 0.0),
            (1.0, 1.0, 0.0),
            (0.0, 1.0, 0.0),
            (0.0, 0.0, 1.0),
            (1.0, 0.0, 1.0),
            (1.0, 1.0, 1.0),
            (0.0, 1.0, 1.0),
        ]
        .iter()
        .enumerate()
        {
            d += &format!("{},{x},{y},{z}\n", n + 1);
            d += &format!("{},{},{y},{z}\n", n + 11, x + 1.0 + gap);
        }
        d += "*ELEMENT_SOLID\n1,1,1,2,3,4,5,6,7,8\n";
        d += if gap == 0.0 {
            // The second brick shares the first one's face at x = 1 (nodes 2, 3, 6, 7); its
            // own nodes there (11, 14, 15, 18) are left unused.
            "2,2,2,12,13,3,6,16,17,7\n"
        } else {
            "2,2,11,12,13,14,15,16,17,18\n"
        };
        d += "*END\n";
        d
    };
    let scenario = |mesh: &str| {
        format!(
            "{}{mesh}\n{STEEL}[[material]]\nname = \"aluminium\"\nmodel = \"elastic\"\ndensity = 2700.0\nyoungs_modulus = 70e9\npoisson_ratio = 0.33\n",
            file_mesh("two.k")
        )
    };
    let load = |gap: f64, mesh: &str| {
        std::fs::write(dir.path().join("two.k"), deck(gap)).unwrap();
        let file = dir.path().join("two.toml");
        std::fs::write(&file, scenario(mesh)).unwrap();
        scenario::load_file(&file, &[]).and_then(|l| {
            l.build().map(|_| l).map_err(|e| match e {
                scenario::BuildError::Scenario(e) => e,
                e => panic!("{e}"),
            })
        })
    };
    let parts = "parts = { 1 = \"steel\", 2 = \"aluminium\" }";
    let loaded = load(1.0, parts).unwrap();
    let (model, _) = loaded.build().unwrap();
    let deck_nodes = &loaded.mesh_file.as_ref().unwrap().node_ids;
    for (i, &id) in deck_nodes.iter().enumerate() {
        let expected = if id > 10 { 1 } else { 0 };
        assert_eq!(model.point_material[i], expected, "node {id}");
    }
    let e = load(0.0, parts).err().unwrap().to_string();
    assert!(
        e.contains("mesh.parts: node 2 is shared by part 1, of steel, and part 2, of aluminium"),
        "{e}"
    );
    let e = load(1.0, "parts = { 1 = \"steel\" }")
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("mesh.parts: part 2 of the mesh file has no material"),
        "{e}"
    );
    let e = load(
        1.0,
        "parts = { 1 = \"steel\", 2 = \"steel\", 3 = \"steel\" }",
    )
    .err()
    .unwrap()
    .to_string();
    assert!(
        e.contains("mesh.parts.3: the mesh file has no part 3 (its parts: 1, 2)"),
        "{e}"
    );
    let e = load(1.0, &format!("material = \"steel\"\n{parts}"))
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("mesh.material: give either `material`"), "{e}");
}

/// Gmsh 4.1 meshes made by Gmsh itself (`tests/data/cube.geo`): the unit cube of 2 × 2 × 2
/// hexahedra reads the same from the ASCII and the binary file: 27 nodes, 8 elements of
/// 1/8 mm³ each, right-handed, in part 5 'cube', the node set 'bottom' of the 9 nodes at
/// z = 0 and the segment set 'bottom' of its 4 faces.
#[test]
fn a_gmsh_cube_reads_the_same_from_ascii_and_binary() {
    let ascii = kcview::gmsh::read(&data("cube.msh"), 1e-3).unwrap();
    let binary = kcview::gmsh::read(&data("cube-bin.msh"), 1e-3).unwrap();
    for m in [&ascii, &binary] {
        assert_eq!(m.mesh.nodes.len(), 27);
        assert_eq!(m.mesh.hexes.len(), 8);
        for hex in &m.mesh.hexes {
            let v = hex_volume(&hex.map(|i| m.mesh.nodes[i]));
            assert!((v / 0.125e-9 - 1.0).abs() < 1e-9, "{v}");
        }
        assert_eq!(m.parts[&5], "cube");
        let bottom = m.node_set(None, Some("bottom")).unwrap();
        assert_eq!(bottom.len(), 9);
        assert!(bottom.iter().all(|&i| m.mesh.nodes[i].z == 0.0));
        assert_eq!(m.segment_set(None, Some("bottom")).unwrap().len(), 4);
    }
    assert_eq!(ascii.mesh.nodes, binary.mesh.nodes);
    assert_eq!(ascii.mesh.hexes, binary.mesh.hexes);
}

/// A Gmsh volume of tetrahedra is refused, naming the element type; a hexahedron mirrored (its
/// faces N1–N4 and N5–N8 swapped) is refused naming it; truncated and corrupted copies of the
/// cube never panic.
#[test]
fn gmsh_tetrahedra_are_refused_and_bad_files_never_panic() {
    let e = kcview::gmsh::read(&data("tet.msh"), 1.0)
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("elements of type Tet4") && e.contains("8-node hexahedra only"),
        "{e}"
    );
    let cube = std::fs::read_to_string(data("cube.msh")).unwrap();
    let mirrored = cube.replace("5 1 9 21 12 17 22 27 25 ", "5 17 22 27 25 1 9 21 12 ");
    assert_ne!(mirrored, cube);
    let e = kcview::gmsh::parse(mirrored.as_bytes(), Path::new("cube.msh"), 1.0)
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.starts_with("cube.msh: element 5 is inverted or flat"),
        "{e}"
    );
    // mshio keeps no line numbers: a refusal while the blocks are read names the block.
    let degenerate = cube.replace("5 1 9 21 12 17 22 27 25 ", "5 1 9 21 12 17 22 27 27 ");
    let e = kcview::gmsh::parse(degenerate.as_bytes(), Path::new("cube.msh"), 1.0)
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.starts_with("cube.msh: element 5 repeats a node")
            && e.ends_with("(in the $Elements block of volume 1)"),
        "{e}"
    );
    for name in ["cube.msh", "cube-bin.msh"] {
        let bytes = std::fs::read(data(name)).unwrap();
        let mut seed = common::Noise::new(11);
        for cut in (0..bytes.len()).step_by(7) {
            let _ = kcview::gmsh::parse(&bytes[..cut], Path::new(name), 1.0);
        }
        for _ in 0..500 {
            let mut copy = bytes.clone();
            let at = ((seed.next() + 1.0) * 0.5 * copy.len() as f64) as usize % copy.len();
            copy[at] = ((seed.next() + 1.0) * 127.0) as u8;
            let _ = kcview::gmsh::parse(&copy, Path::new(name), 1.0);
        }
    }
}

/// A rod meshed by Gmsh, not by kcview (`tests/data/rod.geo`: a quarter O-grid of its own,
/// 10 elements across the radius and 100 along, 9,191 nodes), gives the Taylor bar within the
/// published bands, 21.4 mm ± 2 % and 7.0 mm ± 5 % (measured: 21.620 mm and 6.814 mm, 11,786
/// steps; the built-in rod gives 21.622 and 6.842 mm). About 3 minutes on 2 threads: run with
/// `cargo test --release --test suite mesh_files::gmsh_rod -- --ignored --nocapture`.
#[test]
#[ignore = "3 minutes: the default-resolution Taylor bar on a Gmsh mesh"]
fn gmsh_rod_gives_the_taylor_bar() {
    let text = taylor_bar_on(&format!(
        "path = \"{}\"\nscale = 1e-3",
        data("rod.msh").display()
    ));
    let loaded = scenario::parse(&text, "gmsh rod", "gmsh-rod", &[]).unwrap();
    let (model, mut state) = loaded.build().unwrap();
    let (outcome, error) = common::run_to_end(&loaded, &model, &mut state, |_| {});
    assert_eq!(outcome, kcview::run::Outcome::Completed);
    let (length, radius) = common::taylor_bar_shape(&state);
    eprintln!(
        "gmsh rod: {} points, final length {:.3} mm, mushroom radius {:.3} mm, {} steps",
        model.points(),
        length * 1e3,
        radius * 1e3,
        state.clock.step
    );
    common::assert_taylor_bar_bands(length, radius, error, (0.02, 0.05));
}
