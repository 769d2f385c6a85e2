//! The scene file and what it means: the TOML reader (schema, validation,
//! `--set`), the Mitsuba XML importer, the validated description every
//! later stage reads, its hash and its size budget. Building the world
//! from it is [`crate::build`].

pub mod description;
pub mod hash;
pub mod limits;
pub mod mitsuba;
pub mod overrides;
pub mod parse;
mod schema;
mod tree;

pub use description::SceneDescription;
pub use parse::parse_scene_str;

use crate::error::{Error, Result};
use std::path::Path;

/// Read a scene file: a Mitsuba 3 XML scene (`.xml`) through the importer,
/// any other through the TOML reader. The importer's warnings go to
/// standard error.
pub fn load_scene(path: &Path) -> Result<SceneDescription> {
    load_scene_with(path, &[], &[], false)
}

/// [`load_scene`] with `--set` overrides (TOML scenes), `--define`
/// parameters (Mitsuba scenes, in place of their `<default>`s) and
/// `--lenient` (Mitsuba scenes: substitute what limn does not model).
pub fn load_scene_with(
    path: &Path,
    sets: &[overrides::SetFlag],
    defines: &[(String, String)],
    lenient: bool,
) -> Result<SceneDescription> {
    if mitsuba::is_mitsuba_scene(path) {
        if let Some(s) = sets.first() {
            return Err(Error::input(
                "--set changes TOML scene keys; a Mitsuba scene takes --define NAME=VALUE for its parameters",
            )
            .at_key(format!("--set {}", s.key))
            .in_file(path));
        }
        let (desc, warnings) = mitsuba::load_mitsuba_scene_lenient(path, defines, lenient)?;
        for w in warnings {
            eprintln!("warning: {}: {w}", path.display());
        }
        return Ok(desc);
    }
    if let Some((k, _)) = defines.first() {
        return Err(Error::input(
            "--define sets a Mitsuba XML scene's parameters; a TOML scene takes --set KEY=VALUE",
        )
        .at_key(format!("--define {k}"))
        .in_file(path));
    }
    overrides::load_scene_with_sets(path, sets)
}
