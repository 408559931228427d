//! Material-point verification through the driver (`kcview material`): the BCJ and KCC
//! models (`docs/method.md#bcj`, `docs/method.md#kcc`) on the paths a material is calibrated
//! on, and both inside the solver.

use crate::common;

use kcview::material::{Bcj, Material};
use kcview::material_point::{self, Case, Row};

fn case(name: &str, sets: &[&str]) -> Case {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    material_point::load(name, &sets).unwrap_or_else(|e| panic!("{e}"))
}

fn run(case: &Case) -> Vec<Row> {
    let (rows, error) = material_point::run(case);
    assert!(error.is_none(), "{}: {error:?}", case.name);
    rows
}

fn var(case: &Case, row: &Row, name: &str) -> f64 {
    row.history[case.material.variable(name).expect("variable")]
}

fn bcj(case: &Case) -> Bcj {
    match case.material {
        Material::Bcj(b) => b,
        _ => panic!("not BCJ"),
    }
}

/// Quasi-static isothermal tension of 4340 (295 K, 2e−3 /s) follows its calibration: at
/// every plastic strain up to 0.25 the axial stress equals the uniaxial solution of the BCJ
/// equations, (1 − φ)(α + κ + Y + V asinh(ε̄̇ᵖ/f)) with α, κ and φ integrated here by RK4 in
/// ε̄ᵖ, to 0.5 % (the driver takes 1000 steps; its recovery terms are first order).
///
/// Against the Johnson–Cook 4340 curve (A = 792 MPa, B = 510 MPa, n = 0.26, no rate term
/// below 1 /s) the test prints the difference; measured: −10.6 % at ε̄ᵖ = 0.002, −9.9 % at
/// 0.05, −5.8 % at 0.1, −2.0 % at 0.2 (of which −2.5 % is the initial damage φ₀ = 0.0253).
#[test]
fn bcj_quasi_static_tension_follows_its_calibration() {
    let c = case(
        "bcj-4340-tension",
        &["path.final_strain=0.25", "path.steps=1000"],
    );
    let b = bcj(&c);
    let rows = run(&c);
    let k = b.functions(295.0);
    let rate = 2e-3;
    let beta = b.damage_beta();
    let m = b.damage_exponent;
    // y = (α, κ, φ) in ε̄ᵖ, uniaxial: α is the back stress's axial von Mises part.
    let slope = |y: [f64; 3]| {
        let dt = 1.0 / rate;
        [
            k.h - (k.rd + k.rs * dt) * y[0] * y[0],
            k.big_h - (k.big_rd + k.big_rs * dt) * y[1] * y[1],
            ((1.0 - y[2]).powf(-m) - (1.0 - y[2])) * (beta / 3.0).sinh(),
        ]
    };
    let mut y = [0.0, 0.0, b.initial_damage];
    let mut ep = 0.0;
    let h = 1e-5;
    let mut checked = 0;
    for target in [0.002, 0.05, 0.1, 0.2] {
        while ep < target - 0.5 * h {
            let add = |a: [f64; 3], s: [f64; 3], f: f64| {
                [a[0] + f * s[0], a[1] + f * s[1], a[2] + f * s[2]]
            };
            let k1 = slope(y);
            let k2 = slope(add(y, k1, 0.5 * h));
            let k3 = slope(add(y, k2, 0.5 * h));
            let k4 = slope(add(y, k3, h));
            for i in 0..3 {
                y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
            ep += h;
        }
        // The driver's row nearest this plastic strain, and its own plastic rate.
        let row = rows
            .iter()
            .min_by(|a, b| {
                let d = |r: &Row| (var(&c, r, "plastic_strain") - target).abs();
                d(a).total_cmp(&d(b))
            })
            .expect("rows");
        let ep_row = var(&c, row, "plastic_strain");
        assert!((ep_row - target).abs() < 5e-4, "no row near ε̄ᵖ = {target}");
        // Shift the analytic state to the row's plastic strain (first order, h ≪ 5e-4).
        let s = slope(y);
        let yr = [0, 1, 2].map(|i| y[i] + s[i] * (ep_row - ep));
        let rate_row = var(&c, row, "plastic_strain_rate");
        let expected = (1.0 - yr[2]) * (yr[0] + yr[1] + k.y + k.v * (rate_row / k.f).asinh());
        let got = row.axial_stress;
        assert!(
            (got / expected - 1.0).abs() < 5e-3,
            "ε̄ᵖ = {ep_row}: {got} against {expected}"
        );
        let jc = 792e6 + 510e6 * ep_row.powf(0.26);
        eprintln!(
            "ε̄ᵖ = {ep_row:.4}: BCJ {:.1} MPa, its equations {:.1} MPa, Johnson–Cook {:.1} MPa ({:+.1} %)",
            got / 1e6,
            expected / 1e6,
            jc / 1e6,
            100.0 * (got / jc - 1.0)
        );
        checked += 1;
    }
    assert_eq!(checked, 4);
    // The lateral stress condition held at every step.
    for r in &rows {
        assert!(r.lateral_stress.abs() <= 1e-9 * r.axial_stress.abs().max(1.0));
    }
}

/// The flow stress rises with the strain rate (2e−3, 570 and 1e4 /s, adiabatic) and falls
/// with the temperature (295, 500 and 800 K, quasi-static and isothermal), compared at an
/// axial strain of 0.05.
#[test]
fn bcj_flow_stress_rises_with_rate_and_falls_with_temperature() {
    let end_stress = |sets: &[&str]| {
        let mut all = vec!["path.final_strain=0.05", "path.steps=500"];
        all.extend_from_slice(sets);
        let c = case("bcj-4340-tension", &all);
        run(&c).last().expect("rows").axial_stress
    };
    let by_rate: Vec<f64> = ["2e-3", "570", "1e4"]
        .iter()
        .map(|r| {
            end_stress(&[
                &format!("path.strain_rate={r}"),
                "material.taylor_quinney=0.9",
            ])
        })
        .collect();
    let by_temperature: Vec<f64> = ["295", "500", "800"]
        .iter()
        .map(|t| end_stress(&[&format!("temperature={t}")]))
        .collect();
    eprintln!("by rate {by_rate:?}, by temperature {by_temperature:?}");
    assert!(by_rate.windows(2).all(|w| w[1] > w[0]), "{by_rate:?}");
    assert!(
        by_temperature.windows(2).all(|w| w[1] < w[0]),
        "{by_temperature:?}"
    );
}

/// A 10× change of the step (300 against 3000 steps to 0.3 at 1e3 /s, adiabatic) changes
/// the end stress, plastic strain, damage rise and temperature rise by less than 1 %.
#[test]
fn bcj_results_do_not_depend_on_the_step_size() {
    let end = |steps: &str| {
        let c = case(
            "bcj-4340-tension",
            &[
                "path.final_strain=0.3",
                "path.strain_rate=1e3",
                &format!("path.steps={steps}"),
                "material.taylor_quinney=0.9",
            ],
        );
        let rows = run(&c);
        let last = rows.last().expect("rows").clone();
        let phi0 = bcj(&c).initial_damage;
        [
            last.axial_stress,
            var(&c, &last, "plastic_strain"),
            var(&c, &last, "damage") - phi0,
            var(&c, &last, "temperature") - 295.0,
        ]
    };
    let (coarse, fine) = (end("300"), end("3000"));
    for (name, (a, b)) in [
        "stress",
        "plastic strain",
        "damage rise",
        "temperature rise",
    ]
    .iter()
    .zip(coarse.iter().zip(&fine))
    {
        assert!(*b > 0.0, "{name}");
        assert!((a / b - 1.0).abs() < 1e-2, "{name}: {a} against {b}");
    }
}

/// Uniaxial tension (triaxiality 1/3 exactly) fails at the calibrated strain: the effective
/// plastic strain where φ reaches 0.99 is within 1 % of the closed form
/// (Φ(0.99) − Φ(φ₀)) / sinh(β/3); from then on the point carries no stress at all.
#[test]
fn bcj_tension_fails_at_the_calibrated_strain() {
    let c = case("bcj-4340-tension", &[]);
    let b = bcj(&c);
    let rows = run(&c);
    let failed = rows
        .iter()
        .position(|r| var(&c, r, "damage") >= 0.99)
        .expect("the point fails");
    let strain = var(&c, &rows[failed], "plastic_strain");
    let expected = b.failure_strain(1.0 / 3.0);
    assert!(
        (strain / expected - 1.0).abs() < 1e-2,
        "failed at ε̄ᵖ = {strain}, expected {expected}"
    );
    for r in &rows[failed..] {
        assert_eq!(r.von_mises, 0.0);
        assert_eq!(r.axial_stress, 0.0);
    }
}

/// The bar of `bar-pull-apart` made of BCJ 4340 and pulled apart at 2 × 150 m/s in coupled
/// mode (trigger φ ≥ 0.05, failure at φ = 0.99), for 20 µs: the BCJ model runs inside the
/// solver (its back stress rotated with the points). The middle plane's damage reaches
/// failure under the high triaxiality of the tensile wave, the halves separate (fragments
/// with the body's mass to 1e-12), the momentum stays zero (1e-10 of Σ m |v|), and the energy
/// balance error, sampled every step, stays below 3 %, the bound for runs that fracture, in
/// which failing points give up their stress within a step (measured 1.3 %: a transient while
/// points fail, as in the J2 bar, 1.7 %; it is 0.19 % at the end).
#[test]
fn bcj_bar_breaks_in_the_solver() {
    let text = kcview::scenario::BUILT_IN
        .iter()
        .find(|(n, _)| *n == "bar-pull-apart")
        .expect("built in")
        .1;
    let start = text.find("[[material]]").expect("material");
    let end = text.find("[[condition]]").expect("condition");
    let text = format!(
        "{}[[material]]\nname = \"steel\"\nmodel = \"bcj\"\npreset = \"4340\"\n\n{}",
        &text[..start],
        &text[end..]
    )
    .replace("60.0", "150.0")
    .replace(
        "variable = \"plastic_strain\"\nthreshold = 0.01",
        "variable = \"damage\"\nthreshold = 0.05",
    )
    .replace(
        "failure = { variable = \"plastic_strain\", threshold = 0.05 }",
        "failure = { variable = \"damage\", threshold = 0.99 }",
    );
    let loaded =
        kcview::scenario::parse(&text, "bcj bar", "bcj-bar", &["method=\"coupled\"".into()])
            .unwrap_or_else(|e| panic!("{e}"));
    let (model, mut state) = loaded.build().unwrap_or_else(|e| panic!("{e}"));
    let mut worst_momentum: f64 = 0.0;
    let (outcome, balance) = common::run_to_end(&loaded, &model, &mut state, |s| {
        let (p, scale) = (0..model.points()).fold((kcview::Vec3::zeros(), 0.0), |(p, m), i| {
            (
                p + model.mass[i] * s.motion.v[i],
                m + model.mass[i] * s.motion.v[i].norm(),
            )
        });
        worst_momentum = worst_momentum.max(p.norm() / scale);
    });
    assert_eq!(outcome, kcview::run::Outcome::Completed);
    assert!(balance < 3e-2, "energy balance error {balance}");
    assert!(worst_momentum < 1e-10, "momentum {worst_momentum}");
    assert!(
        !state.conversion.events.is_empty(),
        "damage triggers conversion"
    );
    let Material::Bcj(_) = model.materials[0] else {
        panic!("not BCJ")
    };
    let damage = model.materials[0].variable("damage").expect("damage");
    let failed = (0..model.points())
        .filter(|&i| state.history_of(&model, i)[damage] >= 0.99)
        .count();
    assert!(failed > 0, "no point reached φ = 0.99");
    let fragments = state.fragments(&model);
    let last = model.points() - 1;
    assert_ne!(
        fragments.of_point[0], fragments.of_point[last],
        "the halves separate"
    );
    let mass: f64 = fragments.list.iter().map(|f| f.mass).sum();
    let body: f64 = model.mass.iter().sum();
    assert!((mass / body - 1.0).abs() < 1e-12);
}

fn kcc(case: &Case) -> kcview::material::Kcc {
    match &case.material {
        Material::Kcc(k) => (**k).clone(),
        _ => panic!("not KCC"),
    }
}

/// KCC, f′c = 45.4 MPa, unconfined compression (rate effects off): the peak is f′c ± 2 % at an
/// axial strain of 0.0018–0.003; δ = 1 there (± 0.02, one step's damage increment); after
/// it the stress falls monotonically (to 1e-9 of f′c per step) while δ rises, and more than
/// a quarter of the strength is gone by the case's end at 0.0029 (measured 30.6 MPa, δ =
/// 1.65). Further on the point snaps back (it can no longer hold zero lateral stress) and
/// the driver says so.
#[test]
fn kcc_unconfined_compression_peaks_at_fc_and_softens() {
    let c = case("kcc-unconfined-compression", &[]);
    let fc = 45.4e6;
    let rows = run(&c);
    let (k, peak) = rows
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.axial_stress.total_cmp(&b.1.axial_stress))
        .expect("rows");
    let strength = -peak.axial_stress;
    let strain = -peak.axial_strain;
    eprintln!("peak {:.4} MPa at strain {strain:.5}", strength / 1e6);
    assert!((strength / fc - 1.0).abs() < 0.02, "peak {strength}");
    assert!((0.0018..=0.003).contains(&strain), "peak strain {strain}");
    let delta = var(&c, peak, "damage");
    assert!((delta - 1.0).abs() < 0.02, "δ at the peak {delta}");
    for w in rows[k..].windows(2) {
        assert!(
            -w[1].axial_stress <= -w[0].axial_stress + 1e-9 * fc,
            "not monotone at strain {}",
            w[1].axial_strain
        );
        assert!(var(&c, &w[1], "damage") >= var(&c, &w[0], "damage"));
    }
    let last = rows.last().expect("rows");
    eprintln!(
        "end: {:.2} MPa, δ {:.3}",
        -last.axial_stress / 1e6,
        var(&c, last, "damage")
    );
    assert!(
        -last.axial_stress < 0.75 * fc,
        "softened to {}",
        last.axial_stress
    );
    assert!(var(&c, last, "damage") > 1.5);
    let further = case(
        "kcc-unconfined-compression",
        &["path.final_strain=0.004", "path.steps=800"],
    );
    let (_, error) = material_point::run(&further);
    assert!(
        matches!(error, Some(material_point::DriverError::SnapBack { .. })),
        "{error:?}"
    );
}

/// Unconfined tension peaks at f_t = 1.58 f′c^(2/3) psi (3.83 MPa) ± 5 %, with the damage in
/// tension only.
#[test]
fn kcc_unconfined_tension_peaks_at_ft() {
    let c = case("kcc-unconfined-tension", &[]);
    let ft = kcc(&c).tensile_strength;
    let rows = run(&c);
    let peak = material_point::peak(material_point::PathKind::UniaxialStress, &rows).expect("rows");
    eprintln!(
        "tension peak {:.4} MPa at strain {:.3e}",
        peak.axial_stress / 1e6,
        peak.axial_strain
    );
    assert!(
        (peak.axial_stress / ft - 1.0).abs() < 0.05,
        "{}",
        peak.axial_stress
    );
    let last = rows.last().expect("rows");
    assert!(var(&c, last, "tensile_damage") > 1.0);
    assert_eq!(var(&c, last, "compressive_damage"), 0.0);
}

/// Triaxial compression at 10, 50 and 100 MPa confinement: the peak deviatoric stress
/// |σ₁ − σ₃| lies on the maximum surface at the peak's pressure, ± 3 %, and the path goes on
/// past it (δ_c > 1 at an axial strain of 0.08); the damage is compressive only.
#[test]
fn kcc_triaxial_peaks_lie_on_the_maximum_surface() {
    for confinement in ["10e6", "50e6", "100e6"] {
        let c = case(
            "kcc-triaxial-50",
            &[
                &format!("path.confinement={confinement}"),
                "path.final_strain=0.08",
                "path.steps=4000",
            ],
        );
        let m = kcc(&c);
        let rows = run(&c);
        let peak = rows
            .iter()
            .max_by(|a, b| {
                let q = |r: &Row| r.lateral_stress - r.axial_stress;
                q(a).total_cmp(&q(b))
            })
            .expect("rows");
        let q = peak.lateral_stress - peak.axial_stress;
        let surface = m.max_surface_at(peak.pressure);
        eprintln!(
            "confinement {confinement}: peak q {:.2} MPa at p {:.2} MPa, σ₁ {:.2} MPa; maximum surface {:.2} MPa",
            q / 1e6,
            peak.pressure / 1e6,
            -peak.axial_stress / 1e6,
            surface / 1e6
        );
        assert!(
            (q / surface - 1.0).abs() < 0.03,
            "{confinement}: {q} against {surface}"
        );
        // Far past the peak the 10 MPa path is on the residual surface, δ towards 2.
        let last = rows.last().expect("rows");
        if confinement == "10e6" {
            let lambda = var(&c, last, "lambda");
            let residual = m.residual_surface_at(last.pressure);
            let q_end = last.lateral_stress - last.axial_stress;
            eprintln!(
                "10 MPa end: λ {lambda:.3e}, δ {:.3}, q {:.2} MPa, residual surface {:.2} MPa",
                var(&c, last, "damage"),
                q_end / 1e6,
                residual / 1e6
            );
            assert_eq!(m.eta_of(lambda), 0.0, "on the residual surface");
            assert!(var(&c, last, "damage") > 1.8);
            assert!(
                (q_end / residual - 1.0).abs() < 0.03,
                "{q_end} against {residual}"
            );
        }
        assert!(var(&c, rows.last().expect("rows"), "compressive_damage") > 1.0);
        assert_eq!(var(&c, rows.last().expect("rows"), "tensile_damage"), 0.0);
    }
}

/// b1 sets the post-peak slope in unconfined compression: a larger b1 grows the damage more
/// slowly under pressure, so the stress 1e-4 past the peak strain is higher (a gentler
/// softening, the direction of Figure 7 of Wu et al. (2013), where the softening flattens as
/// b1 rises), while the peak itself does not move (1 %). At a material point, with the
/// default η(λ) table (not scaled by an element size), the softening for b1 below about 1
/// is steeper than elastic unloading can follow: the stress drops to zero within a step
/// (measured for 0.40, 0.62 and 0.85; the values of Wu et al. were set for their elements'
/// sizes), so b1 = 1.0, 1.3, 1.6 and 2.0 are compared.
#[test]
fn kcc_b1_flattens_the_softening() {
    let mut peaks = Vec::new();
    let mut after = Vec::new();
    for b1 in ["1.0", "1.3", "1.6", "2.0"] {
        let c = case(
            "kcc-unconfined-compression",
            &[
                &format!("material.b1={b1}"),
                "path.final_strain=0.004",
                "path.steps=800",
            ],
        );
        // The path may end in a snap-back once the softening outruns elastic unloading.
        let (rows, error) = material_point::run(&c);
        assert!(
            error.is_none() || matches!(error, Some(material_point::DriverError::SnapBack { .. })),
            "{error:?}"
        );
        let peak = rows
            .iter()
            .min_by(|a, b| a.axial_stress.total_cmp(&b.axial_stress))
            .expect("rows");
        let target = peak.axial_strain - 1e-4;
        let later = rows
            .iter()
            .min_by(|a, b| {
                (a.axial_strain - target)
                    .abs()
                    .total_cmp(&(b.axial_strain - target).abs())
            })
            .expect("rows");
        peaks.push(-peak.axial_stress);
        after.push(-later.axial_stress);
    }
    eprintln!("b1 1.0, 1.3, 1.6, 2.0: peaks {peaks:?}, 1e-4 past the peak {after:?}");
    assert!(after.windows(2).all(|w| w[1] > w[0]), "{after:?}");
    for p in &peaks {
        assert!((p / peaks[0] - 1.0).abs() < 0.01, "{peaks:?}");
    }
}

/// The energy per unit volume a point dissipates after its peak on a uniaxial path run to zero
/// stress: the work ∫ σ dε from the peak to the end, plus the elastic energy σ²/2E the peak
/// held, less what the end holds (J/m³).
fn dissipated_after_the_peak(c: &Case, rows: &[Row]) -> f64 {
    let e = c.material.elastic().youngs_modulus;
    let sign = if rows.last().expect("rows").axial_strain < 0.0 {
        -1.0
    } else {
        1.0
    };
    let peak = (0..rows.len())
        .max_by(|&a, &b| (sign * rows[a].axial_stress).total_cmp(&(sign * rows[b].axial_stress)))
        .expect("rows");
    let work: f64 = rows[peak..]
        .windows(2)
        .map(|w| {
            0.5 * (w[0].axial_stress + w[1].axial_stress) * (w[1].axial_strain - w[0].axial_strain)
        })
        .sum();
    let end = rows.last().expect("rows").axial_stress;
    work + (rows[peak].axial_stress.powi(2) - end * end) / (2.0 * e)
}

/// The crack band of KCC (`docs/method.md#kcc`) at a material point: past its peak a point of
/// characteristic length h dissipates G/h per unit volume, so h times what it dissipates from
/// the peak to zero stress is the fracture energy at every h: G_f = 73 f′c^0.18 N/m (fib Model
/// Code 2010; 145.07 J/m² at 45.4 MPa) in unconfined tension at h = 5, 10 and 20 mm, G_c =
/// 8.8 √f′c N/mm (Nakamura & Higai 2001; 59.29 kJ/m²) in unconfined compression at 10, 25 and
/// 50 mm, each within 1 % (the trapezoidal rule over the driver's steps). Without the crack
/// band the point dissipates the law's own g in tension ([`Kcc::softening_energy`], the
/// integral along λ; 913 J/m³), within 2 %.
#[test]
fn kcc_crack_band_dissipates_the_fracture_energy_at_any_length() {
    let fc = 45.4e6;
    let cases = [
        (
            "kcc-unconfined-tension",
            "0.03",
            "20000",
            [5e-3, 10e-3, 20e-3],
            kcview::material::kcc::fracture_energy_of(fc),
        ),
        (
            "kcc-unconfined-compression",
            "0.3",
            "60000",
            [10e-3, 25e-3, 50e-3],
            kcview::material::kcc::compressive_fracture_energy_of(fc),
        ),
    ];
    for (name, strain, steps, lengths, energy) in cases {
        for h in lengths {
            let c = case(
                name,
                &[
                    "material.crack_band=true",
                    &format!("path.length={h}"),
                    &format!("path.final_strain={strain}"),
                    &format!("path.steps={steps}"),
                ],
            );
            // Near zero stress the lateral condition can no longer be met to the driver's
            // tolerance; the path may stop there, its energy all dissipated.
            let (rows, error) = material_point::run(&c);
            let end = rows.last().expect("rows").axial_stress;
            assert!(
                end.abs() < 1e-3 * fc,
                "{name} at h = {h}: {end} Pa left at the end ({error:?})"
            );
            let band = dissipated_after_the_peak(&c, &rows) * h;
            eprintln!("{name}, h = {h} m: h × dissipation {band:.2} J/m² against {energy:.2}");
            assert!(
                (band / energy - 1.0).abs() < 0.01,
                "{name} at h = {h}: {band} against {energy}"
            );
        }
    }
    let c = case(
        "kcc-unconfined-tension",
        &["path.final_strain=0.03", "path.steps=20000"],
    );
    let rows = run(&c);
    let own = kcc(&c).softening_energy(true).expect("the softening ends")[0];
    let dissipated = dissipated_after_the_peak(&c, &rows);
    eprintln!("tension without the crack band: {dissipated:.1} J/m³ against the law's {own:.1}");
    assert!(
        (dissipated / own - 1.0).abs() < 0.02,
        "{dissipated} against {own}"
    );
}

/// KCC results do not depend on the step size: 200 against 2000 steps to an axial strain of
/// 0.0029 in unconfined compression give the same peak stress and peak strain, and the same
/// stress at an axial strain of 0.0024 (5e-4 past the peak), within 1 %.
#[test]
fn kcc_results_do_not_depend_on_the_step_size() {
    let measure = |steps: &str| {
        let c = case(
            "kcc-unconfined-compression",
            &[&format!("path.steps={steps}")],
        );
        let rows = run(&c);
        // The peak: the vertex of the parabola through the lowest stress row and its
        // neighbours (the rows alone resolve it only to a step, 5e-5 with 200 steps).
        let k = (1..rows.len() - 1)
            .min_by(|&a, &b| rows[a].axial_stress.total_cmp(&rows[b].axial_stress))
            .expect("rows");
        let (e, s) = (
            [-1, 0, 1].map(|d: i64| rows[(k as i64 + d) as usize].axial_strain),
            [-1, 0, 1].map(|d: i64| rows[(k as i64 + d) as usize].axial_stress),
        );
        // Newton form s(e) = s₀ + d₁ (e − e₀) + c (e − e₀)(e − e₁); its vertex.
        let (d1, d2) = ((s[1] - s[0]) / (e[1] - e[0]), (s[2] - s[1]) / (e[2] - e[1]));
        let c = (d2 - d1) / (e[2] - e[0]);
        assert!(c > 0.0, "the lowest stress is a minimum");
        let vertex = 0.5 * (e[0] + e[1]) - d1 / (2.0 * c);
        let peak_stress = s[0] + d1 * (vertex - e[0]) + c * (vertex - e[0]) * (vertex - e[1]);
        // Linear interpolation of the stress at a strain.
        let at = |strain: f64| {
            let k = rows
                .windows(2)
                .position(|w| w[1].axial_strain <= strain)
                .expect("reached");
            let (a, b) = (&rows[k], &rows[k + 1]);
            let t = (strain - a.axial_strain) / (b.axial_strain - a.axial_strain);
            a.axial_stress + t * (b.axial_stress - a.axial_stress)
        };
        [peak_stress, vertex, at(-2.4e-3)]
    };
    let (coarse, fine) = (measure("200"), measure("2000"));
    eprintln!("200 steps {coarse:?}, 2000 steps {fine:?}");
    for (name, (a, b)) in ["peak stress", "peak strain", "stress at 2.4e-3"]
        .iter()
        .zip(coarse.iter().zip(&fine))
    {
        assert!((a / b - 1.0).abs() < 1e-2, "{name}: {a} against {b}");
    }
}

/// A KCC concrete bar (10 × 10 × 100 mm quarter, 45.4 MPa) hits a rigid wall at 30 m/s:
/// the model runs inside the solver for 100 µs, its equation of state and damage with it:
/// the run completes with an energy balance error below 1 %, the struck end is damaged
/// past the peak (δ > 1), and the bar has given up most of its kinetic energy. The
/// recording (coloured by damage) holds δ, δ_t, δ_c and λ per point, and its last frame's δ
/// is the solver's.
#[test]
fn kcc_bar_on_a_wall_in_the_solver() {
    let text = r#"
end_time = 100e-6
[output]
interval = 5e-6
color = "damage"
[mesh]
type = "block"
size = [0.01, 0.01, 0.1]
divisions = [4, 4, 40]
material = "concrete"
[[material]]
name = "concrete"
model = "kcc"
density = 2300.0
compressive_strength = 45.4e6
[[condition]]
type = "initial-velocity"
velocity = [0.0, 0.0, -30.0]
[[condition]]
type = "symmetry"
axis = "x"
at = 0.0
[[condition]]
type = "symmetry"
axis = "y"
at = 0.0
[[condition]]
type = "rigid-wall"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
"#;
    let loaded = kcview::scenario::parse(text, "concrete bar", "concrete-bar", &[])
        .unwrap_or_else(|e| panic!("{e}"));
    let (model, mut state) = loaded.build().unwrap_or_else(|e| panic!("{e}"));
    let kinetic = |s: &kcview::solver::State| -> f64 {
        (0..model.points())
            .map(|i| 0.5 * model.mass[i] * s.motion.v[i].norm_squared())
            .sum()
    };
    let initial = kinetic(&state);
    let (outcome, balance) = common::run_to_end(&loaded, &model, &mut state, |_| {});
    assert_eq!(outcome, kcview::run::Outcome::Completed);
    assert!(balance < 1e-2, "energy balance error {balance}");
    let damage = model.materials[0].variable("damage").expect("damage");
    let struck = (0..model.points())
        .filter(|&i| model.mesh.nodes[i].z < 1e-9)
        .map(|i| state.history_of(&model, i)[damage])
        .fold(0.0, f64::max);
    assert!(struck > 1.0, "struck end δ = {struck}");
    assert!(kinetic(&state) < 0.5 * initial);
    let dir = tempfile::tempdir().expect("temporary folder");
    let path = dir.path().join("concrete.rrd");
    let summary = common::record_to(&loaded, &path);
    assert_eq!(summary.outcome, kcview::run::Outcome::Completed);
    let back = kcview::record::read_rrd(&path).expect("read back");
    let last = back.frames.last().expect("frames");
    for field in ["damage", "tensile_damage", "compressive_damage", "lambda"] {
        assert!(
            last.fields.contains_key(field),
            "{field}: {:?}",
            last.fields.keys()
        );
    }
    for (i, recorded) in last.fields["damage"].iter().enumerate() {
        assert_eq!(
            *recorded,
            state.history_of(&model, i)[damage] as f32,
            "point {i}"
        );
    }
}

/// The driver's paths on an elastic point (E = 200 GPa, ν = 0.3), small strains: uniaxial
/// stress gives σ = E ε with lateral strain −ν ε and no lateral stress; uniaxial strain gives
/// σ_xx = (λ + 2μ) ε, σ_yy = λ ε; simple shear σ_xy = μ γ; a triaxial path reaches its
/// confinement hydrostatically and keeps it laterally (1e-6 relative: the strains are
/// logarithmic, so the hypoelastic stress departs from the small-strain value at second
/// order, ε² ≈ 1e-8 here).
#[test]
fn driver_paths_on_an_elastic_point() {
    let (e, nu) = (200e9, 0.3);
    let (lambda, mu) = (
        e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)),
        e / (2.0 * (1.0 + nu)),
    );
    let strain = 1e-4;
    let text = |kind: &str, extra: &str| {
        format!(
            "[material]\nmodel = \"elastic\"\nname = \"steel\"\ndensity = 7850.0\nyoungs_modulus = {e:e}\npoisson_ratio = {nu}\n[path]\nkind = \"{kind}\"\nstrain_rate = 1.0\nfinal_strain = {strain:e}\nsteps = 20\n{extra}"
        )
    };
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-6 * b.abs();
    let run_text = |t: String| {
        let c = material_point::parse(&t, "elastic point", "elastic", &[])
            .unwrap_or_else(|e| panic!("{e}"));
        let rows = run(&c);
        rows.last().expect("rows").clone()
    };
    let r = run_text(text("uniaxial-stress", ""));
    assert!(close(r.axial_stress, e * strain), "{}", r.axial_stress);
    assert!(
        close(r.lateral_strain, -nu * strain),
        "{}",
        r.lateral_strain
    );
    assert!(r.lateral_stress.abs() <= 1e-9 * r.axial_stress);
    let r = run_text(text("uniaxial-strain", ""));
    assert!(close(r.axial_stress, (lambda + 2.0 * mu) * strain));
    assert!(close(r.lateral_stress, lambda * strain));
    let r = run_text(text("simple-shear", ""));
    assert!(close(r.shear_stress, mu * strain), "{}", r.shear_stress);
    let r = run_text(text(
        "triaxial",
        "direction = \"compression\"\nconfinement = 20e6\n",
    ));
    assert!(close(r.lateral_stress, -20e6), "{}", r.lateral_stress);
    assert!(
        close(r.axial_stress - r.lateral_stress, -e * strain),
        "{}",
        r.axial_stress
    );
}

/// `compressive_crack_band = false` regularizes tension alone: in unconfined compression the
/// point follows the law without the crack band bit for bit (k = 1), while in unconfined
/// tension the crack band still stretches the softening (more strain at half the peak).
#[test]
fn kcc_crack_band_in_tension_alone_leaves_compression_to_the_law() {
    let sets = [
        "material.crack_band=true",
        "material.compressive_crack_band=false",
        "path.length=0.01",
    ];
    let plain = run(&case("kcc-unconfined-compression", &[]));
    let tension_only = run(&case("kcc-unconfined-compression", &sets));
    assert_eq!(plain.len(), tension_only.len());
    for (a, b) in plain.iter().zip(&tension_only) {
        assert_eq!(
            a.axial_stress.to_bits(),
            b.axial_stress.to_bits(),
            "{}",
            a.time
        );
    }
    let strain_at_half = |rows: &[Row]| {
        let peak = rows.iter().map(|r| r.axial_stress).fold(0.0, f64::max);
        let top = rows
            .iter()
            .position(|r| r.axial_stress == peak)
            .expect("a peak");
        rows[top..]
            .iter()
            .find(|r| r.axial_stress < 0.5 * peak)
            .map_or(f64::INFINITY, |r| r.axial_strain)
    };
    let plain = run(&case("kcc-unconfined-tension", &[]));
    let tension_only = run(&case("kcc-unconfined-tension", &sets));
    let (law, band) = (strain_at_half(&plain), strain_at_half(&tension_only));
    assert!(
        band > 2.0 * law,
        "strain at half the peak: {band} against the law's {law}"
    );
}

/// The issue's 1-D softening bar (`docs/decisions.md#crack-band`): a 200 mm bar of 45.4 MPa
/// concrete with the crack band (rate effects off), cube elements of h = 20, 10 and 5 mm
/// (1 × 1 × 200/h), both ends pulled at 0.005 m/s after a 2 ms ramp, the two layers of
/// points at mid-length 10 % weaker in tension (with the crack band of their own strength).
/// Once it has separated, the energy it has
/// dissipated (stress, stabilization and viscous work: the external work less the kinetic
/// energy) per unit cross-section should be the same at the three resolutions within 5 %,
/// and G_f within 5 % (measured: 150.3, 144.4 and 140.8 J/m² against G_f = 145.1 J/m²; the law
/// is evaluated at the sub-cells, so one element's octants carry the crack).
#[test]
fn softening_bar_dissipates_the_same_energy_at_three_resolutions() {
    let mut energies = Vec::new();
    for h in [0.02, 0.01, 0.005] {
        let n = (0.2 / h) as usize;
        let text = format!(
            r#"
end_time = 20e-3
[output]
interval = 1e-3
color = "damage"
[mesh]
type = "block"
size = [{h}, {h}, 0.2]
divisions = [1, 1, {n}]
material = "concrete"
[[material]]
name = "concrete"
model = "kcc"
density = 2400.0
compressive_strength = 45.4e6
rate_effects = false
crack_band = true
[[condition]]
type = "velocity"
nodes = {{ plane = "z", at = 0.0 }}
velocity = {{ z = -0.005 }}
curve = [[0.0, 0.0], [2e-3, 1.0], [1.0, 1.0]]
[[condition]]
type = "velocity"
nodes = {{ plane = "z", at = 0.2 }}
velocity = {{ z = 0.005 }}
curve = [[0.0, 0.0], [2e-3, 1.0], [1.0, 1.0]]
"#
        );
        let loaded = kcview::scenario::parse(&text, "softening bar", "softening-bar", &[])
            .unwrap_or_else(|e| panic!("{e}"));
        let (mut model, mut state) = loaded.build().unwrap_or_else(|e| panic!("{e}"));
        let mut weak = model.materials[0].clone();
        if let Material::Kcc(k) = &mut weak {
            k.tensile_strength *= 0.9;
            // The weak layers' own regularization: the law's energies g₀, g₁ at their f_t.
            let band = k.crack_band.clone().expect("the crack band");
            k.crack_band = kcview::material::kcc::CrackBand::of(k, band.tension, band.compression);
        }
        model.materials.push(weak);
        for i in 0..model.points() {
            let z = model.mesh.nodes[i].z;
            if (0.1 - 1e-9..0.1 + h + 1e-9).contains(&z) {
                model.point_material[i] = 1;
            }
        }
        let (outcome, balance) = common::run_to_end(&loaded, &model, &mut state, |_| {});
        assert_eq!(outcome, kcview::run::Outcome::Completed);
        let e = state.energies(&model);
        let dissipated = (e.internal + e.stabilization + e.viscous) / (h * h);
        let g = kcview::material::kcc::fracture_energy_of(45.4e6);
        eprintln!(
            "h = {h} m: {dissipated:.1} J/m² dissipated (G_f = {g:.1} J/m²), energy error {balance:.1e}"
        );
        energies.push(dissipated);
    }
    let mean = energies.iter().sum::<f64>() / energies.len() as f64;
    let g = kcview::material::kcc::fracture_energy_of(45.4e6);
    for e in &energies {
        assert!((e / mean - 1.0).abs() < 0.05, "{energies:?}");
        assert!((e / g - 1.0).abs() < 0.05, "{energies:?} against G_f = {g}");
    }
}
