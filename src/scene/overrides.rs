//! `--set KEY=VALUE`: override any scene key from the command line,
//! validated exactly like the file.

use crate::error::{Error, Result};
use crate::scene::{parse_scene_str, SceneDescription};
use std::path::Path;

/// One `KEY=VALUE` flag: KEY a dotted path (`render.spp`, `camera.eye`,
/// `materials.glass.ior`, `shapes[2].radius`), VALUE any TOML value (a bare
/// word is taken as a string, so `render.filter=gaussian` works).
#[derive(Clone, Debug, PartialEq)]
pub struct SetFlag {
    pub key: String,
    pub value: toml::Value,
}

impl std::str::FromStr for SetFlag {
    type Err = String;

    fn from_str(s: &str) -> std::result::Result<Self, String> {
        let (key, value) = s
            .split_once('=')
            .ok_or_else(|| format!("expected KEY=VALUE, got {s:?}"))?;
        let key = key.trim().to_string();
        if key.is_empty() {
            return Err(format!("expected KEY=VALUE, got {s:?}"));
        }
        let value_text = value.trim();
        let value = match toml::from_str::<toml::Table>(&format!("v = {value_text}")) {
            Ok(mut t) => t.remove("v").unwrap_or(toml::Value::String(String::new())),
            Err(_) => toml::Value::String(value_text.to_string()),
        };
        Ok(SetFlag { key, value })
    }
}

enum Segment {
    Key(String),
    Index(String, usize),
}

fn segments(key: &str) -> std::result::Result<Vec<Segment>, String> {
    key.split('.')
        .map(|part| {
            if let Some((name, rest)) = part.split_once('[') {
                let idx = rest
                    .strip_suffix(']')
                    .and_then(|i| i.parse::<usize>().ok())
                    .ok_or_else(|| format!("bad index in {part:?}"))?;
                Ok(Segment::Index(name.to_string(), idx))
            } else if part.is_empty() {
                Err("empty key part".to_string())
            } else {
                Ok(Segment::Key(part.to_string()))
            }
        })
        .collect()
}

fn set_in(
    table: &mut toml::Table,
    segs: &[Segment],
    value: toml::Value,
) -> std::result::Result<(), String> {
    let (first, rest) = segs.split_first().ok_or("empty key")?;
    let slot: &mut toml::Value = match first {
        Segment::Key(k) => {
            if rest.is_empty() {
                table.insert(k.clone(), value);
                return Ok(());
            }
            table
                .entry(k.clone())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()))
        }
        Segment::Index(k, i) => {
            let arr = table
                .get_mut(k)
                .and_then(|v| v.as_array_mut())
                .ok_or_else(|| format!("{k} is not an array in the scene"))?;
            let len = arr.len();
            let item = arr
                .get_mut(*i)
                .ok_or_else(|| format!("{k}[{i}] does not exist ({k} has {len} entries)"))?;
            if rest.is_empty() {
                *item = value;
                return Ok(());
            }
            item
        }
    };
    match slot {
        toml::Value::Table(t) => set_in(t, rest, value),
        _ => Err("a value, not a table, stands on the way".to_string()),
    }
}

/// Parse `text` (the scene file at `path`), then apply `sets` and validate
/// the result again. Errors in the file keep their file positions; errors
/// the overrides cause are reported against `--set`.
pub fn parse_with_sets(text: &str, path: &Path, sets: &[SetFlag]) -> Result<SceneDescription> {
    let desc = parse_scene_str(text, path)?;
    if sets.is_empty() {
        return Ok(desc);
    }
    let mut table: toml::Table = toml::from_str(text)
        .map_err(|e| Error::input(format!("invalid TOML: {e}")).in_file(path))?;
    for s in sets {
        let segs =
            segments(&s.key).map_err(|m| Error::input(m).at_key(format!("--set {}", s.key)))?;
        set_in(&mut table, &segs, s.value.clone())
            .map_err(|m| Error::input(m).at_key(format!("--set {}", s.key)))?;
    }
    let new_text = toml::to_string(&table)
        .map_err(|e| Error::input(format!("cannot apply --set: {e}")).at_key("--set"))?;
    parse_scene_str(&new_text, path).map_err(|mut e| {
        // Line and column would point into the rewritten text, not the file.
        e.place.line = None;
        e.place.column = None;
        e.message = format!("{} (after --set overrides)", e.message);
        e
    })
}

/// Read a scene file and apply `--set` overrides.
pub fn load_scene_with_sets(path: &Path, sets: &[SetFlag]) -> Result<SceneDescription> {
    let text = crate::scene::parse::read_scene_text(path)?;
    parse_with_sets(&text, path, sets)
}

#[cfg(test)]
mod tests {
    use super::*;

    const SCENE: &str = r#"
[render]
spp = 4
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
"#;

    fn set(s: &str) -> SetFlag {
        s.parse().unwrap()
    }

    #[test]
    fn sets_override_and_are_validated() {
        let p = Path::new("s.toml");
        let d = parse_with_sets(
            SCENE,
            p,
            &[
                set("render.spp=256"),
                set("camera.fov=60"),
                set("render.filter=gaussian"),
            ],
        )
        .unwrap();
        assert_eq!(d.render.spp, 256);
        assert_eq!(d.camera.fov, 60.0);
        assert_eq!(
            d.render.filter,
            crate::scene::description::FilterKind::Gaussian
        );
        let d = parse_with_sets(
            SCENE,
            p,
            &[set("shapes[0].radius=2.5"), set("environment.radiance=0.5")],
        )
        .unwrap();
        assert!(
            matches!(d.shapes[0].geometry, crate::scene::description::GeometryDesc::Sphere { radius, .. } if radius == 2.5)
        );
        assert_eq!(d.environment, Some(glam::DVec3::splat(0.5)));
        let e = parse_with_sets(SCENE, p, &[set("camera.fov=400")]).unwrap_err();
        assert!(e.to_string().contains("camera.fov"), "{e}");
        let e = parse_with_sets(SCENE, p, &[set("render.spp_typo=4")]).unwrap_err();
        assert!(e.to_string().contains("spp_typo"), "{e}");
        let e = parse_with_sets(SCENE, p, &[set("shapes[3].radius=1")]).unwrap_err();
        assert!(e.to_string().contains("--set shapes[3].radius"), "{e}");
        assert!("novalue".parse::<SetFlag>().is_err());
    }
}
