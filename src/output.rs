//! What leaves the solver for the recording: per-point fields by name.

use crate::material;
use crate::solver::{Model, State};

/// The per-point fields of a frame, in recording order.
///
/// - `R`: coupling field (0 = FE, 1 = RK)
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
    "plastic_strain",
    "temperature",
    "pressure",
    "von_mises",
    "speed",
    "volume_ratio",
    "support_radius",
    "rk_neighbours",
];

/// The value of field `name` (one of [`FIELDS`]) at every point, as f32 for the viewer.
pub fn point_field(model: &Model, state: &State, name: &str) -> Vec<f32> {
    let n = model.points();
    (0..n)
        .map(|i| {
            let v = match name {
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
                    .rk
                    .as_ref()
                    .map_or(0.0, |rk| f64::from(rk.neighbours[i])),
                _ => f64::NAN,
            };
            v as f32
        })
        .collect()
}
