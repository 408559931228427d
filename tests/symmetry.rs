//! Symmetric models: a part of a mirror-symmetric body, bounded by symmetry planes, gives the
//! whole body's answer restricted to that part, to round-off, in fe, rk and coupled mode
//! (`docs/method.md#symmetry`).

use std::collections::HashMap;

use crate::common::run_to_end;
use kcview::run::Outcome;
use kcview::scenario::{self, Loaded};
use kcview::solver::{Model, State};
use kcview::Vec3;

/// Runs `loaded` to its end; the model and the final state.
fn run(loaded: &Loaded) -> (Model, State) {
    let (model, mut state) = loaded.build().unwrap();
    let (outcome, _) = run_to_end(loaded, &model, &mut state, |_| {});
    assert_eq!(outcome, Outcome::Completed, "{}", loaded.source);
    (model, state)
}

/// The largest distance between the final positions of the part's nodes and those of the same
/// nodes (by reference position) of the whole body, over the part's largest displacement.
fn part_against_whole(part: (&Model, &State), whole: (&Model, &State)) -> f64 {
    let key = |x: &Vec3| [x.x, x.y, x.z].map(|c| (c * 1e9).round() as i64);
    let whole_nodes: HashMap<[i64; 3], usize> = whole
        .0
        .mesh
        .nodes
        .iter()
        .enumerate()
        .map(|(i, x)| (key(x), i))
        .collect();
    let (mut difference, mut displacement) = (0.0f64, 0.0f64);
    for (i, reference) in part.0.mesh.nodes.iter().enumerate() {
        let j = whole_nodes[&key(reference)];
        assert!((whole.0.mesh.nodes[j] - reference).norm() < 1e-12);
        let x = part.1.motion.x[i];
        difference = difference.max((x - whole.1.motion.x[j]).norm());
        displacement = displacement.max((x - reference).norm());
    }
    difference / displacement
}

/// The final length (highest point), footprint radius (largest distance from the axis) and
/// rim mean radius ([`kcview::study::footprint`]) of a Taylor rod (m).
fn shape(model: &Model, state: &State) -> [f64; 3] {
    let length = state.motion.x.iter().map(|p| p.z).fold(f64::MIN, f64::max);
    let (radius, rim) = kcview::study::footprint(model, state);
    [length, radius, rim]
}

/// The Taylor rod at 3 × 30 divisions to 80 µs in `method`, as the quarter model of the
/// built-in scenario (symmetry planes x = 0 and y = 0) and built whole on the same nodes (the
/// whole cylinder's mesh is the quarter turned four times; no symmetry conditions).
fn quarter_and_whole(method: &str) -> ((Model, State), (Model, State)) {
    let mut own = vec![
        format!("method=\"{method}\""),
        "mesh.radial_divisions=3".to_string(),
        "mesh.axial_divisions=30".to_string(),
        "trigger=[{variable=\"plastic_strain\", threshold=0.5}]".to_string(),
    ];
    if method != "coupled" {
        own.pop();
    }
    let quarter = scenario::load("taylor-bar", &own).unwrap();
    own.push("mesh.quarter=false".to_string());
    own.push(
        "condition=[{type=\"initial-velocity\", velocity=[0.0, 0.0, -227.0]}, \
         {type=\"rigid-wall\", point=[0.0, 0.0, 0.0], normal=[0.0, 0.0, 1.0]}]"
            .to_string(),
    );
    let whole = scenario::load("taylor-bar", &own).unwrap();
    (run(&quarter), run(&whole))
}

/// The quarter Taylor rod is the whole rod: final length, footprint radius and rim mean radius
/// within 0.1 %, and every node of the quarter where the same node of the whole rod is to 1e-9 of the
/// largest displacement (measured at 3 × 30: fe 2.7e-15, rk 1.2e-13, coupled 3.7e-14, and the
/// coupled quarter converts; before the mirror images
/// (`docs/decisions.md#symmetric-models`) the quarter's footprint at 6 × 60 was 6.231 mm in fe
/// against the whole rod's 5.944 mm).
fn assert_quarter_taylor_bar_is_the_whole_rod(method: &str) {
    let ((qm, qs), (wm, ws)) = quarter_and_whole(method);
    let (quarter, whole) = (shape(&qm, &qs), shape(&wm, &ws));
    let nodes = part_against_whole((&qm, &qs), (&wm, &ws));
    println!("{method}: quarter {quarter:?} whole {whole:?} m, nodes {nodes:.1e}");
    for (k, what) in ["length", "radius", "rim mean radius"]
        .into_iter()
        .enumerate()
    {
        assert!(
            (quarter[k] / whole[k] - 1.0).abs() < 1e-3,
            "{method}: {what} {} against {}",
            quarter[k],
            whole[k]
        );
    }
    assert!(nodes < 1e-9, "{method}: nodes {nodes:e}");
    if method == "coupled" {
        let converted = qs.conversion.coupling.iter().filter(|&&r| r > 0.0).count();
        assert!(converted > 0, "coupled: no point of the quarter converted");
    }
}

/// [`assert_quarter_taylor_bar_is_the_whole_rod`] in fe.
#[test]
fn quarter_taylor_bar_is_the_whole_rod_in_fe() {
    assert_quarter_taylor_bar_is_the_whole_rod("fe");
}

/// [`assert_quarter_taylor_bar_is_the_whole_rod`] in rk.
#[test]
fn quarter_taylor_bar_is_the_whole_rod_in_rk() {
    assert_quarter_taylor_bar_is_the_whole_rod("rk");
}

/// [`assert_quarter_taylor_bar_is_the_whole_rod`] in coupled mode.
#[test]
fn quarter_taylor_bar_is_the_whole_rod_in_coupled() {
    assert_quarter_taylor_bar_is_the_whole_rod("coupled");
}

/// A J2 steel block whose faces y = 0 and x = ±20 mm are held while it moves at 20 m/s along
/// z: the held faces shear it, through the symmetry plane x = 0 too (∂v_z/∂y there). The half
/// x ≥ 0 with a symmetry plane, in fe and rk mode, keeps every node where the same node of the
/// whole block is to 1e-9 of the largest displacement over 400 steps (measured: fe 1.3e-13, rk
/// 9.3e-13; without averaging the plane points' tensors over their mirror images, fe 6.8e-2).
/// The same for a KCC concrete block with the crack band at 1 m/s, whose law is evaluated at
/// the sub-cells (docs/method.md#crack-band), so a plane point's mean stress is averaged over
/// its mirror images too; its damage reaches the peak (δ = 1.04 in fe, 0.86 in rk), where
/// softening would let round-off grow (measured: fe 1.3e-12, rk 7.0e-12; without averaging
/// the mean stress, fe 1.6e-5).
#[test]
fn a_sheared_half_block_is_the_whole_block() {
    const STEEL: &str = r#"
[[material]]
name = "block"
model = "j2"
density = 7850.0
youngs_modulus = 200e9
poisson_ratio = 0.3
yield_stress = 300e6
tangent_modulus = 1e9
"#;
    const CONCRETE: &str = r#"
[[material]]
name = "block"
model = "kcc"
density = 2400.0
compressive_strength = 45.4e6
crack_band = true
"#;
    let block = |half: bool, method: &str, (material, speed): (&str, f64)| {
        let (origin, size, nx, conditions) = if half {
            (
                "[0.0, 0.0, 0.0]",
                "[0.02, 0.02, 0.02]",
                5,
                r#"{type="symmetry", axis="x"}"#,
            )
        } else {
            (
                "[-0.02, 0.0, 0.0]",
                "[0.04, 0.02, 0.02]",
                10,
                r#"{type="fixed", nodes={plane="x", at=-0.02}}"#,
            )
        };
        format!(
            r#"
method = "{method}"
end_time = 1.0
condition = [
  {conditions},
  {{type="initial-velocity", velocity=[0.0, 0.0, {speed}]}},
  {{type="fixed", nodes={{plane="x", at=0.02}}}},
  {{type="fixed", nodes={{plane="y", at=0.0}}}},
]
[mesh]
type = "block"
origin = {origin}
size = {size}
divisions = [{nx}, 5, 5]
material = "block"
{material}"#
        )
    };
    let cases = [
        ("fe", (STEEL, 20.0)),
        ("rk", (STEEL, 20.0)),
        ("fe", (CONCRETE, 1.0)),
        ("rk", (CONCRETE, 1.0)),
    ];
    for (method, material) in cases {
        let states: Vec<(Model, State)> = [true, false]
            .into_iter()
            .map(|half| {
                let text = block(half, method, material);
                let loaded = scenario::parse(&text, "block", "block", &[]).unwrap();
                let (model, mut state) = loaded.build().unwrap();
                for _ in 0..400 {
                    kcview::solver::step(&model, &mut state).unwrap();
                }
                (model, state)
            })
            .collect();
        let (half, whole) = (&states[0], &states[1]);
        let nodes = part_against_whole((&half.0, &half.1), (&whole.0, &whole.1));
        let kind = if material.0 == STEEL {
            "steel"
        } else {
            "concrete"
        };
        println!("{method}, {kind}: nodes {nodes:.1e}");
        assert!(nodes < 1e-9, "{method}, {kind}: nodes {nodes:e}");
    }
}

/// A slab of `slab-perforation`'s concrete, 0.2 × 0.2 × 0.178 m, struck head on by its
/// projectile at 750 m/s to 0.2 ms, in fe and coupled mode with the scene's failure, erosion
/// and conversion: the quarter (8 × 8 × 10 elements, symmetry planes x = 0 and y = 0, a
/// quarter of the projectile's mass) and the whole slab on the same nodes (16 × 16 × 10, no
/// symmetry conditions). The projectile's speed agrees to 1e-9, the quarter's failed points are
/// the whole slab's on the same nodes, and every node of the quarter is where the same node of
/// the whole slab is to 1e-9 of the largest displacement.
#[test]
fn a_quarter_slab_is_the_whole_slab() {
    let projectile = |mass: f64| {
        format!(
            "{{type=\"rigid-projectile\", nose=\"ogive\", crh=3.0, radius=12.7e-3, \
             length=143.7e-3, mass={mass}, tip=[0.0, 0.0, 0.1781], velocity=[0.0, 0.0, -750.0]}}"
        )
    };
    for method in ["fe", "coupled"] {
        let common = [
            format!("method=\"{method}\""),
            "end_time=0.2e-3".to_string(),
            "mesh.grading=[1.0, 1.0, 1.0]".to_string(),
        ];
        let mut quarter = common.to_vec();
        quarter.extend([
            "mesh.size=[0.1, 0.1, 0.178]".to_string(),
            "mesh.divisions=[8, 8, 10]".to_string(),
            format!(
                "condition=[{{type=\"symmetry\", axis=\"x\"}}, {{type=\"symmetry\", axis=\"y\"}}, {}]",
                projectile(0.125)
            ),
        ]);
        let mut whole = common.to_vec();
        whole.extend([
            "mesh.origin=[-0.1, -0.1, 0.0]".to_string(),
            "mesh.size=[0.2, 0.2, 0.178]".to_string(),
            "mesh.divisions=[16, 16, 10]".to_string(),
            format!("condition=[{}]", projectile(0.5)),
        ]);
        let (qm, qs) = run(&scenario::load("slab-perforation", &quarter).unwrap());
        let (wm, ws) = run(&scenario::load("slab-perforation", &whole).unwrap());
        let (q_speed, w_speed) = (
            qs.contact.projectiles[0].speed,
            ws.contact.projectiles[0].speed,
        );
        let nodes = part_against_whole((&qm, &qs), (&wm, &ws));
        let key = |x: &Vec3| [x.x, x.y, x.z].map(|c| (c * 1e9).round() as i64);
        let whole_failed: HashMap<[i64; 3], bool> = wm
            .mesh
            .nodes
            .iter()
            .zip(&ws.fracture.as_ref().unwrap().failed)
            .map(|(x, &f)| (key(x), f))
            .collect();
        let q_failed = &qs.fracture.as_ref().unwrap().failed;
        let failed = q_failed.iter().filter(|&&f| f).count();
        let mismatched = qm
            .mesh
            .nodes
            .iter()
            .zip(q_failed)
            .filter(|(x, &f)| whole_failed[&key(x)] != f)
            .count();
        println!(
            "{method}: speed {q_speed} against {w_speed} m/s, {failed} failed, \
             {mismatched} mismatched, nodes {nodes:.1e}"
        );
        assert!(failed > 0, "{method}: no point failed");
        assert!(
            (q_speed / w_speed - 1.0).abs() < 1e-9,
            "{method}: speed {q_speed} against {w_speed}"
        );
        assert_eq!(mismatched, 0, "{method}: failed points");
        assert!(nodes < 1e-9, "{method}: nodes {nodes:e}");
    }
}
