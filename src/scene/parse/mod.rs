//! TOML → validated [`SceneDescription`], following `docs/scene-format.md`.
//!
//! Two reads of the text: first into a generic tree that keeps the span of
//! every key and value (`tree::Node`), which only fails on TOML syntax;
//! then into the serde schema (`schema`), which rejects unknown keys and
//! tables of the wrong type. The schema's leaves are checked here, one key
//! at a time, with the key path at hand; the tree gives every error its key
//! path, line and column.
//!
//! Materials are indexed in the order the file defines them (the order of
//! first appearance of their tables).

use super::description::SceneDescription;
use super::schema::SceneFile;
use super::tree::{self, Node};
use crate::error::{Error, Result};
use serde::Deserialize;
use std::path::{Path, PathBuf};

mod materials;
mod render;
mod shapes;
mod syntax;
mod values;

use syntax::syntax_error;
pub(crate) use values::direction;

/// Read and validate a scene file.
pub fn load_scene(path: &Path) -> Result<SceneDescription> {
    parse_scene_str(&read_scene_text(path)?, path)
}

/// A scene file's text: a regular file, UTF-8 (an error names the line
/// and column where it is not).
pub fn read_scene_text(path: &Path) -> Result<String> {
    let bytes = crate::files::read_regular_file(path)
        .map_err(|e| Error::input(format!("cannot read scene: {e}")).in_file(path))?;
    String::from_utf8(bytes).map_err(|e| {
        let valid = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let (line, column) =
            std::str::from_utf8(valid).map_or((1, 1), |v| tree::line_col(v, v.len()));
        Error::input("cannot read scene: the file is not valid UTF-8 text")
            .in_file(path)
            .at_line_col(line, column)
    })
}

/// Validate scene text; `path` names the file in messages and is the base
/// for relative paths inside it.
pub fn parse_scene_str(text: &str, path: &Path) -> Result<SceneDescription> {
    let tree = tree::parse(text).map_err(|e| syntax_error(text, path, &e))?;
    let cx = Ctx {
        text,
        file: path,
        base: path.parent().unwrap_or(Path::new("")).to_path_buf(),
        tree,
    };
    let doc =
        SceneFile::deserialize(tree::Deserializer(&cx.tree)).map_err(|e| cx.schema_error(&e))?;
    cx.scene(&doc)
}

/// The walk over one scene file: its text and the tree of spans, for
/// errors that name a key's line and column. Each table's checks live in
/// the submodule named for it; `values` holds the leaves they share.
struct Ctx<'a> {
    text: &'a str,
    file: &'a Path,
    /// The scene file's folder, against which paths are resolved.
    base: PathBuf,
    tree: Node,
}

impl Ctx<'_> {
    fn scene(&self, doc: &SceneFile) -> Result<SceneDescription> {
        let render = self.render(doc.render.as_deref())?;
        let camera = self.camera(doc.camera.as_deref())?;
        let (materials, names) = self.materials(doc.materials.as_ref())?;
        let shapes = doc
            .shapes
            .iter()
            .flatten()
            .enumerate()
            .map(|(i, s)| self.shape(s, i, &names))
            .collect::<Result<Vec<_>>>()?;
        let point_lights = doc
            .lights
            .iter()
            .flatten()
            .enumerate()
            .map(|(i, l)| self.light(l, i))
            .collect::<Result<Vec<_>>>()?;
        let (environment, environment_map) = match doc.environment.as_deref() {
            None => (None, None),
            Some(e) => self.environment(e)?,
        };
        Ok(SceneDescription {
            file: self.file.to_path_buf(),
            render,
            camera,
            materials,
            shapes,
            point_lights,
            environment,
            environment_map,
        })
    }
}
