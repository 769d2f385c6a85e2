//! `render scene.xml`: Mitsuba 3 scenes read into the same
//! [`SceneDescription`] the TOML path builds, so everything after it is
//! shared. [`xml`] reads the file format (parameters, includes,
//! references, transforms); [`plugins`] maps each plugin onto limn's
//! models, with Mitsuba's defaults, and refuses, naming the plugin and its
//! place, what limn does not model. docs/mitsuba.md lists both.

pub mod plugins;
pub mod presets;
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
    let parsed = xml::parse_file(path, defines)?;
    let desc = plugins::scene(&parsed.root, path, &parsed.search)?;
    Ok((desc, parsed.warnings))
}
