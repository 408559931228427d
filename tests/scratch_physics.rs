use kcview::scenario;
use kcview::solver;

#[test]
#[ignore]
fn taylor_quick() {
    let sets: Vec<String> = std::env::var("SETS")
        .unwrap_or_default()
        .split_whitespace()
        .map(String::from)
        .collect();
    let name = std::env::var("SCEN").unwrap_or("taylor-bar".into());
    let loaded = scenario::load(&name, &sets).unwrap();
    let (model, mut state) = loaded.build().unwrap();
    let t0 = std::time::Instant::now();
    let e0 = state.energies(&model);
    println!(
        "points {} elems {} dt0 {:.3e} KE0 {:.4}",
        model.points(),
        model.mesh.hexes.len(),
        state.dt,
        e0.kinetic
    );
    let end = loaded.scenario.end_time;
    let mut next = 0.0;
    while state.time < end * (1.0 - 1e-12) {
        state.dt = state.dt.min(end - state.time);
        if let Err(e) = solver::step(&model, &mut state) {
            println!("FAIL {e}");
            break;
        }
        if state.time >= next {
            let e = state.energies(&model);
            let zmax = state.x.iter().map(|x| x.z).fold(f64::MIN, f64::max);
            println!("t {:.2e} step {} dt {:.3e} KE {:.3} IE {:.3} stab {:.3} visc {:.3} cont {:.3} ext {:.3} err {:.2e} zmax {:.4}", state.time, state.step, state.dt, e.kinetic, e.internal, e.stabilization, e.viscous, e.contact, e.external_work, e.balance_error(), zmax*1e3);
            next += end / 20.0;
        }
    }
    let wall = t0.elapsed().as_secs_f64();
    let zmax = state.x.iter().map(|x| x.z).fold(f64::MIN, f64::max);
    let rall = state
        .x
        .iter()
        .map(|x| (x.x * x.x + x.y * x.y).sqrt())
        .fold(0.0, f64::max);
    println!("rall {:.3}", rall * 1e3);
    let rmax = state
        .x
        .iter()
        .filter(|x| x.z < 0.5e-3)
        .map(|x| (x.x * x.x + x.y * x.y).sqrt())
        .fold(0.0, f64::max);
    let epmax = (0..model.points())
        .map(|i| state.variable(&model, i, "plastic_strain").unwrap_or(0.0))
        .fold(0.0, f64::max);
    let vol: f64 = (0..model.points())
        .map(|i| model.integration.volume[i] * state.points[i].def_grad.determinant())
        .sum();
    let v0: f64 = model.integration.volume.iter().sum();
    let jmin = state
        .points
        .iter()
        .map(|w| w.def_grad.determinant())
        .fold(f64::MAX, f64::min);
    let jmax = state
        .points
        .iter()
        .map(|w| w.def_grad.determinant())
        .fold(f64::MIN, f64::max);
    println!(
        "vol ratio {:.5} jmin {:.4} jmax {:.4}",
        vol / v0,
        jmin,
        jmax
    );
    for zc in [0.0, 0.5e-3, 1e-3, 2e-3, 4e-3, 8e-3, 12e-3, 16e-3, 20e-3] {
        let r = state
            .x
            .iter()
            .filter(|x| (x.z - zc).abs() < 0.3e-3)
            .map(|x| (x.x * x.x + x.y * x.y).sqrt())
            .fold(0.0, f64::max);
        print!("z{:.1}:r{:.2} ", zc * 1e3, r * 1e3);
    }
    println!();
    println!("final length {:.3} mm, radius {:.3} mm, ep max {:.3}, steps {}, wall {:.2}s, us/node-cycle {:.3}", zmax*1e3, rmax*1e3, epmax, state.step, wall, wall*1e6/(state.step as f64 * model.points() as f64));
}
