//! Scene description (TOML schema, validation) and scene building.

pub mod description;
pub mod parse;
mod schema;
mod tree;

pub use description::SceneDescription;
pub use parse::{load_scene, parse_scene_str};
