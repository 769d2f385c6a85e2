//! Scene description (TOML schema, validation) and scene building.

pub mod build;
pub mod description;
pub mod geometry;
pub mod limits;
pub mod parse;
mod schema;
mod tree;
pub mod world;

pub use build::build_scene;
pub use description::SceneDescription;
pub use parse::{load_scene, parse_scene_str};
pub use world::Scene;
