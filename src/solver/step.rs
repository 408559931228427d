//! [`step`]: one central-difference step, as the phases listed in the [module docs](super).

use rayon::prelude::*;

use super::evolve::evolve;
use super::forces::compute_forces;
use super::time_step::stable_time_step;
use super::{fixed_sum, Failure, Model, State};
use crate::Vec3;

/// Advances the state by one step: the phases of the [module docs](super), in order.
pub fn step(model: &Model, state: &mut State) -> Result<(), Failure> {
    let dt = state.clock.dt;
    let dt_avg = 0.5 * (state.clock.dt_prev + dt);
    // 1. Velocities to the half step.
    let v_old = update_velocities(model, state, dt_avg);
    // 2. Kinematic conditions, contact and the work of the loads.
    let mut external_work = 0.0;
    let mut contact_work = 0.0;
    apply_kinematic(model, state, &v_old, dt_avg, &mut external_work);
    contact_walls(model, state, &v_old, dt_avg, &mut contact_work);
    let pushed = debris_contact(model, state).then(|| state.motion.v.clone());
    contact_projectiles(model, state, &v_old, &mut contact_work);
    if let Some(before_projectiles) = pushed {
        contact_debris(model, state, &v_old, &before_projectiles, &mut contact_work);
    }
    load_work(model, state, &v_old, dt_avg, &mut external_work);
    state.energy.external_work += external_work;
    state.energy.contact -= contact_work;
    // 3. Positions to the next step.
    update_positions(state);
    // 4. Triggers, conversion and fracture; the RK coefficients follow the nodal motion.
    if evolve(model, state)? {
        state.sync_coefficients(model)?;
    } else {
        advance_coefficients(state)?;
    }
    if let Some(c) = &mut state.approximation.coefficients {
        c.total_iterations += c.iterations.velocity as u64;
    }
    // 5. Stresses and forces.
    compute_forces(model, state, dt)?;
    // 6. The next time step.
    next_time_step(model, state)
}

/// v^{n+½} = v^{n−½} + Δt^n M⁻¹ f^n; returns v^{n−½}.
fn update_velocities(model: &Model, state: &mut State, dt_avg: f64) -> Vec<Vec3> {
    let motion = &mut state.motion;
    let v_old = std::mem::take(&mut motion.v);
    motion.v = v_old
        .par_iter()
        .zip(motion.force.par_iter())
        .zip(model.mass.par_iter())
        .map(|((v, f), m)| v + f * (dt_avg / m))
        .collect();
    v_old
}

/// The kinematic conditions at t^{n+½} overwrite the components they prescribe; their
/// impulses' work goes to `work` and each condition's reaction Σ m Δv / Δt^n is kept.
fn apply_kinematic(model: &Model, state: &mut State, v_old: &[Vec3], dt_avg: f64, work: &mut f64) {
    let t_half = state.clock.time + 0.5 * state.clock.dt;
    for (k, condition) in model.conditions.kinematic.iter().enumerate() {
        let impulses = condition.apply(
            t_half,
            &mut state.motion.v,
            &model.mass,
            Some((v_old, &mut *work)),
        );
        state.contact.reactions[k] = impulses / dt_avg;
    }
}

/// Rigid walls remove the normal velocity that would carry a node through them.
fn contact_walls(model: &Model, state: &mut State, v_old: &[Vec3], dt_avg: f64, work: &mut f64) {
    let dt = state.clock.dt;
    let motion = &mut state.motion;
    state.contact.wall_forces.clear();
    for wall in &model.conditions.walls {
        let impulse = wall.enforce(&motion.x, &mut motion.v, v_old, &model.mass, dt, work);
        state.contact.wall_forces.push(impulse / dt_avg);
    }
}

/// Rigid projectiles move the nodes that would end the step inside them onto their surface,
/// and the nodes' axial impulses slow them down.
fn contact_projectiles(model: &Model, state: &mut State, v_old: &[Vec3], work: &mut f64) {
    let dt = state.clock.dt;
    let motion = &mut state.motion;
    for (projectile, moving) in model
        .conditions
        .projectiles
        .iter()
        .zip(state.contact.projectiles.iter_mut())
    {
        projectile.enforce(
            moving,
            &motion.x,
            &mut motion.v,
            v_old,
            &model.mass,
            &model.constrained,
            dt,
            work,
        );
    }
}

/// The work of the loads over the step, with the final half-step velocities.
fn load_work(model: &Model, state: &State, v_old: &[Vec3], dt_avg: f64, work: &mut f64) {
    if model.conditions.pressures.is_empty() {
        return;
    }
    let motion = &state.motion;
    for i in 0..motion.v.len() {
        *work += dt_avg * motion.external[i].dot(&(0.5 * (v_old[i] + motion.v[i])));
    }
}

/// x^{n+1} = x^n + Δt^{n+½} v^{n+½}, and the clock.
fn update_positions(state: &mut State) {
    let dt = state.clock.dt;
    let motion = &mut state.motion;
    motion
        .x
        .par_iter_mut()
        .zip(motion.v.par_iter())
        .for_each(|(x, v)| *x += dt * v);
    state.clock.time += dt;
    state.clock.step += 1;
}

/// Without a change of the approximation, the RK coefficients follow the nodal motion:
/// dᵥ = Λ⁻¹ v, dₓ += Δt dᵥ (nothing to do without RK points).
fn advance_coefficients(state: &mut State) -> Result<(), Failure> {
    let approximation = &mut state.approximation;
    let (Some(rk), Some(c)) = (
        approximation.stencils.as_ref().and_then(|s| s.rk.as_ref()),
        &mut approximation.coefficients,
    ) else {
        return Ok(());
    };
    let time = state.clock.time;
    c.iterations.velocity = rk
        .map
        .solve(&state.motion.v, &mut c.v)
        .map_err(|error| Failure::Transform { time, error })?;
    let dt = state.clock.dt;
    c.x.par_iter_mut()
        .zip(c.v.par_iter())
        .for_each(|(x, v)| *x += dt * v);
    Ok(())
}

/// The stable step of the new state, or a collapse below the limit; Δt^{n−½} takes this step.
/// Where nothing limits it (every element dead and every point free debris, so the motion is
/// ballistic), the step stays as it was.
fn next_time_step(model: &Model, state: &mut State) -> Result<(), Failure> {
    let (dt_new, limiter) = stable_time_step(model, state)?;
    let clock = &mut state.clock;
    let (dt_new, limiter) = if dt_new.is_finite() {
        (dt_new, limiter)
    } else {
        (clock.dt, clock.limiter)
    };
    let limit = model.controls.min_time_step_ratio * clock.dt_first;
    if dt_new < limit {
        return Err(Failure::TimeStepCollapse {
            limiter,
            time: clock.time,
            dt: dt_new,
            limit,
        });
    }
    clock.dt_prev = clock.dt;
    clock.dt = dt_new;
    clock.limiter = limiter;
    if dt_new < clock.dt_smallest.0 {
        clock.dt_smallest = (dt_new, clock.time);
    }
    Ok(())
}

/// Whether free debris collides ([`crate::debris`]) in this run, and some point is free.
fn debris_contact(model: &Model, state: &State) -> bool {
    model.fracture.as_ref().is_some_and(|f| f.debris_contact)
        && state
            .fracture
            .as_ref()
            .is_some_and(|f| f.eroded.iter().any(|&e| e))
}

/// Free debris stops approaching the points it touches ([`crate::debris`]). Its impulses J do
/// the work Σ J · ½(v^{n−½} + v^{n+½}) with the final v^{n+½}, added to `work`. The rigid
/// projectiles took the work of their pushes P (from `before_projectiles` to the velocities
/// these impulses start from) against the velocities before J, so the cross term ½ P · J / m
/// is added here too: each contact's work is then taken against the final v^{n+½}.
fn contact_debris(
    model: &Model,
    state: &mut State,
    v_old: &[Vec3],
    before_projectiles: &[Vec3],
    work: &mut f64,
) {
    let Some(fracture) = &state.fracture else {
        return;
    };
    let points = crate::debris::Points {
        x: &state.motion.x,
        mass: &model.mass,
        spacing: &model.point_length,
        free: &fracture.eroded,
        constrained: &model.constrained,
        symmetry: &model.symmetry,
    };
    let pairs = crate::debris::touching(&points);
    let v = &mut state.motion.v;
    let impulse = crate::debris::collide(&points, &pairs, v);
    let mass = &model.mass;
    *work += fixed_sum(v.len(), |i| {
        let p = impulse[i];
        let pushed = v[i] - p / mass[i] - before_projectiles[i];
        p.dot(&(0.5 * (v_old[i] + v[i]))) + 0.5 * pushed.dot(&p)
    });
}
