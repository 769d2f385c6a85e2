//! `[materials.NAME]` and their textures.

use super::values::{Bound, COLOUR};
use super::Ctx;
use crate::error::{Error, Result};
use crate::scene::description::{Distribution, MaterialDesc, Rgb, TextureDesc, WrapMode};
use crate::scene::schema;
use crate::scene::tree::{self, KeyPath, Node, Value};
use crate::settings::Named;
use glam::{DVec2, DVec3};

impl Ctx<'_> {
    pub(super) fn materials(
        &self,
        m: Option<&schema::Materials>,
    ) -> Result<(Vec<MaterialDesc>, Vec<String>)> {
        let mut descs = Vec::new();
        let mut names = Vec::new();
        for (name, mat) in m.map(|m| m.0.as_slice()).unwrap_or(&[]) {
            let p = KeyPath::root().key("materials").key(name);
            descs.push(self.material(mat, &p)?);
            names.push(name.clone());
        }
        Ok((descs, names))
    }

    pub(super) fn material(&self, m: &schema::Material, p: &KeyPath) -> Result<MaterialDesc> {
        #[derive(Clone, Copy)]
        enum Kind {
            Diffuse,
            Conductor,
            Dielectric,
            Plastic,
        }
        let type_key = p.key("type");
        let kind = self.choice(
            self.required(
                &m.kind,
                &type_key,
                "\"diffuse\", \"conductor\", \"dielectric\" or \"plastic\"",
            )?,
            &type_key,
            &[
                ("diffuse", Kind::Diffuse),
                ("conductor", Kind::Conductor),
                ("dielectric", Kind::Dielectric),
                ("plastic", Kind::Plastic),
            ],
        )?;
        let distribution = match &m.distribution {
            Some(n) => self.choice(n, &p.key("distribution"), Distribution::NAMES)?,
            None => Distribution::Ggx,
        };
        let roughness = match &m.roughness {
            Some(n) => self.number_where(n, &p.key("roughness"), |r| r >= 0.0, ">= 0")?,
            None => 0.0,
        };
        let ior = |field: &Option<Node>, key: &str, default: f64| match field {
            Some(n) => self.number_where(n, &p.key(key), |x| x > 0.0, "> 0"),
            None => Ok(default),
        };
        let one_sided = match &m.two_sided {
            Some(n) => !self.boolean(n, &p.key("two_sided"))?,
            None => false,
        };
        Ok(match kind {
            Kind::Diffuse => {
                self.only_keys(
                    p,
                    "a diffuse material",
                    &["type", "reflectance", "two_sided"],
                )?;
                MaterialDesc::Diffuse {
                    reflectance: self.reflectance(m.reflectance.as_ref(), &p.key("reflectance"))?,
                    one_sided,
                }
            }
            Kind::Conductor => {
                self.only_keys(
                    p,
                    "a conductor material",
                    &[
                        "type",
                        "eta",
                        "k",
                        "roughness",
                        "alpha_u",
                        "alpha_v",
                        "distribution",
                        "specular_reflectance",
                        "two_sided",
                    ],
                )?;
                let (alpha_u, alpha_v) = self.conductor_alphas(m, p, roughness)?;
                let colour = |field: &Option<Node>, key: &str| {
                    let k = p.key(key);
                    self.colour(self.required(field, &k, COLOUR)?, &k, Bound::NonNegative)
                };
                let specular_reflectance = match &m.specular_reflectance {
                    Some(n) => {
                        self.colour(n, &p.key("specular_reflectance"), Bound::NonNegative)?
                    }
                    None => Rgb::ONE,
                };
                MaterialDesc::Conductor {
                    eta: colour(&m.eta, "eta")?,
                    k: colour(&m.k, "k")?,
                    alpha_u,
                    alpha_v,
                    distribution,
                    specular_reflectance,
                    one_sided,
                }
            }
            Kind::Dielectric => {
                self.only_keys(p, "a dielectric material", &["type", "ior", "ext_ior"])?;
                MaterialDesc::Dielectric {
                    ior: ior(&m.ior, "ior", 1.5)?,
                    ext_ior: ior(&m.ext_ior, "ext_ior", 1.0)?,
                }
            }
            Kind::Plastic => {
                self.only_keys(
                    p,
                    "a plastic material",
                    &[
                        "type",
                        "reflectance",
                        "ior",
                        "ext_ior",
                        "roughness",
                        "distribution",
                        "specular_reflectance",
                        "nonlinear",
                        "two_sided",
                    ],
                )?;
                let (int, ext) = (ior(&m.ior, "ior", 1.5)?, ior(&m.ext_ior, "ext_ior", 1.0)?);
                if int == ext {
                    let k = p.key("ior");
                    let node = m.ior.as_ref().or(m.ext_ior.as_ref());
                    let msg =
                        format!("the coating's ior equals ext_ior ({int}): it would not reflect");
                    return Err(match node {
                        Some(n) => self.error_at(n, &k, msg),
                        None => Error::input(format!("{}: {msg}", k)),
                    });
                }
                let specular_reflectance = match &m.specular_reflectance {
                    Some(n) => {
                        self.colour(n, &p.key("specular_reflectance"), Bound::NonNegative)?
                    }
                    None => Rgb::ONE,
                };
                let nonlinear = match &m.nonlinear {
                    Some(n) => self.boolean(n, &p.key("nonlinear"))?,
                    None => false,
                };
                MaterialDesc::Plastic {
                    reflectance: self.reflectance(m.reflectance.as_ref(), &p.key("reflectance"))?,
                    ior: int,
                    ext_ior: ext,
                    roughness,
                    distribution,
                    specular_reflectance,
                    nonlinear,
                    one_sided,
                }
            }
        })
    }

    /// A conductor's (α_u, α_v): `roughness` for both, or the limn
    /// extension `alpha_u` and `alpha_v`, which Mitsuba's
    /// `roughconductor` means: both or neither, never with `roughness`,
    /// and both 0 (a mirror) or both > 0.
    pub(super) fn conductor_alphas(
        &self,
        m: &schema::Material,
        p: &KeyPath,
        roughness: f64,
    ) -> Result<(f64, f64)> {
        let (u, v) = match (&m.alpha_u, &m.alpha_v) {
            (None, None) => return Ok((roughness, roughness)),
            (Some(u), Some(v)) => (u, v),
            (Some(n), None) | (None, Some(n)) => {
                let (given, other) = if m.alpha_u.is_some() {
                    ("alpha_u", "alpha_v")
                } else {
                    ("alpha_v", "alpha_u")
                };
                return Err(self.error_at(
                    n,
                    &p.key(given),
                    format!("`{given}` needs `{other}` too (anisotropic roughness gives both)"),
                ));
            }
        };
        if m.roughness.is_some() {
            return Err(self.error_at(
                u,
                &p.key("alpha_u"),
                "give either `roughness` (isotropic) or `alpha_u` and `alpha_v`, not both"
                    .to_owned(),
            ));
        }
        let alpha_u = self.number_where(u, &p.key("alpha_u"), |a| a >= 0.0, ">= 0")?;
        let alpha_v = self.number_where(v, &p.key("alpha_v"), |a| a >= 0.0, ">= 0")?;
        if (alpha_u == 0.0) != (alpha_v == 0.0) {
            let (zero, key, other) = if alpha_u == 0.0 {
                (u, "alpha_u", "alpha_v")
            } else {
                (v, "alpha_v", "alpha_u")
            };
            return Err(self.error_at(
                zero,
                &p.key(key),
                format!("must be > 0 where `{other}` is (both 0 is a mirror), got 0"),
            ));
        }
        Ok((alpha_u, alpha_v))
    }

    pub(super) fn reflectance(
        &self,
        r: Option<&schema::Reflectance>,
        p: &KeyPath,
    ) -> Result<TextureDesc> {
        match r {
            None => Ok(TextureDesc::Constant(DVec3::splat(0.5))),
            Some(schema::Reflectance::Value(node)) => {
                // The schema could not keep this value's span; the tree has it.
                let node = tree::get(&self.tree, p).unwrap_or(node);
                match node.value {
                    Value::Int(_) | Value::Float(_) | Value::Array(_) => {
                        self.colour(node, p, Bound::Unit).map(TextureDesc::Constant)
                    }
                    _ => Err(self.error_at(
                        node,
                        p,
                        format!(
                            "expected {COLOUR} or a texture table, got {}",
                            self.show(node)
                        ),
                    )),
                }
            }
            Some(schema::Reflectance::Texture(t)) => self.texture(t, p),
        }
    }

    pub(super) fn texture(&self, t: &schema::Texture, p: &KeyPath) -> Result<TextureDesc> {
        #[derive(Clone, Copy)]
        enum Kind {
            Checkerboard,
            Image,
        }
        let tex_key = p.key("texture");
        let kind = self.choice(
            self.required(&t.texture, &tex_key, "\"checkerboard\" or \"image\"")?,
            &tex_key,
            &[("checkerboard", Kind::Checkerboard), ("image", Kind::Image)],
        )?;
        match kind {
            Kind::Checkerboard => self.only_keys(
                p,
                "a checkerboard texture",
                &["texture", "color0", "color1", "scale", "offset"],
            )?,
            Kind::Image => self.only_keys(
                p,
                "an image texture",
                &["texture", "file", "scale", "offset", "wrap", "raw"],
            )?,
        }
        // limn extension: a negative scale mirrors the texture.
        let scale = match &t.scale {
            None => DVec2::ONE,
            Some(n) => {
                let k = p.key("scale");
                let s = self.numbers::<2>(n, &k, "a pair [su, sv]")?;
                for (i, (x, item)) in s.iter().zip(self.array(n, &k, "")?).enumerate() {
                    if *x == 0.0 {
                        return Err(self.error_at(
                            item,
                            &k.index(i),
                            format!("must not be 0, got {}", self.show(item)),
                        ));
                    }
                }
                DVec2::from_array(s)
            }
        };
        // limn extension: uv·scale + offset.
        let offset = match &t.offset {
            None => DVec2::ZERO,
            Some(n) => {
                DVec2::from_array(self.numbers::<2>(n, &p.key("offset"), "a pair [ou, ov]")?)
            }
        };
        Ok(match kind {
            Kind::Checkerboard => {
                let colour = |field: &Option<Node>, key: &str| {
                    let k = p.key(key);
                    self.colour(self.required(field, &k, COLOUR)?, &k, Bound::Unit)
                };
                TextureDesc::Checkerboard {
                    color0: colour(&t.color0, "color0")?,
                    color1: colour(&t.color1, "color1")?,
                    scale,
                    offset,
                }
            }
            Kind::Image => {
                let k = p.key("file");
                let (file, place) =
                    self.file_ref(self.required(&t.file, &k, "an image file path")?, &k)?;
                // limn extensions: Mitsuba's `wrap_mode` and `raw`.
                let wrap = match &t.wrap {
                    None => WrapMode::Repeat,
                    Some(n) => self.choice(n, &p.key("wrap"), WrapMode::NAMES)?,
                };
                let raw = match &t.raw {
                    None => false,
                    Some(n) => self.boolean(n, &p.key("raw"))?,
                };
                TextureDesc::Image {
                    file,
                    place,
                    scale,
                    offset,
                    wrap,
                    raw,
                }
            }
        })
    }
}
