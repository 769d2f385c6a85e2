//! The plugin layer of the Mitsuba importer: each plugin of the tree
//! [`xml`](super::xml) reads becomes limn's model of it, with Mitsuba 3's
//! defaults (cited per plugin from its documentation). What limn does not
//! model is refused with the plugin's name and place, never approximated
//! silently; so is any parameter a plugin is given that limn does not read.

use super::xml::{Child, Object, Property, Value};
use crate::error::{clip, Error, Place, Result, MAX_QUOTED};
use crate::geometry::mesh::MeshData;
use crate::scene::description::*;
use glam::{DMat3, DMat4, DVec2, DVec3};
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

/// Mitsuba's named indices of refraction (its `dielectric` plugin's
/// table; the values are the ones Mitsuba 3.9.1 loads for each name).
pub const NAMED_IORS: &[(&str, f64)] = &[
    ("vacuum", 1.0),
    ("helium", 1.000036),
    ("hydrogen", 1.000132),
    ("air", 1.000277),
    ("carbon dioxide", 1.00045),
    ("water", 1.3330),
    ("acetone", 1.36),
    ("ethanol", 1.361),
    ("carbon tetrachloride", 1.461),
    ("glycerol", 1.4729),
    ("benzene", 1.501),
    ("silicone oil", 1.52045),
    ("bromine", 1.661),
    ("water ice", 1.31),
    ("fused quartz", 1.458),
    ("pyrex", 1.470),
    ("acrylic glass", 1.49),
    ("polypropylene", 1.49),
    ("bk7", 1.5046),
    ("sodium chloride", 1.544),
    ("amber", 1.55),
    ("pet", 1.5750),
    ("diamond", 2.419),
];

const BSDFS: &str =
    "diffuse, conductor, roughconductor, dielectric, plastic, roughplastic and twosided";
/// What `Importer::microfacet` reads of a rough BSDF.
const MICROFACET_PARAMS: [&str; 5] = [
    "distribution",
    "alpha",
    "alpha_u",
    "alpha_v",
    "sample_visible",
];
/// The shape plugins `Importer::shape` reads, as its refusal names them.
const SHAPE_PLUGINS: [&str; 7] = [
    "obj",
    "ply",
    "serialized",
    "rectangle",
    "cube",
    "disk",
    "sphere",
];
const SHAPES: &str = "obj, ply, serialized, rectangle, cube, disk and sphere";
const EMITTERS: &str = "area, point, constant and envmap";

fn error(place: &Place, message: impl Into<String>) -> Error {
    Error::input(message).with_place(place)
}

fn what(o: &Object) -> String {
    format!("the {} {}", clip(&o.plugin, MAX_QUOTED), o.tag)
}

/// Map the scene tree onto a [`SceneDescription`].
pub fn scene(root: &Object, file: &Path, search: &[PathBuf]) -> Result<SceneDescription> {
    scene_with(root, file, search, false).map(|(d, _)| d)
}

/// [`scene`], and with `lenient` what limn does not model is substituted
/// by its closest model (or left out) instead of refused: one warning per
/// substitution, naming its place, in the second value.
pub fn scene_with(
    root: &Object,
    file: &Path,
    search: &[PathBuf],
    lenient: bool,
) -> Result<(SceneDescription, Vec<String>)> {
    let mut ids = HashMap::new();
    collect_ids(root, &mut ids)?;
    let mut im = Importer {
        lenient,
        substitutions: Vec::new(),
        base: file.parent().unwrap_or(Path::new("")).to_path_buf(),
        search: search.to_vec(),
        ids,
        materials: Vec::new(),
        material_of: HashMap::new(),
        attached: HashSet::new(),
        bitmap_filters: Vec::new(),
    };
    let mut render = RenderSettings::default();
    let mut camera = None;
    let mut integrator_seen = false;
    let mut shapes = Vec::new();
    let mut point_lights = Vec::new();
    let mut environment: Option<Rgb> = None;
    let mut environment_map: Option<EnvironmentMapDesc> = None;
    // No integrator: Mitsuba 3.9 makes none (mi.render then needs one
    // given); limn renders with its path tracer's defaults.
    render.max_depth = -1;
    if let Some(p) = root.props.first() {
        return Err(error(
            &p.place,
            format!(
                "a property (`{}`) directly in <scene> means nothing",
                clip(&p.name, MAX_QUOTED)
            ),
        ));
    }
    for child in &root.children {
        let o = match child {
            Child::Object(o) => o,
            Child::Ref { place, .. } => {
                return Err(error(place, "a <ref> directly in <scene> is not supported"))
            }
        };
        match o.tag.as_str() {
            "integrator" => {
                if integrator_seen {
                    return Err(error(&o.place, "the scene has a second <integrator>"));
                }
                integrator_seen = true;
                im.integrator(o, &mut render)?;
            }
            "sensor" => {
                if camera.is_some() {
                    return Err(error(
                        &o.place,
                        "the scene has a second <sensor>; limn renders one camera",
                    ));
                }
                camera = Some(im.sensor(o, &mut render)?);
            }
            "shape" if !SHAPE_PLUGINS.contains(&o.plugin.as_str()) => {
                im.substitute(refused(o, SHAPES), "left out")?
            }
            "shape" => shapes.push(im.shape(o, shapes.len())?),
            "emitter" => match o.plugin.as_str() {
                "point" => point_lights.push(im.point_light(o)?),
                "constant" => {
                    if environment.is_some() || environment_map.is_some() {
                        return Err(error(
                            &o.place,
                            "a second environment emitter: limn has one environment",
                        ));
                    }
                    im.leaf(o, &["radiance"])?;
                    environment = Some(im.rgb(o, "radiance", DVec3::ONE)?);
                }
                "envmap" => {
                    if environment.is_some() || environment_map.is_some() {
                        return Err(error(
                            &o.place,
                            "a second environment emitter: limn has one environment",
                        ));
                    }
                    environment_map = Some(im.envmap(o)?);
                }
                // Attached to the shapes that refer to it (checked below).
                "area" if o.id.is_some() => {}
                "area" => {
                    return Err(error(
                        &o.place,
                        "an area emitter belongs inside a <shape> (or is referred to by one)",
                    ))
                }
                _ => im.substitute(refused(o, EMITTERS), "left out")?,
            },
            // Definitions, used where they are referred to.
            "bsdf" | "texture" if o.id.is_some() => {}
            "bsdf" | "texture" => {
                return Err(error(
                    &o.place,
                    format!(
                        "{} directly in <scene> needs an id to be referred to",
                        what(o)
                    ),
                ))
            }
            _ => im.substitute(refused_tag(o), "left out")?,
        }
    }
    for child in &root.children {
        if let Child::Object(o) = child {
            if o.tag == "emitter" && o.plugin == "area" && !im.attached.contains(&(o as *const _)) {
                return Err(error(&o.place, "this area emitter is attached to no shape"));
            }
        }
    }
    let camera = camera.ok_or_else(|| {
        Error::input("the scene has no <sensor>: limn needs a perspective camera").in_file(file)
    })?;
    // Mitsuba's bitmaps are point-sampled, bilinearly or at the nearest
    // texel; limn's texture filter is the scene's. Its default converges
    // to the bilinear image; `nearest` needs limn's nearest texel.
    if let Some((_, place)) = im
        .bitmap_filters
        .iter()
        .find(|f| f.0 != im.bitmap_filters[0].0)
    {
        return Err(error(
            place,
            "bitmaps with both filter_type nearest and bilinear: limn filters all of a scene's \
             textures alike",
        ));
    }
    if im.bitmap_filters.first().is_some_and(|f| f.0 == "nearest") {
        render.texture_filter = TextureFilter::None;
    }
    let desc = SceneDescription {
        file: file.to_path_buf(),
        render,
        camera,
        materials: im.materials,
        shapes,
        point_lights,
        environment,
        environment_map,
    };
    Ok((desc, im.substitutions))
}

fn collect_ids<'a>(o: &'a Object, ids: &mut HashMap<String, &'a Object>) -> Result<()> {
    for c in &o.children {
        if let Child::Object(c) = c {
            if let Some(id) = &c.id {
                if ids.insert(id.clone(), c).is_some() {
                    return Err(error(
                        &c.place,
                        format!("the id \"{}\" is used twice", clip(id, MAX_QUOTED)),
                    ));
                }
            }
            collect_ids(c, ids)?;
        }
    }
    Ok(())
}

fn refused(o: &Object, supported: &str) -> Error {
    error(
        &o.place,
        format!("{} is not supported; limn models {supported}", what(o)),
    )
}

fn refused_tag(o: &Object) -> Error {
    let why = match o.tag.as_str() {
        "medium" | "phase" | "volume" => "limn renders no participating media",
        "spectrum" => "limn renders in RGB: give colours as <rgb>",
        "texture" => "limn reads textures only as a BSDF's colour",
        _ => "limn does not read it here",
    };
    error(&o.place, format!("{} is not supported: {why}", what(o)))
}

struct Importer<'a> {
    /// `--lenient`: substitute instead of refusing (`substitute`).
    lenient: bool,
    /// The warnings of those substitutions.
    substitutions: Vec<String>,
    base: PathBuf,
    /// `<path>` folders, searched before `base`.
    search: Vec<PathBuf>,
    ids: HashMap<String, &'a Object>,
    materials: Vec<MaterialDesc>,
    /// Each BSDF object's material index, so that a shared one stays one.
    /// Keyed by whether the shape flips its texture coordinates' v (the
    /// texture's mapping onto limn's uv differs).
    material_of: HashMap<(*const Object, bool), usize>,
    /// The area emitters some shape carries.
    attached: HashSet<*const Object>,
    /// Each bitmap's `filter_type`, where it is given.
    bitmap_filters: Vec<(String, Place)>,
}

impl<'a> Importer<'a> {
    /// What limn does not model, `refusal`: an error, or under `lenient`
    /// a warning that says what is used `instead`.
    fn substitute(&mut self, refusal: Error, instead: &str) -> Result<()> {
        if !self.lenient {
            return Err(refusal);
        }
        self.substitutions
            .push(format!("{refusal}; --lenient: {instead}"));
        Ok(())
    }

    /// String parameter `name` of `o` (`default` if absent), as `fold`
    /// gives it, one of `options`' names; else an error listing them.
    fn named<T: Copy>(
        &self,
        o: &Object,
        name: &str,
        default: &str,
        fold: fn(&str) -> String,
        options: &[(&str, T)],
    ) -> Result<T> {
        let given = self.string(o, name)?.unwrap_or_else(|| default.into());
        let key = fold(&given);
        match options.iter().find(|(n, _)| *n == key) {
            Some((_, v)) => Ok(*v),
            None => Err(error(
                &self.place_of(o, name),
                format!(
                    "unknown {name} \"{}\" (Mitsuba's: {})",
                    clip(&given, MAX_QUOTED),
                    options
                        .iter()
                        .map(|(n, _)| *n)
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )),
        }
    }

    /// A file the scene names: in the first `<path>` folder that has it,
    /// else beside the scene.
    fn resolve_file(&self, name: &str) -> PathBuf {
        self.search
            .iter()
            .map(|d| d.join(name))
            .find(|p| p.exists())
            .unwrap_or_else(|| self.base.join(name))
    }

    /// Refuse any property of `o` outside `names`: a parameter limn did
    /// not read could change the image.
    fn known(&self, o: &Object, names: &[&str]) -> Result<()> {
        for p in &o.props {
            if !names.contains(&p.name.as_str()) {
                return Err(error(
                    &p.place,
                    format!(
                        "{} has a parameter `{}` that limn does not read (it reads {})",
                        what(o),
                        clip(&p.name, MAX_QUOTED),
                        if names.is_empty() {
                            "none".to_string()
                        } else {
                            names.join(", ")
                        }
                    ),
                ));
            }
        }
        Ok(())
    }

    /// `known`, for a plugin that holds no other object: a nested or
    /// referenced one (a texture in place of a colour, above all) would
    /// otherwise go unread.
    fn leaf(&self, o: &Object, names: &[&str]) -> Result<()> {
        self.known(o, names)?;
        let Some(c) = o.children.first() else {
            return Ok(());
        };
        let place = c.place();
        let inner = self.resolve(c)?;
        let why = if inner.tag == "texture" {
            "it reads no texture".to_string()
        } else {
            format!("it holds no {}", inner.tag)
        };
        Err(error(
            place,
            format!(
                "{} holds a {} {}: {why}",
                what(o),
                clip(&inner.plugin, MAX_QUOTED),
                inner.tag
            ),
        ))
    }

    /// The object a child is or refers to.
    fn resolve(&self, c: &'a Child) -> Result<&'a Object> {
        match c {
            Child::Object(o) => Ok(o),
            Child::Ref { id, place, .. } => self.ids.get(id).copied().ok_or_else(|| {
                error(
                    place,
                    format!("no object has the id \"{}\"", clip(id, MAX_QUOTED)),
                )
            }),
        }
    }

    fn children(&self, o: &'a Object) -> Result<Vec<&'a Object>> {
        o.children.iter().map(|c| self.resolve(c)).collect()
    }

    /// Property `name` of `o` as `extract` reads it (None when absent);
    /// a value of another type is an error that says `want`.
    fn typed<T>(
        &self,
        o: &Object,
        name: &str,
        want: &str,
        extract: impl Fn(&Value) -> Option<T>,
    ) -> Result<Option<T>> {
        match o.prop(name) {
            None => Ok(None),
            Some(p) => extract(&p.value)
                .map(Some)
                .ok_or_else(|| type_error(o, p, want)),
        }
    }

    fn float(&self, o: &Object, name: &str, default: f64) -> Result<f64> {
        let v = self.typed(o, name, "a <float>", |v| match v {
            Value::Float(x) => Some(*x),
            Value::Integer(i) => Some(*i as f64),
            _ => None,
        })?;
        Ok(v.unwrap_or(default))
    }

    fn integer(&self, o: &Object, name: &str, default: i64) -> Result<i64> {
        let v = self.typed(o, name, "an <integer>", |v| match v {
            Value::Integer(i) => Some(*i),
            _ => None,
        })?;
        Ok(v.unwrap_or(default))
    }

    fn boolean(&self, o: &Object, name: &str, default: bool) -> Result<bool> {
        let v = self.typed(o, name, "a <boolean>", |v| match v {
            Value::Boolean(b) => Some(*b),
            _ => None,
        })?;
        Ok(v.unwrap_or(default))
    }

    fn string(&self, o: &Object, name: &str) -> Result<Option<String>> {
        self.typed(o, name, "a <string>", |v| match v {
            Value::String(s) => Some(s.clone()),
            _ => None,
        })
    }

    fn point(&self, o: &Object, name: &str) -> Result<Option<DVec3>> {
        self.typed(o, name, "a <point>", |v| match v {
            Value::Vector(v) => Some(*v),
            _ => None,
        })
    }

    /// A colour: `<rgb>`, a `<float>` (grey) or a one-value `<spectrum>`
    /// (a texture in its place is refused by `leaf`).
    fn rgb(&self, o: &Object, name: &str, default: DVec3) -> Result<DVec3> {
        let c = match o.prop(name) {
            None => return Ok(default),
            Some(Property {
                value: Value::Rgb(c),
                ..
            }) => *c,
            Some(Property {
                value: Value::Float(x),
                ..
            }) => DVec3::splat(*x),
            Some(
                p @ Property {
                    value: Value::Spectrum(s),
                    ..
                },
            ) => match s.trim().parse::<f64>() {
                Ok(x) if x.is_finite() => DVec3::splat(x),
                _ => {
                    return Err(error(
                        &p.place,
                        "limn renders in RGB: a spectrum must be a single value here \
                             (give colours as <rgb>)",
                    ))
                }
            },
            Some(p) => return Err(type_error(o, p, "an <rgb>")),
        };
        Ok(c)
    }

    fn transform(&self, o: &Object, name: &str) -> Result<DMat4> {
        let m = self.typed(o, name, "a <transform>", |v| match v {
            Value::Transform(m) => Some(*m),
            _ => None,
        })?;
        Ok(m.unwrap_or(DMat4::IDENTITY))
    }

    fn place_of(&self, o: &Object, name: &str) -> Place {
        o.prop(name)
            .map_or_else(|| o.place.clone(), |p| p.place.clone())
    }

    fn integrator(&mut self, o: &Object, r: &mut RenderSettings) -> Result<()> {
        match o.plugin.as_str() {
            "path" => {
                self.leaf(o, &["max_depth", "rr_depth", "hide_emitters"])?;
                r.max_depth = self.max_depth(o)?;
                r.rr_depth = self.rr_depth(o)?;
            }
            // Emitter sampling and BSDF sampling at the first hit, combined
            // by MIS: the path tracer at depth 2 has the same estimator.
            "direct" => {
                self.leaf(
                    o,
                    &[
                        "shading_samples",
                        "emitter_samples",
                        "bsdf_samples",
                        "hide_emitters",
                    ],
                )?;
                for k in ["shading_samples", "emitter_samples", "bsdf_samples"] {
                    if self.integer(o, k, 1)? != 1 {
                        return Err(error(
                            &self.place_of(o, k),
                            format!("`{k}` other than 1 is not supported (limn takes one sample of each)"),
                        ));
                    }
                }
                r.max_depth = 2;
            }
            _ => return Err(refused(o, "the path and direct integrators")),
        }
        r.hide_emitters = self.boolean(o, "hide_emitters", false)?;
        Ok(())
    }

    fn max_depth(&self, o: &Object) -> Result<i32> {
        let d = self.integer(o, "max_depth", -1)?;
        match i32::try_from(d) {
            Ok(d) if d == -1 || d >= 1 => Ok(d),
            _ => Err(error(
                &self.place_of(o, "max_depth"),
                format!("max_depth must be -1 (unbounded) or at least 1, got {d}"),
            )),
        }
    }

    fn rr_depth(&self, o: &Object) -> Result<u32> {
        let d = self.integer(o, "rr_depth", 5)?;
        u32::try_from(d).ok().filter(|&d| d >= 1).ok_or_else(|| {
            error(
                &self.place_of(o, "rr_depth"),
                format!("rr_depth must be at least 1, got {d}"),
            )
        })
    }

    fn sensor(&mut self, o: &'a Object, r: &mut RenderSettings) -> Result<CameraDesc> {
        if o.plugin != "perspective" {
            return Err(refused(o, "the perspective sensor"));
        }
        self.known(
            o,
            &[
                "fov",
                "fov_axis",
                "focal_length",
                "to_world",
                "near_clip",
                "far_clip",
                "focus_distance",
                "shutter_open",
                "shutter_close",
            ],
        )?;
        // Mitsuba's defaults where the sensor names no film or sampler:
        // hdrfilm at 768 × 576 with its gaussian filter, 4 samples.
        r.width = 768;
        r.height = 576;
        r.filter = FilterKind::Gaussian;
        r.spp = 4;
        for c in self.children(o)? {
            match c.tag.as_str() {
                "film" => self.film(c, r)?,
                "sampler" => self.sampler(c, r)?,
                _ => return Err(refused_tag(c)),
            }
        }
        let (fov, axis) = match (o.prop("fov"), o.prop("focal_length")) {
            (Some(_), Some(p)) => {
                return Err(error(&p.place, "give either fov or focal_length, not both"))
            }
            (Some(_), None) => {
                let fov = self.float(o, "fov", 0.0)?;
                let axis = match self
                    .string(o, "fov_axis")?
                    .map(|s| s.to_ascii_lowercase())
                    .as_deref()
                {
                    None | Some("x") => FovAxis::X,
                    Some("y") => FovAxis::Y,
                    Some("diagonal") => FovAxis::Diagonal,
                    Some("smaller") => FovAxis::Smaller,
                    Some("larger") => FovAxis::Larger,
                    Some(a) => {
                        return Err(error(
                            &self.place_of(o, "fov_axis"),
                            format!(
                                "fov_axis is one of x, y, diagonal, smaller, larger, not \"{}\"",
                                clip(a, MAX_QUOTED)
                            ),
                        ))
                    }
                };
                (fov, axis)
            }
            (None, _) => {
                let f = self
                    .string(o, "focal_length")?
                    .unwrap_or_else(|| "50mm".into());
                let mm = f.trim().strip_suffix("mm").unwrap_or(f.trim());
                let mm = mm
                    .parse::<f64>()
                    .ok()
                    .filter(|x| *x > 0.0 && x.is_finite())
                    .ok_or_else(|| {
                        error(
                            &self.place_of(o, "focal_length"),
                            format!(
                                "focal_length is a length like \"50mm\", not \"{}\"",
                                clip(&f, MAX_QUOTED)
                            ),
                        )
                    })?;
                // The diagonal of a 36 × 24 mm frame.
                let fov = 2.0
                    * ((36.0f64 * 36.0 + 24.0 * 24.0).sqrt() / (2.0 * mm))
                        .atan()
                        .to_degrees();
                (fov, FovAxis::Diagonal)
            }
        };
        if !(fov > 0.0 && fov < 180.0) {
            return Err(error(
                &self.place_of(o, "fov"),
                format!("the field of view must lie in (0, 180) degrees, got {fov}"),
            ));
        }
        let near = self.float(o, "near_clip", 1e-2)?;
        let far = self.float(o, "far_clip", 1e4)?;
        if !(near > 0.0 && far > near) {
            return Err(error(
                &self.place_of(o, "near_clip"),
                format!("near_clip must be positive and below far_clip, got {near} and {far}"),
            ));
        }
        let m = self.transform(o, "to_world")?;
        let lin = DMat3::from_mat4(m);
        let (left, up, fwd) = (lin.x_axis, lin.y_axis, lin.z_axis);
        let unit = |v: DVec3| (v.length() - 1.0).abs() < 1e-6;
        let rigid = unit(left)
            && unit(up)
            && unit(fwd)
            && left.dot(up).abs() < 1e-6
            && up.dot(fwd).abs() < 1e-6
            && left.dot(fwd).abs() < 1e-6;
        if !rigid {
            return Err(error(
                &self.place_of(o, "to_world"),
                "the camera's to_world must be a rotation and a translation (Mitsuba refuses \
                 scale there too)",
            ));
        }
        if lin.determinant() < 0.0 {
            return Err(error(
                &self.place_of(o, "to_world"),
                "the camera's to_world mirrors the image, which limn's camera cannot do",
            ));
        }
        let eye = m.w_axis.truncate();
        Ok(CameraDesc {
            eye,
            look_at: eye + fwd,
            up,
            fov,
            fov_axis: axis,
            clip: Some((near, far)),
        })
    }

    fn film(&mut self, o: &'a Object, r: &mut RenderSettings) -> Result<()> {
        if o.plugin != "hdrfilm" {
            return Err(refused(o, "the hdrfilm film"));
        }
        self.known(
            o,
            &[
                "width",
                "height",
                "pixel_format",
                "component_format",
                "file_format",
            ],
        )?;
        for (k, default, out) in [("width", 768, &mut r.width), ("height", 576, &mut r.height)] {
            let v = self.integer(o, k, default)?;
            *out = u32::try_from(v).ok().filter(|&v| v >= 1).ok_or_else(|| {
                error(
                    &self.place_of(o, k),
                    format!("{k} must be at least 1, got {v}"),
                )
            })?;
        }
        r.filter = FilterKind::Gaussian;
        for c in self.children(o)? {
            if c.tag != "rfilter" {
                return Err(refused_tag(c));
            }
            r.filter = match c.plugin.as_str() {
                "box" => {
                    self.leaf(c, &[])?;
                    FilterKind::Box
                }
                "gaussian" => {
                    self.leaf(c, &["stddev"])?;
                    let s = self.float(c, "stddev", 0.5)?;
                    if s != 0.5 {
                        return Err(error(
                            &self.place_of(c, "stddev"),
                            format!("limn's gaussian filter has stddev 0.5, not {s}"),
                        ));
                    }
                    FilterKind::Gaussian
                }
                "tent" => {
                    self.leaf(c, &["radius"])?;
                    let r = self.float(c, "radius", 1.0)?;
                    if r != 1.0 {
                        return Err(error(
                            &self.place_of(c, "radius"),
                            format!("limn's tent filter has radius 1, not {r}"),
                        ));
                    }
                    FilterKind::Tent
                }
                _ => return Err(refused(c, "the box, gaussian and tent filters")),
            };
        }
        Ok(())
    }

    fn sampler(&mut self, o: &Object, r: &mut RenderSettings) -> Result<()> {
        const SAMPLERS: &[&str] = &[
            "independent",
            "stratified",
            "multijitter",
            "orthogonal",
            "ldsampler",
        ];
        if !SAMPLERS.contains(&o.plugin.as_str()) {
            return Err(refused(o, "samplers through their sample count"));
        }
        self.leaf(o, &["sample_count", "seed", "jitter", "strength"])?;
        let n = self.integer(o, "sample_count", 4)?;
        r.spp = u32::try_from(n).ok().filter(|&n| n >= 1).ok_or_else(|| {
            error(
                &self.place_of(o, "sample_count"),
                format!("sample_count must be at least 1, got {n}"),
            )
        })?;
        let seed = self.integer(o, "seed", 0)?;
        r.seed = u64::try_from(seed).map_err(|_| {
            error(
                &self.place_of(o, "seed"),
                format!("seed must be at least 0, got {seed}"),
            )
        })?;
        Ok(())
    }

    fn point_light(&mut self, o: &Object) -> Result<PointLightDesc> {
        self.leaf(o, &["position", "to_world", "intensity"])?;
        let position = match (o.prop("position"), o.prop("to_world")) {
            (Some(_), Some(p)) => {
                return Err(error(
                    &p.place,
                    "give either position or to_world, not both",
                ))
            }
            (Some(_), None) => self.point(o, "position")?.unwrap_or_default(),
            (None, _) => self.transform(o, "to_world")?.w_axis.truncate(),
        };
        let intensity = self.rgb(o, "intensity", DVec3::ONE)?;
        non_negative(o, "intensity", intensity, &self.place_of(o, "intensity"))?;
        Ok(PointLightDesc {
            position,
            intensity,
        })
    }

    fn shape(&mut self, o: &'a Object, index: usize) -> Result<ShapeDesc> {
        let mut bsdf = None;
        let mut emitter = None;
        for c in self.children(o)? {
            match c.tag.as_str() {
                "bsdf" if bsdf.is_some() => {
                    return Err(error(&c.place, "the shape has a second BSDF"))
                }
                "bsdf" => bsdf = Some(c),
                "emitter" if emitter.is_some() => {
                    return Err(error(&c.place, "the shape has a second emitter"))
                }
                "emitter" if c.plugin == "area" => emitter = Some(c),
                "emitter" => {
                    return Err(error(
                        &c.place,
                        format!(
                            "{} cannot be attached to a shape; only area emitters can",
                            what(c)
                        ),
                    ))
                }
                _ => return Err(refused_tag(c)),
            }
        }
        // Mitsuba flips an OBJ's v unless told not to (its bitmaps' v = 0
        // is the top row); other shapes keep their uvs.
        let flip_v = o.plugin == "obj" && self.boolean(o, "flip_tex_coords", true)?;
        let material = match bsdf {
            Some(b) => self.material(b, flip_v)?,
            None => {
                // Mitsuba's default BSDF: one-sided diffuse, reflectance
                // 0.5, or 0 on a shape that emits.
                let r = if emitter.is_some() { 0.0 } else { 0.5 };
                self.materials.push(MaterialDesc::Diffuse {
                    reflectance: TextureDesc::Constant(DVec3::splat(r)),
                    one_sided: true,
                });
                self.materials.len() - 1
            }
        };
        let emission = match emitter {
            Some(e) => {
                self.leaf(e, &["radiance"])?;
                if e.prop("radiance").is_none() {
                    return Err(error(&e.place, "the area emitter needs a radiance"));
                }
                let c = self.rgb(e, "radiance", DVec3::ZERO)?;
                non_negative(e, "radiance", c, &self.place_of(e, "radiance"))?;
                self.attached.insert(e as *const _);
                Some(c)
            }
            None => None,
        };
        let name = o
            .id
            .clone()
            .unwrap_or_else(|| format!("shape {} ({})", index + 1, clip(&o.plugin, MAX_QUOTED)));
        // A disk turns over by mirroring its local z, as Mitsuba does it.
        let flip_disk = o.plugin == "disk" && self.boolean(o, "flip_normals", false)?;
        if !flip_disk && self.boolean(o, "flip_normals", false)? {
            return Err(error(
                &self.place_of(o, "flip_normals"),
                "flip_normals is not supported",
            ));
        }
        let transform = self.transform(o, "to_world")?;
        let geometry = match o.plugin.as_str() {
            "obj" | "ply" => {
                let mut names = vec!["filename", "to_world", "face_normals", "flip_normals"];
                if o.plugin == "obj" {
                    names.push("flip_tex_coords");
                }
                self.known(o, &names)?;
                let file = self
                    .string(o, "filename")?
                    .ok_or_else(|| error(&o.place, format!("{} needs a filename", what(o))))?;
                let ext = Path::new(&file)
                    .extension()
                    .and_then(|e| e.to_str())
                    .unwrap_or("");
                if !ext.eq_ignore_ascii_case(&o.plugin) {
                    return Err(error(
                        &self.place_of(o, "filename"),
                        format!(
                            "{} reads .{} files, not {}",
                            what(o),
                            o.plugin,
                            clip(&file, MAX_QUOTED)
                        ),
                    ));
                }
                let normals = if self.boolean(o, "face_normals", false)? {
                    NormalsMode::Flat
                } else {
                    // The file's vertex normals, else Mitsuba's computed
                    // ones (weighted by the corners' angles).
                    NormalsMode::FileElseAngleWeighted
                };
                GeometryDesc::Mesh {
                    source: MeshSource::File {
                        path: self.resolve_file(&file),
                        place: self.place_of(o, "filename"),
                    },
                    transform,
                    normals,
                    subdivision: None,
                }
            }
            "serialized" => {
                self.known(
                    o,
                    &[
                        "filename",
                        "shape_index",
                        "to_world",
                        "face_normals",
                        "flip_normals",
                    ],
                )?;
                let file = self
                    .string(o, "filename")?
                    .ok_or_else(|| error(&o.place, "the serialized shape needs a filename"))?;
                let index = self.integer(o, "shape_index", 0)?;
                let index = u32::try_from(index).map_err(|_| {
                    error(
                        &self.place_of(o, "shape_index"),
                        format!("shape_index must be ≥ 0, got {index}"),
                    )
                })?;
                let path = self.resolve_file(&file);
                let place = self.place_of(o, "filename");
                let data = crate::files::read_regular_file(&path).map_err(|e| {
                    Error::input(format!("cannot read the serialized mesh: {e}"))
                        .in_file(&path)
                        .with_place(&place)
                })?;
                let max = crate::scene::limits::max_triangles(false);
                let mesh =
                    crate::scene::mitsuba::serialized::load_serialized(&path, &data, index, max)?;
                let normals = if self.boolean(o, "face_normals", false)? {
                    NormalsMode::Flat
                } else {
                    NormalsMode::FileElseAngleWeighted
                };
                GeometryDesc::Mesh {
                    source: MeshSource::Inline(mesh),
                    transform,
                    normals,
                    subdivision: None,
                }
            }
            "rectangle" => {
                self.known(o, &["to_world", "flip_normals"])?;
                GeometryDesc::Rectangle { transform }
            }
            "disk" => {
                self.known(o, &["to_world", "flip_normals"])?;
                let transform = if flip_disk {
                    transform * DMat4::from_scale(glam::DVec3::new(1.0, 1.0, -1.0))
                } else {
                    transform
                };
                let det = transform.determinant();
                if !(det != 0.0 && det.is_finite()) {
                    return Err(error(
                        &self.place_of(o, "to_world"),
                        "a disk's to_world must be invertible",
                    ));
                }
                GeometryDesc::Disk { transform }
            }
            "cube" => {
                self.known(o, &["to_world", "flip_normals"])?;
                if self.materials[material]
                    .texture()
                    .is_some_and(|t| !matches!(t, TextureDesc::Constant(_)))
                {
                    return Err(error(
                        &o.place,
                        "a textured cube is not supported (limn's cube has no texture coordinates)",
                    ));
                }
                if self.materials[material].is_anisotropic() {
                    return Err(error(
                        &o.place,
                        "an anisotropic BSDF on a cube is not supported (limn's cube has no \
                         texture coordinates, which Mitsuba's tangents follow)",
                    ));
                }
                GeometryDesc::Mesh {
                    source: MeshSource::Inline(cube()),
                    transform,
                    normals: NormalsMode::Flat,
                    subdivision: None,
                }
            }
            "sphere" => {
                self.known(o, &["center", "radius", "to_world", "flip_normals"])?;
                let center = self.point(o, "center")?.unwrap_or_default();
                let radius = self.float(o, "radius", 1.0)?;
                // Mitsuba places the unit sphere by to_world · T(center) · S(radius).
                let lin = DMat3::from_mat4(transform);
                let s = lin.x_axis.length();
                let similar = [lin.y_axis, lin.z_axis]
                    .iter()
                    .all(|a| (a.length() - s).abs() <= 1e-9 * s.max(1.0))
                    && lin.x_axis.dot(lin.y_axis).abs() <= 1e-9 * s * s
                    && lin.y_axis.dot(lin.z_axis).abs() <= 1e-9 * s * s
                    && lin.x_axis.dot(lin.z_axis).abs() <= 1e-9 * s * s;
                if !similar || !(s > 0.0) {
                    return Err(error(
                        &self.place_of(o, "to_world"),
                        "a sphere's to_world must scale all axes alike (limn's spheres are round)",
                    ));
                }
                // Mitsuba's ∂p/∂u circles the sphere's own z axis, limn's
                // the scene's z axis.
                if self.materials[material].is_anisotropic()
                    && (lin.z_axis / s).cross(DVec3::Z).length() > 1e-9
                {
                    return Err(error(
                        &self.place_of(o, "to_world"),
                        "a sphere with an anisotropic BSDF must keep its z axis (to_world may \
                         turn it about z only): limn's sphere tangents circle the scene's z axis",
                    ));
                }
                let r = radius * s;
                if !(r > 0.0 && r.is_finite()) {
                    return Err(error(
                        &self.place_of(o, "radius"),
                        format!("the sphere's radius must be positive, got {r}"),
                    ));
                }
                GeometryDesc::Sphere {
                    center: transform.transform_point3(center),
                    radius: r,
                }
            }
            _ => return Err(refused(o, SHAPES)),
        };
        Ok(ShapeDesc {
            name,
            material,
            emission,
            geometry,
        })
    }

    /// The material index of BSDF `b` on a shape that flips v or not,
    /// made once per BSDF object and flip.
    fn material(&mut self, b: &'a Object, flip_v: bool) -> Result<usize> {
        let key = (b as *const Object, flip_v);
        if let Some(&i) = self.material_of.get(&key) {
            return Ok(i);
        }
        let m = self.bsdf(b, false, flip_v)?;
        // Without a texture the flip changes nothing: one material for both.
        let varies = m
            .texture()
            .is_some_and(|t| !matches!(t, TextureDesc::Constant(_)));
        let i = match self.material_of.get(&(key.0, !flip_v)) {
            Some(&i) if !varies => i,
            _ => {
                self.materials.push(m);
                self.materials.len() - 1
            }
        };
        self.material_of.insert(key, i);
        Ok(i)
    }

    fn bsdf(&mut self, b: &'a Object, two_sided: bool, flip_v: bool) -> Result<MaterialDesc> {
        let one_sided = !two_sided;
        Ok(match b.plugin.as_str() {
            "twosided" => {
                self.known(b, &[])?;
                let inner = self.children(b)?;
                match inner[..] {
                    [i] if i.tag == "bsdf" => self.bsdf(i, true, flip_v)?,
                    [_, _] => {
                        return Err(error(
                            &b.place,
                            "a twosided BSDF with a different BSDF on each side is not supported",
                        ))
                    }
                    _ => return Err(error(&b.place, "a twosided BSDF holds one BSDF")),
                }
            }
            "diffuse" => {
                self.known(b, &["reflectance"])?;
                self.textures_only_for(b, &["reflectance"])?;
                MaterialDesc::Diffuse {
                    reflectance: self.colour(b, "reflectance", DVec3::splat(0.5), flip_v)?,
                    one_sided,
                }
            }
            "conductor" | "roughconductor" => {
                let rough = b.plugin == "roughconductor";
                let mut names = vec!["material", "eta", "k", "specular_reflectance"];
                if rough {
                    names.extend(MICROFACET_PARAMS);
                }
                self.leaf(b, &names)?;
                let specular_reflectance = self.rgb(b, "specular_reflectance", DVec3::ONE)?;
                non_negative(
                    b,
                    "specular_reflectance",
                    specular_reflectance,
                    &self.place_of(b, "specular_reflectance"),
                )?;
                // Mitsuba: eta and k (defaults 0 and 1, a perfect mirror)
                // unless a named preset is given, never both.
                let (eta, k) = match self.string(b, "material")?.as_deref() {
                    None | Some("none") => (
                        self.rgb(b, "eta", DVec3::ZERO)?,
                        self.rgb(b, "k", DVec3::ONE)?,
                    ),
                    Some(_) if b.prop("eta").is_some() || b.prop("k").is_some() => {
                        return Err(error(
                            &self.place_of(b, "material"),
                            "give a conductor either eta and k or a material, not both",
                        ))
                    }
                    Some(m) => {
                        let (_, eta, k) = super::presets::CONDUCTOR_PRESETS
                            .iter()
                            .find(|(n, _, _)| *n == m)
                            .ok_or_else(|| {
                                error(
                                    &self.place_of(b, "material"),
                                    format!(
                                        "unknown conductor preset \"{}\" (Mitsuba's: none, {})",
                                        clip(m, MAX_QUOTED),
                                        super::presets::CONDUCTOR_PRESETS
                                            .iter()
                                            .map(|p| p.0)
                                            .collect::<Vec<_>>()
                                            .join(", ")
                                    ),
                                )
                            })?;
                        (DVec3::from_array(*eta), DVec3::from_array(*k))
                    }
                };
                non_negative(b, "eta", eta, &self.place_of(b, "eta"))?;
                non_negative(b, "k", k, &self.place_of(b, "k"))?;
                let (alpha_u, alpha_v, distribution) = if rough {
                    self.microfacet(b)?
                } else {
                    (0.0, 0.0, Distribution::Ggx)
                };
                MaterialDesc::Conductor {
                    eta,
                    k,
                    alpha_u,
                    alpha_v,
                    distribution,
                    specular_reflectance,
                    one_sided,
                }
            }
            "dielectric" => {
                self.leaf(
                    b,
                    &[
                        "int_ior",
                        "ext_ior",
                        "specular_reflectance",
                        "specular_transmittance",
                    ],
                )?;
                for k in ["specular_reflectance", "specular_transmittance"] {
                    if self.rgb(b, k, DVec3::ONE)? != DVec3::ONE {
                        return Err(error(
                            &self.place_of(b, k),
                            format!("{k} other than 1 is not supported"),
                        ));
                    }
                }
                let ior = self.ior(b, "int_ior", 1.5046)?;
                let ext_ior = self.ior(b, "ext_ior", 1.000277)?;
                MaterialDesc::Dielectric { ior, ext_ior }
            }
            "plastic" | "roughplastic" => {
                let rough = b.plugin == "roughplastic";
                let mut names = vec![
                    "diffuse_reflectance",
                    "specular_reflectance",
                    "int_ior",
                    "ext_ior",
                    "nonlinear",
                ];
                if rough {
                    names.extend(MICROFACET_PARAMS);
                }
                self.known(b, &names)?;
                self.textures_only_for(b, &["diffuse_reflectance"])?;
                let reflectance =
                    self.colour(b, "diffuse_reflectance", DVec3::splat(0.5), flip_v)?;
                let specular_reflectance = self.rgb(b, "specular_reflectance", DVec3::ONE)?;
                non_negative(
                    b,
                    "specular_reflectance",
                    specular_reflectance,
                    &self.place_of(b, "specular_reflectance"),
                )?;
                let ior = self.ior(b, "int_ior", 1.49)?;
                let ext_ior = self.ior(b, "ext_ior", 1.000277)?;
                if ior == ext_ior {
                    return Err(error(
                        &self.place_of(b, "int_ior"),
                        "the interior and exterior indices of refraction must differ",
                    ));
                }
                let (roughness, distribution) = if rough {
                    let (alpha_u, alpha_v, distribution) = self.microfacet(b)?;
                    if alpha_u != alpha_v {
                        return Err(error(
                            &self.place_of(b, "alpha_u"),
                            "anisotropic roughness (alpha_u ≠ alpha_v) on a roughplastic: \
                             Mitsuba's roughplastic refuses it too",
                        ));
                    }
                    (alpha_u, distribution)
                } else {
                    (0.0, Distribution::Ggx)
                };
                MaterialDesc::Plastic {
                    reflectance,
                    ior,
                    ext_ior,
                    roughness,
                    distribution,
                    specular_reflectance,
                    nonlinear: self.boolean(b, "nonlinear", false)?,
                    one_sided,
                }
            }
            // Its closest model is the smooth dielectric of the same
            // indices (the roughness is what is lost).
            "roughdielectric" => {
                self.substitute(refused(b, BSDFS), "a smooth dielectric of its indices")?;
                MaterialDesc::Dielectric {
                    ior: self.ior(b, "int_ior", 1.5046)?,
                    ext_ior: self.ior(b, "ext_ior", 1.000277)?,
                }
            }
            _ => {
                self.substitute(refused(b, BSDFS), "a diffuse BSDF of its colour")?;
                MaterialDesc::Diffuse {
                    reflectance: TextureDesc::Constant(self.closest_colour(b)),
                    one_sided,
                }
            }
        })
    }

    /// The colour a BSDF limn does not model shows most: its first RGB
    /// reflectance-like parameter, else Mitsuba's diffuse default, 0.5.
    fn closest_colour(&self, b: &Object) -> DVec3 {
        [
            "reflectance",
            "base_color",
            "diffuse_reflectance",
            "specular_reflectance",
        ]
        .iter()
        .find_map(|n| match b.prop(n) {
            Some(Property {
                value: Value::Rgb(c),
                ..
            }) => Some(*c),
            Some(Property {
                value: Value::Float(f),
                ..
            }) => Some(DVec3::splat(*f)),
            _ => None,
        })
        .unwrap_or(DVec3::splat(0.5))
    }

    /// A rough BSDF's microfacets (α_u, α_v, distribution): Mitsuba's
    /// `distribution` (default beckmann), and `alpha` (default 0.1) or
    /// `alpha_u` and `alpha_v` (both or neither, and not with `alpha`, as
    /// Mitsuba requires), each floored at 1e-4 as Mitsuba floors it;
    /// `sample_visible` changes only the noise.
    fn microfacet(&self, b: &Object) -> Result<(f64, f64, Distribution)> {
        // Mitsuba lower-cases the distribution's name.
        let distribution = self.named(
            b,
            "distribution",
            "beckmann",
            str::to_ascii_lowercase,
            &[
                ("beckmann", Distribution::Beckmann),
                ("ggx", Distribution::Ggx),
            ],
        )?;
        self.boolean(b, "sample_visible", true)?;
        let alpha = self.float(b, "alpha", 0.1)?;
        let (au, av) = (
            self.float(b, "alpha_u", alpha)?,
            self.float(b, "alpha_v", alpha)?,
        );
        for (name, a) in [("alpha_u", au), ("alpha_v", av)] {
            if !(a >= 0.0 && a.is_finite()) {
                let key = if b.prop(name).is_some() {
                    name
                } else {
                    "alpha"
                };
                return Err(error(
                    &self.place_of(b, key),
                    format!("{key} must be a finite number ≥ 0, got {a}"),
                ));
            }
        }
        match (b.prop("alpha_u"), b.prop("alpha_v")) {
            (Some(p), None) | (None, Some(p)) => {
                return Err(error(
                    &p.place,
                    "give both alpha_u and alpha_v (Mitsuba refuses one without the other)",
                ))
            }
            (Some(p), Some(_)) if b.prop("alpha").is_some() => {
                return Err(error(
                    &p.place,
                    "give either alpha or alpha_u and alpha_v, not both (Mitsuba refuses both)",
                ))
            }
            _ => {}
        }
        Ok((au.max(1e-4), av.max(1e-4), distribution))
    }

    /// Refuse a nested or referenced object of BSDF `b` other than a
    /// texture for one of `params`.
    fn textures_only_for(&self, b: &Object, params: &[&str]) -> Result<()> {
        for c in &b.children {
            let (name, place) = (c.name(), c.place());
            let inner = self.resolve(c)?;
            let ok = inner.tag == "texture" && name.is_some_and(|n| params.contains(&n));
            if !ok {
                return Err(error(
                    place,
                    format!(
                        "{} holds a {} {}{}: it reads a texture only for {}",
                        what(b),
                        clip(&inner.plugin, MAX_QUOTED),
                        inner.tag,
                        name.map(|n| format!(" as `{}`", clip(n, MAX_QUOTED)))
                            .unwrap_or_default(),
                        params.join(", ")
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Colour parameter `name` of `b`: a texture nested in it or referred
    /// to under that name, else an `<rgb>` or `<float>` in [0, 1].
    /// `flip_v`: the shape's uvs are Mitsuba's with v flipped (an OBJ).
    fn colour(
        &mut self,
        b: &'a Object,
        name: &str,
        default: DVec3,
        flip_v: bool,
    ) -> Result<TextureDesc> {
        let child = b.children.iter().find(|c| c.name() == Some(name));
        let Some(c) = child else {
            let c = self.rgb(b, name, default)?;
            unit_interval(b, name, c, &self.place_of(b, name))?;
            return Ok(TextureDesc::Constant(c));
        };
        let t = self.resolve(c)?;
        if let Some(p) = b.prop(name) {
            return Err(error(
                &p.place,
                format!(
                    "`{}` is given both as a value and as a texture",
                    clip(name, MAX_QUOTED)
                ),
            ));
        }
        self.texture(t, flip_v)
    }

    /// A checkerboard or bitmap texture, mapped onto limn's uv: limn reads
    /// a texture at uv·scale + offset, Mitsuba at to_uv·uv (scale and
    /// translation only), with a checkerboard's squares ½ wide and a
    /// bitmap's v = 0 its top row (limn's: the bottom row).
    fn texture(&mut self, t: &'a Object, flip_v: bool) -> Result<TextureDesc> {
        let to_uv = |im: &Self| -> Result<(DVec2, DVec2)> {
            let m = im.transform(t, "to_uv")?;
            // The 2D affine part Mitsuba keeps: rows and columns x, y, w.
            let (a, d) = (m.x_axis.x, m.y_axis.y);
            let (tx, ty) = (m.w_axis.x, m.w_axis.y);
            if m.y_axis.x != 0.0 || m.x_axis.y != 0.0 || a == 0.0 || d == 0.0 {
                return Err(error(
                    &im.place_of(t, "to_uv"),
                    "a to_uv that rotates, shears or collapses the texture is not supported \
                     (limn maps textures by a scale and an offset)",
                ));
            }
            Ok((DVec2::new(a, d), DVec2::new(tx, ty)))
        };
        match t.plugin.as_str() {
            "checkerboard" => {
                self.leaf(t, &["color0", "color1", "to_uv"])?;
                let c0 = self.rgb(t, "color0", DVec3::splat(0.4))?;
                let c1 = self.rgb(t, "color1", DVec3::splat(0.2))?;
                unit_interval(t, "color0", c0, &self.place_of(t, "color0"))?;
                unit_interval(t, "color1", c1, &self.place_of(t, "color1"))?;
                let (s, o) = to_uv(self)?;
                // Mitsuba's square index along u is floor(2u'), u' = a·u + tx.
                let (sv, ov) = if flip_v {
                    (-2.0 * s.y, 2.0 * (s.y + o.y))
                } else {
                    (2.0 * s.y, 2.0 * o.y)
                };
                Ok(TextureDesc::Checkerboard {
                    color0: c0,
                    color1: c1,
                    scale: DVec2::new(2.0 * s.x, sv),
                    offset: DVec2::new(2.0 * o.x, ov),
                })
            }
            "bitmap" => {
                self.leaf(t, &["filename", "filter_type", "wrap_mode", "raw", "to_uv"])?;
                let file = self
                    .string(t, "filename")?
                    .ok_or_else(|| error(&t.place, "the bitmap texture needs a filename"))?;
                let wrap = self.named(
                    t,
                    "wrap_mode",
                    "repeat",
                    str::to_owned,
                    &[
                        ("repeat", WrapMode::Repeat),
                        ("mirror", WrapMode::Mirror),
                        ("clamp", WrapMode::Clamp),
                    ],
                )?;
                let filter = self
                    .named(
                        t,
                        "filter_type",
                        "bilinear",
                        str::to_owned,
                        &[("bilinear", "bilinear"), ("nearest", "nearest")],
                    )?
                    .to_owned();
                self.bitmap_filters.push((filter, t.place.clone()));
                // Mitsuba's `raw`: no sRGB decoding (EXR and HDR are
                // linear anyway).
                let raw = self.boolean(t, "raw", false)?;
                let (s, o) = to_uv(self)?;
                // limn's v = 1 − Mitsuba's, whose v' = d·v + ty (d·(1 − v)
                // + ty on a flipped shape).
                let (sv, ov) = if flip_v {
                    (s.y, 1.0 - s.y - o.y)
                } else {
                    (-s.y, 1.0 - o.y)
                };
                Ok(TextureDesc::Image {
                    file: self.resolve_file(&file),
                    place: self.place_of(t, "filename"),
                    scale: DVec2::new(s.x, sv),
                    offset: DVec2::new(o.x, ov),
                    wrap,
                    raw,
                })
            }
            _ => Err(refused(t, "checkerboard and bitmap textures")),
        }
    }

    /// An `envmap` emitter: its image, scale and rotation.
    fn envmap(&self, o: &Object) -> Result<EnvironmentMapDesc> {
        self.leaf(o, &["filename", "scale", "to_world", "mis_compensation"])?;
        if self.boolean(o, "mis_compensation", false)? {
            return Err(error(
                &self.place_of(o, "mis_compensation"),
                "mis_compensation = true is not supported (limn samples the map by its \
                 luminance)",
            ));
        }
        let file = self
            .string(o, "filename")?
            .ok_or_else(|| error(&o.place, "the envmap emitter needs a filename"))?;
        let scale = self.float(o, "scale", 1.0)?;
        if !(scale >= 0.0 && scale.is_finite()) {
            return Err(error(
                &self.place_of(o, "scale"),
                format!("the envmap's scale must be a finite number ≥ 0, got {scale}"),
            ));
        }
        let to_world = DMat3::from_mat4(self.transform(o, "to_world")?);
        if !is_rotation(&to_world) {
            return Err(error(
                &self.place_of(o, "to_world"),
                "the envmap's to_world must be a rotation (limn turns the map; it does not \
                 scale, shear or mirror it)",
            ));
        }
        Ok(EnvironmentMapDesc {
            file: self.resolve_file(&file),
            place: self.place_of(o, "filename"),
            scale,
            to_world,
        })
    }

    /// An index of refraction: a number or one of Mitsuba's names.
    fn ior(&self, b: &Object, name: &str, default: f64) -> Result<f64> {
        let place = self.place_of(b, name);
        let x = match b.prop(name) {
            None => default,
            Some(Property {
                value: Value::String(s),
                ..
            }) => {
                let key = s.trim().to_ascii_lowercase();
                NAMED_IORS
                    .iter()
                    .find(|(n, _)| *n == key)
                    .map(|(_, v)| *v)
                    .ok_or_else(|| {
                        error(
                            &place,
                            format!(
                                "unknown index of refraction \"{}\" (Mitsuba's names: {})",
                                clip(s, MAX_QUOTED),
                                NAMED_IORS
                                    .iter()
                                    .map(|(n, _)| *n)
                                    .collect::<Vec<_>>()
                                    .join(", ")
                            ),
                        )
                    })?
            }
            Some(_) => self.float(b, name, default)?,
        };
        if !(x >= 1.0 && x.is_finite()) {
            return Err(error(&place, format!("{name} must be at least 1, got {x}")));
        }
        Ok(x)
    }
}

fn type_error(o: &Object, p: &Property, want: &str) -> Error {
    error(
        &p.place,
        format!(
            "`{}` of {} must be {want}",
            clip(&p.name, MAX_QUOTED),
            what(o)
        ),
    )
}

fn non_negative(o: &Object, name: &str, c: DVec3, place: &Place) -> Result<()> {
    if c.min_element() >= 0.0 && c.is_finite() {
        return Ok(());
    }
    Err(error(
        place,
        format!("`{name}` of {} must be non-negative, got {c}", what(o)),
    ))
}

fn unit_interval(o: &Object, name: &str, c: DVec3, place: &Place) -> Result<()> {
    if c.min_element() >= 0.0 && c.max_element() <= 1.0 {
        return Ok(());
    }
    Err(error(
        place,
        format!("`{name}` of {} must lie in [0, 1], got {c}", what(o)),
    ))
}

/// Mitsuba's `cube`: [-1, 1]³, faces outward, shaded flat.
fn cube() -> MeshData {
    let positions = (0..8)
        .map(|i| {
            DVec3::new(
                if i & 1 != 0 { 1.0 } else { -1.0 },
                if i & 2 != 0 { 1.0 } else { -1.0 },
                if i & 4 != 0 { 1.0 } else { -1.0 },
            )
        })
        .collect();
    let triangles = vec![
        [0, 2, 3],
        [0, 3, 1],
        [4, 5, 7],
        [4, 7, 6],
        [0, 1, 5],
        [0, 5, 4],
        [2, 6, 7],
        [2, 7, 3],
        [0, 4, 6],
        [0, 6, 2],
        [1, 3, 7],
        [1, 7, 5],
    ];
    MeshData {
        positions,
        triangles,
        ..MeshData::default()
    }
}
