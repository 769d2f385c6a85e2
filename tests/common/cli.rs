//! For the tests that go through the `render` binary: running it, and a
//! small valid scene to break one way at a time.

use std::process::{Command, Output};

/// The `render` binary, before its arguments.
pub fn render_bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_render"))
}

/// Run `render` with `args` and wait for it.
pub fn run(args: &[&str]) -> Output {
    render_bin().args(args).output().expect("render runs")
}

/// What a run printed on stderr.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A valid scene: 8×8 at 1 spp, one emissive white sphere. Tests make it
/// bad with `replace` and name its lines by number, `[render]` being
/// line 1.
pub const GOOD: &str = r#"[render]
width = 8
height = 8
spp = 1

[camera]
eye = [0, 0, 5]
look_at = [0, 0, 0]
fov = 40

[materials.white]
type = "diffuse"

[[shapes]]
type = "sphere"
center = [0, 0, 0]
radius = 1
material = "white"
emission = 1
"#;

/// GOOD's sphere, but for its material and emission: `replace` it with
/// another shape.
pub const SPHERE: &str = "type = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1";
