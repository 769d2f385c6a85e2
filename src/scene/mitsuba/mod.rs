//! `render scene.xml`: Mitsuba 3 scenes read into the same
//! [`SceneDescription`] the TOML path builds, so everything after it is
//! shared. [`xml`] reads the file format (parameters, includes,
//! references, transforms); [`plugins`] maps each plugin onto limn's
//! models, with Mitsuba's defaults, and refuses, naming the plugin and its
//! place, what limn does not model. docs/mitsuba.md lists both.

pub mod plugins;
pub mod presets;
pub mod serialized;
pub mod xml;

use super::description::SceneDescription;
use crate::error::Result;
use std::path::Path;

/// Whether `path` names a Mitsuba XML scene (by its extension).
pub fn is_mitsuba_scene(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("xml"))
}

/// A Mitsuba scene, with `defines` (NAME, VALUE) in place of its
/// `<default>`s (Mitsuba's `-D`), and the warnings reading it gave.
pub fn load_mitsuba_scene(
    path: &Path,
    defines: &[(String, String)],
) -> Result<(SceneDescription, Vec<String>)> {
    load_mitsuba_scene_lenient(path, defines, false)
}

/// [`load_mitsuba_scene`]; with `lenient` (`--lenient`), what limn does
/// not model is substituted by its closest model or left out, each with a
/// warning, instead of refused.
pub fn load_mitsuba_scene_lenient(
    path: &Path,
    defines: &[(String, String)],
    lenient: bool,
) -> Result<(SceneDescription, Vec<String>)> {
    let parsed = xml::parse_file(path, defines)?;
    let (desc, substitutions) = plugins::scene_with(&parsed.root, path, &parsed.search, lenient)?;
    let mut warnings = parsed.warnings;
    warnings.extend(substitutions);
    Ok((desc, warnings))
}
