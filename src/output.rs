//! What leaves the solver for the recording: per-point fields by name.

use crate::material;
use crate::solver::{Model, State};

/// The per-point fields of a frame, in recording order.
///
/// - `R`: coupling field (0 = FE, 1 = RK)
/// - `fragment`: the id of the point's fragment (its smallest point index,
///   [`crate::fracture`])
/// - `failure`: 0 intact, 1 failed, 2 eroded
/// - `plastic_strain`: effective plastic strain ε̄ᵖ (0 for materials without it)
/// - `temperature`: temperature (K; the initial temperature for materials without heating)
/// - `pressure`: p = −tr σ / 3 (Pa, positive in compression)
/// - `von_mises`: equivalent stress (Pa)
/// - `speed`: |v| (m/s)
/// - `volume_ratio`: J = det F
/// - `support_radius`: the largest semi-axis of the point's RK kernel support (m; 0 for FE
///   points)
/// - `rk_neighbours`: the number of nodes whose RK kernel covers the point (0 for FE points)
pub const FIELDS: &[&str] = &[
    "R",
    "fragment",
    "failure",
    "plastic_strain",
    "temperature",
    "pressure",
    "von_mises",
    "speed",
    "volume_ratio",
    "support_radius",
    "rk_neighbours",
];

/// Fields drawn by category rather than by value.
pub const CATEGORICAL_FIELDS: &[&str] = &["fragment"];

/// The value of field `name` (one of [`FIELDS`]) at every point, as f32 for the viewer;
/// `fragment_of` is the fragment id of every point ([`State::fragments`]).
pub fn point_field(model: &Model, state: &State, fragment_of: &[usize], name: &str) -> Vec<f32> {
    let n = model.points();
    (0..n)
        .map(|i| {
            let v = match name {
                "fragment" => fragment_of[i] as f64,
                "failure" => state.links.as_ref().map_or(0.0, |l| {
                    if l.eroded[i] {
                        2.0
                    } else {
                        f64::from(u8::from(l.failed[i]))
                    }
                }),
                "R" => state.coupling[i],
                "plastic_strain" => state.variable(model, i, "plastic_strain").unwrap_or(0.0),
                "temperature" => state
                    .variable(model, i, "temperature")
                    .unwrap_or(model.initial_temperature),
                "pressure" => material::pressure(&state.stress[i]),
                "von_mises" => material::von_mises(&state.stress[i]),
                "speed" => state.v[i].norm(),
                "volume_ratio" => state.points[i].def_grad.determinant(),
                "support_radius" => match &model.rk {
                    Some(rk) if state.coupling[i] > 0.0 => rk.support[i].radius,
                    _ => 0.0,
                },
                "rk_neighbours" => state
                    .stencils
                    .as_ref()
                    .and_then(|s| s.rk.as_ref())
                    .map_or(0.0, |rk| f64::from(rk.neighbours[i])),
                _ => f64::NAN,
            };
            v as f32
        })
        .collect()
}
