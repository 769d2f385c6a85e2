//! The serde shape of a scene file (`/docs/scene-format.md`): which tables
//! and keys exist. Unknown keys are rejected here; every key is optional at
//! this stage so that `parse` can report a missing one with its own message,
//! and leaves are kept as [`Node`]s so that `parse` checks their types and
//! ranges itself, knowing the key path and span.
//!
//! Shapes, materials and textures are one flat struct per table, holding
//! the keys of every `type`; `parse` checks that a table uses only the keys
//! of its own type. (Serde's internally tagged enums would buffer the
//! values and lose their spans.)
//!
//! Every table is read through [`Table`], which accepts only a TOML table:
//! serde's derived structs would also take an array and fill the fields in
//! order, so `rotate = [[1, 0, 0], 90]` would pass for a rotation.

use super::tree::{Node, Value};
use serde::de::{self, Deserialize, Deserializer, MapAccess, SeqAccess, Visitor};
use serde::Deserialize as DeriveDeserialize;
use std::fmt;
use std::marker::PhantomData;

/// What a message says a table should have been.
pub(crate) trait Expecting {
    const WHAT: &'static str;
}

/// A `T` that must be given as a TOML table (header, inline or dotted).
#[derive(Debug)]
pub(crate) struct Table<T>(pub T);

impl<T> std::ops::Deref for Table<T> {
    type Target = T;
    fn deref(&self) -> &T {
        &self.0
    }
}

impl<'de, T: Deserialize<'de> + Expecting> Deserialize<'de> for Table<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V<T>(PhantomData<T>);
        impl<'de, T: Deserialize<'de> + Expecting> Visitor<'de> for V<T> {
            type Value = Table<T>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str(T::WHAT)
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<Table<T>, A::Error> {
                T::deserialize(de::value::MapAccessDeserializer::new(map)).map(Table)
            }
        }
        d.deserialize_any(V(PhantomData))
    }
}

macro_rules! expecting {
    ($($t:ty => $what:expr;)*) => {
        $(impl Expecting for $t {
            const WHAT: &'static str = $what;
        })*
    };
}

expecting! {
    Render => "a [render] table";
    Camera => "a [camera] table";
    Material => "a material table { type = \"diffuse\" | \"conductor\" | \"dielectric\", ... }";
    Texture => "a texture table { texture = \"checkerboard\" | \"image\", ... }";
    Shape => "a shape table { type = \"sphere\" | \"rectangle\" | \"mesh\", ... }";
    Transform => "a transform table { scale, rotate, translate } or { matrix }";
    Rotate => "a rotation table { axis = [x, y, z], angle = degrees }";
    Subdivision => "a subdivision table { levels = N, beta = \"loop\" | \"warren\", limit = true | false, creases = [[i, j], ...] }";
    Light => "a light table { type = \"point\", position, intensity }";
    Environment => "an [environment] table { radiance } or { file, scale, transform }";
}

#[derive(DeriveDeserialize, Debug)]
#[serde(deny_unknown_fields)]
pub(crate) struct SceneFile {
    pub render: Option<Table<Render>>,
    pub camera: Option<Table<Camera>>,
    pub materials: Option<Materials>,
    pub shapes: Option<Vec<Table<Shape>>>,
    pub lights: Option<Vec<Table<Light>>>,
    pub environment: Option<Table<Environment>>,
}

#[derive(DeriveDeserialize, Debug)]
#[serde(deny_unknown_fields)]
pub(crate) struct Render {
    pub width: Option<Node>,
    pub height: Option<Node>,
    pub spp: Option<Node>,
    pub max_depth: Option<Node>,
    pub rr_depth: Option<Node>,
    pub seed: Option<Node>,
    pub filter: Option<Node>,
    pub integrator: Option<Node>,
    /// limn extension.
    pub sphere_sampling: Option<Node>,
    /// limn extension.
    pub light_selection: Option<Node>,
    pub texture_filter: Option<Node>,
    pub sampler: Option<Node>,
    /// limn extension.
    pub light_paths: Option<Node>,
    /// limn extension.
    pub footprint_spp: Option<Node>,
    /// limn extension.
    pub hide_emitters: Option<Node>,
}

#[derive(DeriveDeserialize, Debug)]
#[serde(deny_unknown_fields)]
pub(crate) struct Camera {
    #[serde(rename = "type")]
    pub kind: Option<Node>,
    pub eye: Option<Node>,
    pub look_at: Option<Node>,
    pub up: Option<Node>,
    pub fov: Option<Node>,
    pub fov_axis: Option<Node>,
    pub near_clip: Option<Node>,
    pub far_clip: Option<Node>,
}

/// `[materials]`: name → material, in the order of the file.
#[derive(Debug, Default)]
pub(crate) struct Materials(pub Vec<(String, Material)>);

impl<'de> Deserialize<'de> for Materials {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Materials;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a table of materials, each a table under its name")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Materials, A::Error> {
                let mut out = Vec::new();
                while let Some(name) = map.next_key::<String>()? {
                    let material = map.next_value::<Table<Material>>()?;
                    out.push((name, material.0));
                }
                Ok(Materials(out))
            }
        }
        d.deserialize_any(V)
    }
}

#[derive(DeriveDeserialize, Debug)]
#[serde(deny_unknown_fields)]
pub(crate) struct Material {
    #[serde(rename = "type")]
    pub kind: Option<Node>,
    // diffuse
    pub reflectance: Option<Reflectance>,
    // conductor
    pub eta: Option<Node>,
    pub k: Option<Node>,
    pub roughness: Option<Node>,
    // conductor (limn extension)
    pub alpha_u: Option<Node>,
    pub alpha_v: Option<Node>,
    // dielectric
    pub ior: Option<Node>,
    pub ext_ior: Option<Node>,
    // diffuse, conductor and plastic (limn extension)
    pub two_sided: Option<Node>,
    // conductor and plastic (limn extensions)
    pub distribution: Option<Node>,
    // plastic (limn extension)
    pub specular_reflectance: Option<Node>,
    pub nonlinear: Option<Node>,
}

/// A colour (kept as a value to check) or a texture table.
#[derive(Debug)]
pub(crate) enum Reflectance {
    /// Not a table: a colour, or something of the wrong type. It has no
    /// span of its own (`parse` finds it by key path).
    Value(Node),
    Texture(Box<Texture>),
}

impl<'de> Deserialize<'de> for Reflectance {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Reflectance;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a colour [r, g, b], a number, or a texture table")
            }
            fn visit_bool<E: de::Error>(self, v: bool) -> Result<Reflectance, E> {
                Ok(bare(Value::Bool(v)))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Reflectance, E> {
                Ok(bare(Value::Int(v)))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Reflectance, E> {
                Ok(bare(Value::Float(v as f64)))
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<Reflectance, E> {
                Ok(bare(Value::Float(v)))
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Reflectance, E> {
                Ok(bare(Value::Str(v.to_owned())))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Reflectance, A::Error> {
                let mut items = Vec::new();
                while let Some(item) = seq.next_element::<Node>()? {
                    items.push(item);
                }
                Ok(bare(Value::Array(items)))
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<Reflectance, A::Error> {
                Texture::deserialize(de::value::MapAccessDeserializer::new(map))
                    .map(|t| Reflectance::Texture(Box::new(t)))
            }
        }
        fn bare(value: Value) -> Reflectance {
            Reflectance::Value(Node { span: None, value })
        }
        d.deserialize_any(V)
    }
}

#[derive(DeriveDeserialize, Debug)]
#[serde(deny_unknown_fields)]
pub(crate) struct Texture {
    pub texture: Option<Node>,
    // checkerboard
    pub color0: Option<Node>,
    pub color1: Option<Node>,
    // image
    pub file: Option<Node>,
    // image (limn extensions)
    pub wrap: Option<Node>,
    pub raw: Option<Node>,
    // both
    pub scale: Option<Node>,
    // both (limn extension)
    pub offset: Option<Node>,
}

#[derive(DeriveDeserialize, Debug)]
#[serde(deny_unknown_fields)]
pub(crate) struct Shape {
    #[serde(rename = "type")]
    pub kind: Option<Node>,
    pub material: Option<Node>,
    pub emission: Option<Node>,
    pub name: Option<Node>,
    // sphere
    pub center: Option<Node>,
    pub radius: Option<Node>,
    // rectangle, mesh
    pub transform: Option<Table<Transform>>,
    // mesh
    pub file: Option<Node>,
    pub positions: Option<Node>,
    pub indices: Option<Node>,
    pub uvs: Option<Node>,
    pub vertex_normals: Option<Node>,
    pub normals: Option<Node>,
    pub subdivision: Option<Table<Subdivision>>,
}

#[derive(DeriveDeserialize, Debug)]
#[serde(deny_unknown_fields)]
pub(crate) struct Transform {
    pub scale: Option<Node>,
    pub rotate: Option<Table<Rotate>>,
    pub translate: Option<Node>,
    pub matrix: Option<Node>,
}

#[derive(DeriveDeserialize, Debug)]
#[serde(deny_unknown_fields)]
pub(crate) struct Rotate {
    pub axis: Option<Node>,
    pub angle: Option<Node>,
}

#[derive(DeriveDeserialize, Debug)]
#[serde(deny_unknown_fields)]
pub(crate) struct Subdivision {
    pub levels: Option<Node>,
    pub beta: Option<Node>,
    pub limit: Option<Node>,
    /// limn extension.
    pub creases: Option<Node>,
}

#[derive(DeriveDeserialize, Debug)]
#[serde(deny_unknown_fields)]
pub(crate) struct Light {
    #[serde(rename = "type")]
    pub kind: Option<Node>,
    pub position: Option<Node>,
    pub intensity: Option<Node>,
}

#[derive(DeriveDeserialize, Debug)]
#[serde(deny_unknown_fields)]
pub(crate) struct Environment {
    pub radiance: Option<Node>,
    pub file: Option<Node>,
    pub scale: Option<Node>,
    pub transform: Option<Table<Transform>>,
}
