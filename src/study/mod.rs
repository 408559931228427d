//! Studies: a series of runs that answers one question, written as a CSV table and a PNG
//! chart (`kcview study …`), one file a study: the Taylor bar's speed against accuracy
//! (`taylor.rs`), the concrete cylinder's stress–strain curves (`cylinder.rs`), the
//! Kalthoff–Winkler crack angle (`kalthoff.rs`), the slab's residual velocity and ballistic
//! limit (`slab.rs`), where each method completes or fails on the slab (`stability.rs`), and
//! coupled against RK on the W14 column (`fracture.rs`). Each run's line, as the command
//! prints it, is its type's `Display`.

use std::path::Path;

use crate::chart::ChartError;
use crate::run::RunError;
use crate::scenario::{self, ScenarioError};

mod cylinder;
mod fracture;
mod kalthoff;
mod slab;
mod stability;
mod taylor;

pub use cylinder::*;
pub use fracture::*;
pub use kalthoff::*;
pub use slab::*;
pub use stability::*;
pub use taylor::*;

/// Why a study could not be made.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// A run's scenario is not valid (an override, say).
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// A run could not start.
    #[error(transparent)]
    Run(#[from] RunError),
    /// The chart could not be drawn.
    #[error(transparent)]
    Chart(#[from] ChartError),
    /// The table could not be written.
    #[error("cannot write {path}: {source}")]
    Write {
        /// The file.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The cylinder's scenario lost its platen, its base or its concrete (an override, say).
    #[error("concrete-cylinder: the cylinder study needs a kcc material, a `velocity` condition prescribing a z velocity other than 0 (the platen) and a `fixed` condition on all three components (the base)")]
    Supports,
    /// An override of a setting the study makes itself.
    #[error("--set {key}: the study sets this itself ({set})")]
    Override {
        /// The overridden key.
        key: String,
        /// The keys the study sets.
        set: String,
    },
    /// The slab scene lost its projectile (an override, say).
    #[error("slab-perforation: the sweep needs a rigid-projectile condition")]
    Projectile,
    /// A resolution the study cannot use.
    #[error("resolution {0}: a study needs at least 2 elements across the radius")]
    Resolution(usize),
}

/// Loads the built-in `name` with the study's own settings `own` and then the user's
/// `overrides`, which may not change what the study sets (its labels would be wrong).
fn load_with(
    own: &mut Vec<String>,
    overrides: &[String],
    name: &str,
) -> Result<scenario::Loaded, StudyError> {
    let key = |o: &str| o.split('=').next().unwrap_or("").trim().to_string();
    let taken: Vec<String> = own.iter().map(|o| key(o)).collect();
    if let Some(o) = overrides.iter().find(|o| taken.contains(&key(o))) {
        return Err(StudyError::Override {
            key: key(o),
            set: taken.join(", "),
        });
    }
    own.extend_from_slice(overrides);
    Ok(scenario::load(name, own)?)
}

/// Writes `text` to `path`.
pub fn write(path: &Path, text: &str) -> Result<(), StudyError> {
    std::fs::write(path, text).map_err(|source| StudyError::Write {
        path: path.display().to_string(),
        source,
    })
}
