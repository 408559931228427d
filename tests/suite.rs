//! kcview's integration tests, one module per file beside this one, built as one test binary
//! (`[[test]] suite` in Cargo.toml): one link instead of one per file, and libtest spreads all
//! the tests over the cores at once instead of running the files one after another.
//! `cargo test --release --test suite stability::` runs one file's tests.

#[path = "common/mod.rs"]
mod common;

#[path = "cli.rs"]
mod cli;
#[path = "conditions.rs"]
mod conditions;
#[path = "export.rs"]
mod export;
#[path = "fracture.rs"]
mod fracture;
#[path = "materials.rs"]
mod materials;
#[path = "mesh_files.rs"]
mod mesh_files;
#[path = "nodal_integration.rs"]
mod nodal_integration;
#[path = "rebase.rs"]
mod rebase;
#[path = "recording.rs"]
mod recording;
#[path = "scenes.rs"]
mod scenes;
#[path = "snapshots.rs"]
mod snapshots;
#[path = "stability.rs"]
mod stability;
#[path = "symmetry.rs"]
mod symmetry;
#[path = "verification.rs"]
mod verification;
