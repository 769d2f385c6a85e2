//! TOML → validated [`SceneDescription`].

use crate::error::{Error, Result};
use crate::scene::SceneDescription;
use std::path::Path;

/// Read and validate a scene file.
pub fn load_scene(path: &Path) -> Result<SceneDescription> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| Error::input(format!("cannot read scene: {e}")).in_file(path))?;
    parse_scene_str(&text, path)
}

/// Validate scene text; `path` names the file in messages and is the base
/// for relative paths inside it.
pub fn parse_scene_str(_text: &str, path: &Path) -> Result<SceneDescription> {
    Err(Error::input("scene parsing is not written yet").in_file(path))
}
