//! Scenario files (TOML): [`load`] finds a built-in scenario or reads a file, applies `--set`
//! overrides (`document.rs`), deserializes it into the `schema.rs` types and checks what the
//! schema alone cannot (`validate.rs`); [`Loaded::build`] then makes the
//! [`Model`](crate::solver::Model) and the initial [`State`](crate::solver::State)
//! (`build.rs`). Materials have their own sections (`materials.rs`).
//!
//! Every table refuses unknown fields. Every error names the file, the field and the reason.
//! The built-in scenarios (the files in `scenarios/`) are embedded in the binary.

use std::path::Path;

mod build;
mod document;
mod materials;
mod schema;
mod validate;

use document::read_file;
pub use document::UNSET;
pub(crate) use document::{find_document, invalid, read_document};
pub use materials::{BcjPreset, BcjSection, MaterialSection};
pub use schema::*;
pub(crate) use validate::{non_negative, positive};
pub use validate::{validate, MAX_POINTS};

use crate::solver::Failure;

/// The built-in scenarios: (name, TOML text).
pub const BUILT_IN: &[(&str, &str)] = &[
    (
        "bar-pull-apart",
        include_str!("../../scenarios/bar-pull-apart.toml"),
    ),
    (
        "concrete-cylinder",
        include_str!("../../scenarios/concrete-cylinder.toml"),
    ),
    (
        "elastic-bar",
        include_str!("../../scenarios/elastic-bar.toml"),
    ),
    (
        "kalthoff-winkler",
        include_str!("../../scenarios/kalthoff-winkler.toml"),
    ),
    (
        "plate-punch",
        include_str!("../../scenarios/plate-punch.toml"),
    ),
    ("rod-punch", include_str!("../../scenarios/rod-punch.toml")),
    (
        "slab-perforation",
        include_str!("../../scenarios/slab-perforation.toml"),
    ),
    (
        "taylor-bar",
        include_str!("../../scenarios/taylor-bar.toml"),
    ),
    (
        "taylor-bar-600",
        include_str!("../../scenarios/taylor-bar-600.toml"),
    ),
    (
        "w14-column-blast",
        include_str!("../../scenarios/w14-column-blast.toml"),
    ),
];

/// Why a scenario could not be used.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("{file}: cannot read the file: {reason}")]
    Read {
        /// The file.
        file: String,
        /// The reason.
        reason: String,
    },
    /// Neither a built-in document nor a file.
    #[error("'{name}' is neither a {what} ({known}) nor a file")]
    Unknown {
        /// What was asked for.
        name: String,
        /// The kind of built-in document ("built-in scenario").
        what: String,
        /// The built-in names.
        known: String,
    },
    /// A field is missing, unknown or has a bad value.
    #[error("{file}: {field}: {reason}")]
    Invalid {
        /// The file (and the overrides, if any).
        file: String,
        /// The field path, e.g. `material[0].density`.
        field: String,
        /// The reason.
        reason: String,
    },
}

/// A scenario ready to build: its parsed form, the effective TOML text (overrides applied)
/// and where it came from.
#[derive(Clone, Debug)]
pub struct Loaded {
    /// The parsed, validated scenario.
    pub scenario: Scenario,
    /// Its name.
    pub name: String,
    /// The effective scenario as TOML (recorded with the run).
    pub text: String,
    /// Where it came from, for messages.
    pub source: String,
    /// The mesh file's contents, for `mesh.type = "file"`.
    pub mesh_file: Option<std::sync::Arc<crate::keyword::FileMesh>>,
    /// What the reading noticed and went past (keywords of a mesh file it does not read).
    pub warnings: Vec<String>,
}

/// Finds a built-in scenario by name or reads a file, applies `overrides` ("key.path=value")
/// and validates the result.
pub fn load(name_or_file: &str, overrides: &[String]) -> Result<Loaded, ScenarioError> {
    let (text, source, name) = find_document(name_or_file, BUILT_IN, "built-in scenario")?;
    let path = Path::new(name_or_file);
    let folder = if path.is_file() {
        path.parent().unwrap_or(Path::new(""))
    } else {
        Path::new("")
    };
    parse_in(&text, &source, &name, overrides, folder)
}

/// Reads and validates a scenario file.
pub fn load_file(path: &Path, overrides: &[String]) -> Result<Loaded, ScenarioError> {
    let (text, source, name) = read_file(path)?;
    parse_in(
        &text,
        &source,
        &name,
        overrides,
        path.parent().unwrap_or(Path::new("")),
    )
}
/// Parses, overrides and validates scenario text; `source` names it in messages.
pub fn parse(
    text: &str,
    source: &str,
    default_name: &str,
    overrides: &[String],
) -> Result<Loaded, ScenarioError> {
    parse_in(text, source, default_name, overrides, Path::new(""))
}

/// [`parse`] for a scenario whose mesh file paths are relative to `folder`.
pub fn parse_in(
    text: &str,
    source: &str,
    default_name: &str,
    overrides: &[String],
    folder: &Path,
) -> Result<Loaded, ScenarioError> {
    let (scenario, text, source) = read_document::<Scenario>(text, source, overrides)?;
    validate(&scenario, &source)?;
    let name = scenario
        .name
        .clone()
        .unwrap_or_else(|| default_name.to_string());
    let (mesh_file, warnings) = match &scenario.mesh {
        MeshSection::File {
            path,
            scale,
            format,
            ..
        } => {
            let file = folder.join(path);
            let read = match format.or_else(|| MeshFormat::of_path(path)) {
                Some(MeshFormat::Gmsh) => crate::gmsh::read(&file, *scale),
                _ => crate::keyword::read(&file, *scale),
            }
            .map_err(|e| invalid(&source, "mesh.path", &e.to_string()))?;
            let mut warnings = Vec::new();
            if !read.skipped.is_empty() {
                warnings.push(format!(
                    "{}: keywords not read (skipped): {}",
                    file.display(),
                    read.skipped.iter().cloned().collect::<Vec<_>>().join(", ")
                ));
            }
            if read.unused_nodes > 0 {
                warnings.push(format!(
                    "{}: {} nodes no element uses are left out",
                    file.display(),
                    read.unused_nodes
                ));
            }
            (Some(std::sync::Arc::new(read)), warnings)
        }
        _ => (None, Vec::new()),
    };
    Ok(Loaded {
        scenario,
        name,
        text,
        source,
        mesh_file,
        warnings,
    })
}

/// Why a model could not be built.
#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    /// The scenario does not describe a usable model.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The initial state is already numerically broken.
    #[error("the initial state fails: {0}")]
    Failure(#[from] Failure),
}
