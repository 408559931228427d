//! Failure, broken links and fragments ([`kcview::fracture`]): a bar pulled apart at high
//! rate, in FE and in coupled mode.

use crate::common::run_to_end;
use kcview::run::Outcome;
use kcview::scenario;
use kcview::solver::{Model, State};
use kcview::Vec3;

/// Momentum Σ m v and its scale Σ m |v|.
fn momentum(model: &Model, state: &State, points: impl Iterator<Item = usize>) -> (Vec3, f64) {
    points.fold((Vec3::zeros(), 0.0), |(p, s), i| {
        let m = model.mass[i];
        (p + m * state.motion.v[i], s + m * state.motion.v[i].norm())
    })
}

/// The bar of `bar-pull-apart` (20 × 2 × 2 mm, 40 × 4 × 4 divisions, halves at ±60 m/s,
/// failure at ε̄ᵖ = 5 %) with `method`:
/// - it breaks into the expected pieces: the two halves (the 500 points on each side of the
///   middle plane, half the body's mass each, moving apart) and single-point debris, all of
///   it on the middle plane;
/// - the fragments' masses add up to the body's mass (1e-12 relative);
/// - the momentum Σ m v stays zero through conversion and fragmentation: |Σ m v| below 1e-10
///   of Σ m |v| at every step;
/// - no force acts across the crack: once the halves are apart, the net force on each half
///   is below 1e-10 of the sum of its nodal force magnitudes, and the force on a debris point
///   below 1e-10 of the largest nodal force (exactly zero for FE; RK nodal forces come from
///   the iterative solve Λᵀ f_u = f_d to a relative residual of 1e-12).
fn assert_pulled_apart(method: &str) {
    let loaded = scenario::load("bar-pull-apart", &[format!("method=\"{method}\"")]).unwrap();
    let (model, mut state) = loaded.build().unwrap();
    let body: f64 = model.mass.iter().sum();
    let nodes = &model.mesh.nodes;
    let spacing = 0.5e-3;
    let side = |i: usize| {
        if nodes[i].x < -0.25 * spacing {
            0
        } else if nodes[i].x > 0.25 * spacing {
            1
        } else {
            2
        }
    };
    let mut worst_momentum: f64 = 0.0;
    let mut worst_crack_force: f64 = 0.0;
    let mut apart_at = None;
    let (outcome, _) = run_to_end(&loaded, &model, &mut state, |s| {
        let (p, scale) = momentum(&model, s, 0..model.points());
        worst_momentum = worst_momentum.max(p.norm() / scale);
        let fragments = s.fragments(&model);
        let halves_apart = fragments.of_point[nodes.len() - 1] != fragments.of_point[0];
        if !halves_apart {
            return;
        }
        apart_at.get_or_insert(s.clock.time);
        for half in [0, 1] {
            let members = (0..model.points()).filter(|&i| side(i) == half);
            let (net, magnitude) = members.fold((Vec3::zeros(), 0.0), |(f, m), i| {
                (f + s.motion.force[i], m + s.motion.force[i].norm())
            });
            worst_crack_force = worst_crack_force.max(net.norm() / magnitude);
        }
        let links = s.fracture.as_ref().unwrap();
        let largest = s.motion.force.iter().map(|f| f.norm()).fold(0.0, f64::max);
        for i in (0..model.points()).filter(|&i| links.eroded[i]) {
            assert!(
                s.motion.force[i].norm() <= 1e-10 * largest,
                "debris point {i} at t = {:e}: {:?}",
                s.clock.time,
                s.motion.force[i]
            );
        }
    });
    assert_eq!(outcome, Outcome::Completed, "{method}");
    if method == "coupled" {
        assert!(
            !state.conversion.events.is_empty(),
            "the neck converts to RK"
        );
    }
    let apart_at = apart_at.unwrap_or_else(|| panic!("{method}: the bar did not break"));
    assert!(
        apart_at < 0.5 * loaded.scenario.end_time,
        "{method}: apart at {apart_at:e} s"
    );
    let fragments = state.fragments(&model);
    let mut pieces: Vec<_> = fragments.list.iter().filter(|f| f.points > 1).collect();
    pieces.sort_by(|a, b| a.centroid.x.total_cmp(&b.centroid.x));
    assert_eq!(pieces.len(), 2, "{method}: {:?}", fragments.list);
    for (half, piece) in pieces.iter().enumerate() {
        let members: Vec<usize> = (0..model.points()).filter(|&i| side(i) == half).collect();
        assert_eq!(piece.points, members.len(), "{method}: half {half}");
        assert!(members.iter().all(|&i| fragments.of_point[i] == piece.id));
        assert!(
            (piece.mass / (0.5 * body) - 1.0).abs() < 0.1,
            "{method}: {piece:?}"
        );
        let outward = if half == 0 { -1.0 } else { 1.0 };
        assert!(outward * piece.velocity.x > 10.0, "{method}: {piece:?}");
    }
    for f in fragments.list.iter().filter(|f| f.points == 1) {
        assert_eq!(
            side(f.id),
            2,
            "{method}: debris off the middle plane: {f:?}"
        );
    }
    let total: f64 = fragments.list.iter().map(|f| f.mass).sum();
    assert!(
        (total / body - 1.0).abs() < 1e-12,
        "{method}: mass {total:e} of {body:e}"
    );
    assert!(
        worst_momentum < 1e-10,
        "{method}: momentum {worst_momentum:e}"
    );
    assert!(
        worst_crack_force < 1e-10,
        "{method}: net force on a half {worst_crack_force:e}"
    );
}

#[test]
fn fe_bar_pulled_apart_breaks_into_its_halves() {
    assert_pulled_apart("fe");
}

#[test]
fn coupled_bar_pulled_apart_breaks_into_its_halves() {
    assert_pulled_apart("coupled");
}

/// Without a failure criterion the same bar only stretches: one fragment.
#[test]
fn without_failure_the_bar_holds() {
    let loaded = scenario::load(
        "bar-pull-apart",
        &["fracture={link_stretch=3.0}".to_string()],
    )
    .unwrap();
    let (model, mut state) = loaded.build().unwrap();
    let (outcome, _) = run_to_end(&loaded, &model, &mut state, |_| {});
    assert_eq!(outcome, Outcome::Completed);
    let fragments = state.fragments(&model);
    assert_eq!(fragments.list.len(), 1);
    let links = state.fracture.as_ref().unwrap();
    assert!(links.alive.iter().all(|&a| a));
}

/// Erosion is for points that are not fully converted: the bar pulled apart with an erosion
/// strain of 3 % and no failure criterion erodes points in FE and none in RK, whose points
/// carry their deformation as particles.
#[test]
fn erosion_spares_rk_points() {
    let eroded = |method: &str| {
        let loaded = scenario::load(
            "bar-pull-apart",
            &[
                format!("method=\"{method}\""),
                "fracture={erosion_plastic_strain=0.03}".into(),
                "end_time=10e-6".into(),
            ],
        )
        .unwrap();
        let (model, mut state) = loaded.build().unwrap();
        while state.clock.time < loaded.scenario.end_time {
            kcview::solver::step(&model, &mut state).unwrap();
        }
        let links = state.fracture.as_ref().unwrap();
        let count = links
            .events
            .iter()
            .filter(|b| b.kind == kcview::fracture::BreakKind::Eroded)
            .count();
        let strained = (0..model.points())
            .filter(|&i| {
                let k = model.material_of(i).variable("plastic_strain").unwrap();
                state.points.history[i * model.history_stride + k] >= 0.03
            })
            .count();
        (count, strained)
    };
    let (fe, fe_strained) = eroded("fe");
    let (rk, rk_strained) = eroded("rk");
    println!("eroded: fe {fe} of {fe_strained} strained past 3 %, rk {rk} of {rk_strained}");
    assert!(fe > 0, "fe erodes nothing");
    assert!(
        rk_strained > 0,
        "the rk bar never reaches the erosion strain"
    );
    assert_eq!(rk, 0);
}

/// Failed RK points whose deformation inverts become free debris and the run goes on: in the
/// `rk` bar of `bar-pull-apart` at rest, the nodes within 1.2 spacings of the bar's centre
/// are turned inside out (x = c − (X − c)) and the points within 4 spacings marked failed.
/// The force evaluation succeeds; some points became free debris (`Inverted` breaks), every
/// one of them failed, with no stress; 20 steps later (points left with too few linked
/// neighbours become debris the same way) their links are cut, the body's momentum (zero) is
/// kept to 1e-10 of Σ m |v|, and every force is finite. Not failed, the same points stop the evaluation
/// with an inverted point.
#[test]
fn failed_rk_points_that_invert_become_debris() {
    let sets = ["method=\"rk\"".to_string()];
    let loaded = scenario::load("bar-pull-apart", &sets).unwrap();
    let (model, mut state) = loaded.build().unwrap();
    state.motion.v.iter_mut().for_each(|v| *v = Vec3::zeros());
    let (lo, hi) = model.mesh.bounds();
    let centre = 0.5 * (lo + hi);
    let spacing = (hi.x - lo.x) / 40.0;
    let distance = |k: usize| (model.mesh.nodes[k] - centre).norm() / spacing;
    for k in 0..model.points() {
        if distance(k) < 1.2 {
            state.motion.x[k] = 2.0 * centre - model.mesh.nodes[k];
        }
    }
    state.sync_coefficients(&model).unwrap();
    let mut intact = state.clone();
    let error = kcview::solver::compute_forces(&model, &mut intact, 0.0).unwrap_err();
    assert!(
        matches!(error, kcview::solver::Failure::InvertedPoint { .. }),
        "{error}"
    );
    let failed: Vec<usize> = (0..model.points()).filter(|&k| distance(k) < 4.0).collect();
    for &k in &failed {
        state.fracture.as_mut().unwrap().failed[k] = true;
    }
    kcview::solver::compute_forces(&model, &mut state, 0.0).unwrap();
    let fracture = state.fracture.as_ref().unwrap();
    let debris: Vec<usize> = fracture
        .events
        .iter()
        .filter(|b| b.kind == kcview::fracture::BreakKind::Inverted)
        .map(|b| b.point)
        .collect();
    println!(
        "{} points failed, {} became debris",
        failed.len(),
        debris.len()
    );
    assert!(!debris.is_empty());
    for &k in &debris {
        assert!(fracture.failed[k] && fracture.eroded[k]);
        assert_eq!(state.points.stress[k], kcview::Mat3::zeros());
    }
    for _ in 0..20 {
        kcview::solver::step(&model, &mut state).unwrap();
    }
    let fracture = state.fracture.as_ref().unwrap();
    for &k in &debris {
        assert!((0..model.points()).all(|j| !fracture.linked(k, j)));
    }
    assert!(state
        .motion
        .force
        .iter()
        .all(|f| f.iter().all(|c| c.is_finite())));
    let (p, scale) = momentum(&model, &state, 0..model.points());
    assert!(
        p.norm() <= 1e-10 * scale.max(f64::MIN_POSITIVE),
        "momentum {p:?} of {scale:e}"
    );
}

/// A body that is all free debris has nothing that limits the step: its motion is ballistic,
/// and the step stays as it was instead of growing without bound (before, it became infinite
/// and the time with it). The bar of `bar-pull-apart` failing everywhere at the first step
/// (a threshold of 0), stepped directly: every point flies at its initial velocity.
#[test]
fn a_body_of_free_debris_keeps_its_step() {
    let sets = ["fracture.failure.threshold=0.0".to_string()];
    let loaded = scenario::load("bar-pull-apart", &sets).unwrap();
    let (model, mut state) = loaded.build().unwrap();
    let (first, v0) = (state.clock.dt, state.motion.v.clone());
    for _ in 0..20 {
        kcview::solver::step(&model, &mut state).unwrap();
    }
    let free = state.fragments(&model).list.len();
    assert_eq!(free, model.points(), "every point is its own fragment");
    assert_eq!(state.clock.dt, first);
    let t = state.clock.time;
    assert!((t - 20.0 * first).abs() < 1e-12 * t, "time {t:e}");
    for (i, (x, v)) in state.motion.x.iter().zip(&v0).enumerate() {
        let expected = model.mesh.nodes[i] + v * t;
        assert!(
            (x - expected).norm() < 1e-12,
            "point {i}: {x:?} against {expected:?}"
        );
    }
}

/// Debris contact ([`kcview::debris`]) between two blocks of free debris thrown at each
/// other: the bar of `bar-pull-apart` failing everywhere at the first step (a threshold of 0),
/// its halves at +60 and −60 m/s towards the middle plane, to 12 µs, when without contact
/// they would have passed 1.4 node spacings into each other. With contact:
/// - momentum stays zero (1e-12 of Σ m |v|) and the energy balance holds to 1e-12 of the
///   initial energy: no force acts but the impulses, and the kinetic energy they take is the
///   contact energy;
/// - no two points come closer than 0.9 of their contact distance (one node spacing; measured
///   0.982): a pair closes only by what it approaches in the step before its contact acts;
/// - two equal halves with no net momentum colliding perfectly inelastically end at rest: less
///   than 1 % of the kinetic energy is left (measured: 2e-14 of it).
///
/// Without contact the same halves pass into each other: a point of the left half ends right
/// of a point of the right half on the same line.
#[test]
fn free_debris_thrown_together_collides_instead_of_passing_through() {
    let run = |contact: bool| {
        let sets = [
            "fracture.failure.threshold=0.0".to_string(),
            format!("fracture.debris_contact={contact}"),
        ];
        let loaded = scenario::load("bar-pull-apart", &sets).unwrap();
        let (model, mut state) = loaded.build().unwrap();
        for (v, x) in state.motion.v.iter_mut().zip(&model.mesh.nodes) {
            *v = Vec3::new(-60.0 * x.x.signum(), 0.0, 0.0);
            if x.x.abs() < 1e-9 {
                *v = Vec3::zeros();
            }
        }
        let scale: f64 = (0..model.points())
            .map(|i| model.mass[i] * state.motion.v[i].norm())
            .sum();
        let e0 = state.energies(&model).kinetic;
        let mut closest = f64::INFINITY;
        let spacing = 0.5e-3;
        let nodes = &model.mesh.nodes;
        // The nearest neighbours: the pairs one spacing apart.
        let nearest: Vec<(usize, usize)> = (0..model.points())
            .flat_map(|i| (i + 1..model.points()).map(move |j| (i, j)))
            .filter(|&(i, j)| (nodes[i] - nodes[j]).norm() < 1.01 * spacing)
            .collect();
        while state.clock.time < 12e-6 {
            kcview::solver::step(&model, &mut state).unwrap();
            let (p, _) = momentum(&model, &state, 0..model.points());
            assert!(p.norm() <= 1e-12 * scale, "momentum {p:?}");
            let e = state.energies(&model);
            assert!(
                (e.kinetic + e.contact - e0).abs() <= 1e-12 * e0,
                "{} + {} against {e0}",
                e.kinetic,
                e.contact
            );
            let x = &state.motion.x;
            for &(i, j) in &nearest {
                closest = closest.min((x[i] - x[j]).norm() / spacing);
            }
        }
        let crossed = (0..model.points()).any(|i| {
            (0..model.points()).any(|j| {
                let line = (nodes[i].yz() - nodes[j].yz()).norm() < 1e-9;
                line && nodes[i].x < 0.0
                    && nodes[j].x > 0.0
                    && state.motion.x[i].x > state.motion.x[j].x
            })
        });
        let left = state.energies(&model).kinetic / e0;
        (closest, crossed, left)
    };
    let (closest, crossed, left) = run(true);
    println!("with contact: closest {closest:.3} spacings, kinetic energy left {left:.2e}");
    assert!(closest > 0.9, "{closest}");
    assert!(!crossed);
    assert!(left < 0.01, "{left}");
    let (_, crossed, left) = run(false);
    assert!(crossed);
    assert!((left - 1.0).abs() < 1e-12, "{left}");
}

/// The built-in scenario `name` with the override `first` and then `overrides`, run to its end,
/// which it must reach.
fn completed(name: &str, first: &str, overrides: &[&str]) -> (Model, State) {
    let all: Vec<String> = std::iter::once(first)
        .chain(overrides.iter().copied())
        .map(str::to_string)
        .collect();
    let loaded = scenario::load(name, &all).unwrap();
    let (model, mut state) = loaded.build().unwrap();
    let (outcome, _) = run_to_end(&loaded, &model, &mut state, |_| {});
    assert_eq!(outcome, Outcome::Completed, "{name} {all:?}");
    (model, state)
}

/// A reference position in µm, turned by (x, y, z) → (z, x, y) with `turn`: the key that matches
/// the points of a model and of the same model turned.
fn position_key(p: Vec3, turn: bool) -> [i64; 3] {
    let p = if turn { Vec3::new(p.z, p.x, p.y) } else { p };
    [p.x, p.y, p.z].map(|c| (c * 1e6).round() as i64)
}

/// The points of a run that have failed, by [`position_key`], in increasing order.
fn failed_points((model, state): &(Model, State), turn: bool) -> Vec<[i64; 3]> {
    let fracture = state.fracture.as_ref().unwrap();
    let mut set: Vec<[i64; 3]> = (0..model.points())
        .filter(|&i| fracture.failed[i])
        .map(|i| position_key(model.mesh.nodes[i], turn))
        .collect();
    set.sort_unstable();
    set
}

/// `kalthoff-winkler` (fe, crack tracking) and the same plate turned by (x, y, z) → (z, x, y),
/// its thickness along x: to 40 µs the same points fail, matched by their turned reference
/// positions. On the plate's grid some failed points lie exactly the tracking radius (three
/// spacings) from a point about to fail, and whether they counted in the crack around it
/// depended on the round-off of its spacing; by 39.5 µs the turned plate had failed 48 points
/// against 52, and by 80 µs 158 against 212.
#[test]
fn a_tracked_crack_does_not_depend_on_the_orientation() {
    let run = |overrides: &[&str]| completed("kalthoff-winkler", "end_time=40e-6", overrides);
    let scene = run(&[]);
    let turned = run(&[
        "mesh.size=[4.5e-3,100e-3,100e-3]",
        "mesh.divisions=[1,100,100]",
        "mesh.cutouts=[{min=[-1.0,-1.0,25e-3],max=[1.0,50e-3,26e-3]}]",
        "condition.0.nodes={min=[0.0,0.0,0.0],max=[4.5e-3,0.0,25e-3]}",
        "condition.0.velocity={y=16.5}",
        "condition.1.axis=\"z\"",
        "condition.2.axis=\"x\"",
    ]);
    let (failed, turned_failed) = (failed_points(&scene, true), failed_points(&turned, false));
    assert!(failed.len() > 20, "{} failed", failed.len());
    assert_eq!(failed, turned_failed, "failed points");
}

/// The coarse slab of `slab-perforation` (12 × 12 × 15, coupled) struck along −z, and the same
/// slab turned so that it is struck along −x: (x, y, z) → (z, x, y), the thickness along x and
/// the symmetry planes normal to y and z. To 0.45 ms the same points fail and the visibility
/// criterion cuts the same links, each point matched by its turned reference position (to
/// 1 µm); measured: 124 points failed or free and 40 links cut, both ways. A link used to be
/// tested only from its lower-numbered end, so the turned slab, numbered otherwise, cut 39
/// links against 37 (and 61 against 55 by 0.15 ms with the time step of then).
#[test]
fn failure_and_cut_links_do_not_depend_on_the_orientation() {
    let run = |overrides: &[&str]| completed("slab-perforation", "end_time=0.45e-3", overrides);
    let along_z = run(&["mesh.divisions=[12,12,15]"]);
    let along_x = run(&[
        "mesh.size=[0.178,0.305,0.305]",
        "mesh.divisions=[15,12,12]",
        "mesh.grading=[1.0,5.0,5.0]",
        "condition.0.axis=\"y\"",
        "condition.1.axis=\"z\"",
        "condition.2.tip=[0.1781,0.0,0.0]",
        "condition.2.velocity=[-750.0,0.0,0.0]",
    ]);
    // A point's key: its reference position in the frame of the slab struck along −x.
    let keys = |(model, _): &(Model, State), turn: bool| -> Vec<[i64; 3]> {
        model
            .mesh
            .nodes
            .iter()
            .map(|&p| position_key(p, turn))
            .collect()
    };
    let (z_keys, x_keys) = (keys(&along_z, true), keys(&along_x, false));
    let cut = |(_, state): &(Model, State), keys: &[[i64; 3]]| {
        let fracture = state.fracture.as_ref().unwrap();
        let mut set: Vec<([i64; 3], [i64; 3])> = fracture
            .cut_links()
            .map(|(i, j)| (keys[i].min(keys[j]), keys[i].max(keys[j])))
            .collect();
        set.sort_unstable();
        set
    };
    let (z_failed, x_failed) = (
        failed_points(&along_z, true),
        failed_points(&along_x, false),
    );
    assert!(!z_failed.is_empty());
    assert_eq!(z_failed, x_failed, "failed points");
    let (z_cut, x_cut) = (cut(&along_z, &z_keys), cut(&along_x, &x_keys));
    assert!(!z_cut.is_empty());
    assert_eq!(z_cut.len(), x_cut.len(), "cut links");
    assert_eq!(z_cut, x_cut, "cut links");
}

/// `bar-pull-apart` in fe along x (the scene) and turned to lie along z, (x, y, z) → (y, z, x):
/// the same steps, and the same points fail at the same times (to 1e-12 s), matched by their
/// turned reference positions. In the halves' rigid motion tr D is round-off, and its sign used
/// to switch the bulk viscosity's linear term in the time step on and off; along z the first
/// failure came at 1.7734 µs against 1.7781 µs along x.
#[test]
fn the_bar_pulled_apart_along_z_is_the_bar_along_x() {
    let run = |overrides: &[&str]| completed("bar-pull-apart", "method=\"fe\"", overrides);
    let along_x = run(&[]);
    let along_z = run(&[
        "mesh.origin=[-1e-3,-1e-3,-10e-3]",
        "mesh.size=[2e-3,2e-3,20e-3]",
        "mesh.divisions=[4,4,40]",
        "condition.0.velocity=[0.0,0.0,-60.0]",
        "condition.0.nodes={min=[-1.0,-1.0,-1.0],max=[1.0,1.0,-0.25e-3]}",
        "condition.1.velocity=[0.0,0.0,60.0]",
        "condition.1.nodes={min=[-1.0,-1.0,0.25e-3],max=[1.0,1.0,1.0]}",
    ]);
    assert_eq!(along_x.1.clock.step, along_z.1.clock.step, "steps");
    // Each failure: its time and its point's reference position in the frame along x, in µm.
    let failures = |(model, state): &(Model, State), turn: bool| {
        let mut list: Vec<(f64, [i64; 3])> = state
            .fracture
            .as_ref()
            .unwrap()
            .events
            .iter()
            .filter(|e| e.kind == kcview::fracture::BreakKind::Failed)
            .map(|e| (e.time, position_key(model.mesh.nodes[e.point], turn)))
            .collect();
        list.sort_by_key(|e| e.1);
        list
    };
    let (x_failures, z_failures) = (failures(&along_x, false), failures(&along_z, true));
    assert!(!x_failures.is_empty());
    assert_eq!(x_failures.len(), z_failures.len(), "failures");
    for (a, b) in x_failures.iter().zip(&z_failures) {
        assert_eq!(a.1, b.1, "failed point");
        assert!(
            (a.0 - b.0).abs() <= 1e-12,
            "point at {:?} µm: {:e} s against {:e} s",
            a.1,
            a.0,
            b.0
        );
    }
}
