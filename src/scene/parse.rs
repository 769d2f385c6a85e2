//! TOML → validated [`SceneDescription`], following `docs/scene-format.md`.
//!
//! Two reads of the text: first into a generic tree that keeps the span of
//! every key and value ([`tree::Node`]), which only fails on TOML syntax;
//! then into the serde schema ([`schema`]), which rejects unknown keys and
//! tables of the wrong type. The schema's leaves are checked here, one key
//! at a time, with the key path at hand; the tree gives every error its key
//! path, line and column.
//!
//! Materials are indexed in the order the file defines them (the order of
//! first appearance of their tables).

use super::description::{
    BetaRule, CameraDesc, Crease, Distribution, EnvironmentMapDesc, FilterKind, FovAxis,
    GeometryDesc, IntegratorKind, LightSelection, MaterialDesc, MeshSource, NormalsMode,
    PointLightDesc, RenderSettings, Rgb, SamplerKind, SceneDescription, ShapeDesc, SphereSampling,
    SubdivisionDesc, TextureDesc, TextureFilter, WrapMode, MAX_LIGHT_PATHS,
};
use super::schema::{self, SceneFile};
use super::tree::{self, KeyPath, Node, Value};
use crate::error::{clip, Error, ErrorKind, Place, Result, MAX_QUOTED};
use crate::io::mesh::MeshData;
use glam::{DMat4, DQuat, DVec2, DVec3};
use std::ops::Range;
use std::path::{Path, PathBuf};

/// Read and validate a scene file.
pub fn load_scene(path: &Path) -> Result<SceneDescription> {
    parse_scene_str(&read_scene_text(path)?, path)
}

/// A scene file's text: a regular file, UTF-8 (an error names the line
/// and column where it is not).
pub fn read_scene_text(path: &Path) -> Result<String> {
    let bytes = crate::io::files::read_regular_file(path)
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
    let tree: Node = toml::from_str(text).map_err(|e| syntax_error(text, path, &e))?;
    let cx = Ctx {
        text,
        file: path,
        base: path.parent().unwrap_or(Path::new("")).to_path_buf(),
        tree,
    };
    let doc: SceneFile = toml::from_str(text).map_err(|e| cx.schema_error(&e))?;
    cx.scene(&doc)
}

// -------------------------------------------------------- syntax errors ----

/// A TOML syntax error. Where it sits on a value (an overflowing number,
/// a malformed literal), the key is found by blanking the value out and
/// parsing again.
fn syntax_error(text: &str, file: &Path, e: &toml::de::Error) -> Error {
    let raw = e.message().trim().replace('\n', "; ");
    let mut offset = e.span().map(|s| s.start);
    // The parser may stop inside a literal (`1.2.3` fails at `.3`): take the
    // whole word, and report at its start when it is a value.
    let word_start = offset.map(|o| word_start(text, o));
    let token = word_start.and_then(|o| bad_token(text, o));
    let key = match (word_start, token) {
        (Some(o), Some(t)) => key_of_token(text, o, t),
        _ => None,
    };
    if key.is_some() {
        offset = word_start;
    }
    let message = match token {
        Some(t) if is_overflowing_float(t) => {
            format!(
                "number {} is out of range: every number must be finite",
                clip(t, MAX_QUOTED)
            )
        }
        Some(t) if raw.contains("too large") => {
            format!(
                "integer {} is out of range: integers must fit in 64 bits",
                clip(t, MAX_QUOTED)
            )
        }
        _ => format!("invalid TOML: {raw}"),
    };
    let (line, column) = offset.map(|o| tree::line_col(text, o)).unzip();
    Error {
        kind: ErrorKind::Input,
        place: Place {
            file: Some(file.to_path_buf()),
            key: key.map(|k| k.to_string()),
            line,
            column,
        },
        message,
    }
}

fn is_word_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || "+-._:".contains(c)
}

/// Where the bare word holding byte `offset` starts.
fn word_start(text: &str, offset: usize) -> usize {
    let Some(before) = text.get(..offset) else {
        return offset;
    };
    before
        .char_indices()
        .rev()
        .take_while(|&(_, c)| is_word_char(c))
        .last()
        .map_or(offset, |(i, _)| i)
}

/// The bare word (number, literal, key) starting at `offset`, if any.
fn bad_token(text: &str, offset: usize) -> Option<&str> {
    let rest = text.get(offset..)?;
    let end = rest
        .find(|c: char| c.is_whitespace() || ",]}#=".contains(c))
        .unwrap_or(rest.len());
    let token = &rest[..end];
    let wordy = token.chars().all(is_word_char);
    (!token.is_empty() && wordy).then_some(token)
}

fn is_overflowing_float(token: &str) -> bool {
    let digits = token.replace('_', "");
    // A decimal literal (not `inf`) too large for f64.
    digits
        .trim_start_matches(['+', '-'])
        .starts_with(|c: char| c.is_ascii_digit())
        && digits.parse::<f64>().is_ok_and(f64::is_infinite)
}

/// The key path of the value or key that `token` at `offset` is, found by
/// replacing it with `0` (same length) and parsing again.
fn key_of_token(text: &str, offset: usize, token: &str) -> Option<KeyPath> {
    let end = offset + token.len();
    let mut patched = String::with_capacity(text.len());
    patched.push_str(text.get(..offset)?);
    patched.push('0');
    patched.push_str(&" ".repeat(token.len() - 1));
    patched.push_str(text.get(end..)?);
    let tree: Node = toml::from_str(&patched).ok()?;
    let path = tree::path_at(&tree, offset)?;
    let starts_here = |s: Option<Range<usize>>| s.is_some_and(|s| s.start == offset);
    if starts_here(tree::get(&tree, &path).and_then(|n| n.span.clone())) {
        return Some(path);
    }
    if !token.contains('.') && starts_here(tree::key_span(&tree, &path)) {
        // The token was the key itself (e.g. a duplicate key).
        let mut path = path;
        path.0.pop();
        return Some(path.key(token));
    }
    None
}

// ------------------------------------------------------------ the walk ----

struct Ctx<'a> {
    text: &'a str,
    file: &'a Path,
    /// The scene file's folder, against which paths are resolved.
    base: PathBuf,
    tree: Node,
}

/// What a colour's components must satisfy.
#[derive(Clone, Copy)]
enum Bound {
    NonNegative,
    Unit,
}

impl Bound {
    fn holds(self, x: f64) -> bool {
        match self {
            Bound::NonNegative => x >= 0.0,
            Bound::Unit => (0.0..=1.0).contains(&x),
        }
    }

    fn describe(self) -> &'static str {
        match self {
            Bound::NonNegative => ">= 0",
            Bound::Unit => "in [0, 1]",
        }
    }
}

const COLOUR: &str = "a colour [r, g, b] or a single number";
const VECTOR: &str = "a vector [x, y, z]";

impl Ctx<'_> {
    // ----------------------------------------------------- errors ----

    fn place(&self, path: &KeyPath, span: Option<&Range<usize>>) -> Place {
        let offset = span
            .map(|s| s.start)
            .or_else(|| tree::locate(&self.tree, path));
        let (line, column) = offset.map(|o| tree::line_col(self.text, o)).unzip();
        Place {
            file: Some(self.file.to_path_buf()),
            key: (!path.0.is_empty()).then(|| path.to_string()),
            line,
            column,
        }
    }

    /// An error at `path`; at `span` if given, else where the tree has
    /// `path` (or its deepest present part, for a missing key).
    fn error(&self, path: &KeyPath, span: Option<&Range<usize>>, message: String) -> Error {
        Error {
            kind: ErrorKind::Input,
            place: self.place(path, span),
            message,
        }
    }

    fn error_at(&self, node: &Node, path: &KeyPath, message: String) -> Error {
        self.error(path, node.span.as_ref(), message)
    }

    /// An error from the schema pass: an unknown key or a table of the
    /// wrong type. Its span gives the key path.
    fn schema_error(&self, e: &toml::de::Error) -> Error {
        let span = e.span();
        // A value of the wrong type: the outermost value with that span (an
        // array of tables shares its span with its first table). Otherwise
        // (an unknown key) the innermost key or value at the position.
        let wrong_type = e.message().starts_with("invalid type");
        let path = span
            .as_ref()
            .and_then(|s| {
                wrong_type
                    .then(|| tree::path_of_span(&self.tree, s))
                    .flatten()
                    .or_else(|| tree::path_at(&self.tree, s.start))
            })
            .unwrap_or_default();
        let mut err = self.error(&path, span.as_ref(), rewrite_serde_message(e.message()));
        if span.is_none() {
            err.place.line = None;
            err.place.column = None;
        }
        err
    }

    /// How a value reads in a message: its source text where known.
    fn show(&self, node: &Node) -> String {
        if let Value::Table(_) = node.value {
            return "a table".to_owned();
        }
        if let Some(src) = node.span.as_ref().and_then(|s| self.text.get(s.clone())) {
            return shorten(src);
        }
        match &node.value {
            Value::Int(i) => i.to_string(),
            Value::Float(f) => format!("{f:?}"),
            Value::Bool(b) => b.to_string(),
            Value::Str(s) => format!("{s:?}"),
            Value::Datetime(d) => d.clone(),
            Value::Array(items) => {
                let parts: Vec<String> = items.iter().map(|n| self.show(n)).collect();
                shorten(&format!("[{}]", parts.join(", ")))
            }
            Value::Table(_) => "a table".to_owned(),
        }
    }

    fn required<'n, T>(&self, field: &'n Option<T>, path: &KeyPath, what: &str) -> Result<&'n T> {
        field.as_ref().ok_or_else(|| {
            let name = path.0.last().map_or(String::new(), |s| match s {
                tree::Seg::Key(k) => k.clone(),
                tree::Seg::Index(i) => i.to_string(),
            });
            self.error(
                path,
                None,
                format!("missing required key `{name}` (expected {what})"),
            )
        })
    }

    /// Rejects the keys of the table at `path` that `allowed` lacks (keys
    /// of another `type`), the first one in the file.
    fn only_keys(&self, path: &KeyPath, what: &str, allowed: &[&str]) -> Result<()> {
        let Some(table) = tree::get(&self.tree, path) else {
            return Ok(());
        };
        for (key, _) in table.entries() {
            if !allowed.contains(&key.name.as_str()) {
                return Err(self.error(
                    &path.key(&key.name),
                    key.span.as_ref(),
                    format!(
                        "`{}` is not a key of {what}; its keys are: {}",
                        clip(&key.name, MAX_QUOTED),
                        allowed.join(", ")
                    ),
                ));
            }
        }
        Ok(())
    }

    // ---------------------------------------------------- scalars ----

    fn number(&self, node: &Node, path: &KeyPath) -> Result<f64> {
        match node.value {
            Value::Int(i) => Ok(i as f64),
            Value::Float(f) if f.is_finite() => Ok(f),
            Value::Float(_) => Err(self.error_at(
                node,
                path,
                format!("must be a finite number, got {}", self.show(node)),
            )),
            _ => Err(self.error_at(
                node,
                path,
                format!("expected a number, got {}", self.show(node)),
            )),
        }
    }

    /// A number for which `ok` holds, `what` describing the condition.
    fn number_where(
        &self,
        node: &Node,
        path: &KeyPath,
        ok: impl Fn(f64) -> bool,
        what: &str,
    ) -> Result<f64> {
        let x = self.number(node, path)?;
        if ok(x) {
            Ok(x)
        } else {
            Err(self.error_at(
                node,
                path,
                format!("must be {what}, got {}", self.show(node)),
            ))
        }
    }

    fn integer(&self, node: &Node, path: &KeyPath) -> Result<i64> {
        match node.value {
            Value::Int(i) => Ok(i),
            _ => Err(self.error_at(
                node,
                path,
                format!("expected an integer, got {}", self.show(node)),
            )),
        }
    }

    /// An integer in `min..=u32::MAX`.
    fn count(&self, node: &Node, path: &KeyPath, min: i64) -> Result<u32> {
        let i = self.integer(node, path)?;
        if i < min {
            return Err(self.error_at(
                node,
                path,
                format!("must be >= {min}, got {}", self.show(node)),
            ));
        }
        u32::try_from(i).map_err(|_| {
            self.error_at(
                node,
                path,
                format!("must be at most {}, got {}", u32::MAX, self.show(node)),
            )
        })
    }

    fn string<'n>(&self, node: &'n Node, path: &KeyPath) -> Result<&'n str> {
        match &node.value {
            Value::Str(s) => Ok(s),
            _ => Err(self.error_at(
                node,
                path,
                format!("expected a string, got {}", self.show(node)),
            )),
        }
    }

    fn boolean(&self, node: &Node, path: &KeyPath) -> Result<bool> {
        match node.value {
            Value::Bool(b) => Ok(b),
            _ => Err(self.error_at(
                node,
                path,
                format!("expected true or false, got {}", self.show(node)),
            )),
        }
    }

    fn choice<T: Copy>(&self, node: &Node, path: &KeyPath, options: &[(&str, T)]) -> Result<T> {
        if let Value::Str(s) = &node.value {
            if let Some((_, v)) = options.iter().find(|(name, _)| name == s) {
                return Ok(*v);
            }
        }
        Err(self.error_at(
            node,
            path,
            format!(
                "expected {}, got {}",
                one_of(options.iter().map(|(n, _)| *n)),
                self.show(node)
            ),
        ))
    }

    fn optional_choice<T: Copy>(
        &self,
        node: &Option<Node>,
        path: &KeyPath,
        options: &[(&str, T)],
        default: T,
    ) -> Result<T> {
        match node {
            Some(n) => self.choice(n, path, options),
            None => Ok(default),
        }
    }

    // ----------------------------------------------------- arrays ----

    fn array<'n>(&self, node: &'n Node, path: &KeyPath, what: &str) -> Result<&'n [Node]> {
        match &node.value {
            Value::Array(items) => Ok(items),
            _ => Err(self.error_at(
                node,
                path,
                format!("expected {what}, got {}", self.show(node)),
            )),
        }
    }

    /// Exactly `N` numbers.
    fn numbers<const N: usize>(&self, node: &Node, path: &KeyPath, what: &str) -> Result<[f64; N]> {
        let items = self.array(node, path, what)?;
        if items.len() != N {
            return Err(self.error_at(
                node,
                path,
                format!(
                    "expected {what}, got {} ({} element{})",
                    self.show(node),
                    items.len(),
                    if items.len() == 1 { "" } else { "s" }
                ),
            ));
        }
        let mut out = [0.0; N];
        for (i, (slot, item)) in out.iter_mut().zip(items).enumerate() {
            *slot = self.number(item, &path.index(i))?;
        }
        Ok(out)
    }

    fn vec3(&self, node: &Node, path: &KeyPath) -> Result<DVec3> {
        self.numbers::<3>(node, path, VECTOR).map(DVec3::from_array)
    }

    fn colour(&self, node: &Node, path: &KeyPath, bound: Bound) -> Result<Rgb> {
        let check = |x: f64, n: &Node, p: &KeyPath| {
            if bound.holds(x) {
                Ok(x)
            } else {
                Err(self.error_at(
                    n,
                    p,
                    format!("must be {}, got {}", bound.describe(), self.show(n)),
                ))
            }
        };
        match &node.value {
            Value::Int(_) | Value::Float(_) => {
                let x = self.number(node, path)?;
                Ok(DVec3::splat(check(x, node, path)?))
            }
            Value::Array(items) if items.len() == 3 => {
                let mut c = [0.0; 3];
                for (i, (slot, item)) in c.iter_mut().zip(items).enumerate() {
                    let p = path.index(i);
                    *slot = check(self.number(item, &p)?, item, &p)?;
                }
                Ok(DVec3::from_array(c))
            }
            _ => Err(self.error_at(
                node,
                path,
                format!("expected {COLOUR}, got {}", self.show(node)),
            )),
        }
    }

    /// A relative path, resolved against the scene's folder, and the place
    /// of its key for later loading errors.
    fn file_ref(&self, node: &Node, path: &KeyPath) -> Result<(PathBuf, Place)> {
        let s = self.string(node, path)?;
        if s.is_empty() {
            return Err(self.error_at(node, path, "expected a file path, got \"\"".to_owned()));
        }
        Ok((self.base.join(s), self.place(path, node.span.as_ref())))
    }

    // ----------------------------------------------------- tables ----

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

    /// `[environment]`: a constant `radiance`, or an image `file` with its
    /// `scale` and a rotation as `transform`.
    fn environment(
        &self,
        e: &schema::Environment,
    ) -> Result<(Option<Rgb>, Option<EnvironmentMapDesc>)> {
        let p = KeyPath::root().key("environment");
        let Some(f) = &e.file else {
            if let Some(n) = &e.scale {
                return Err(self.error_at(
                    n,
                    &p.key("scale"),
                    "belongs to an environment map: give `file` too".to_owned(),
                ));
            }
            if e.transform.is_some() {
                return Err(self.error(
                    &p.key("transform"),
                    None,
                    "belongs to an environment map: give `file` too".to_owned(),
                ));
            }
            let k = p.key("radiance");
            let n = self.required(&e.radiance, &k, COLOUR)?;
            return Ok((Some(self.colour(n, &k, Bound::NonNegative)?), None));
        };
        let k = p.key("file");
        if let Some(n) = &e.radiance {
            return Err(self.error_at(
                n,
                &p.key("radiance"),
                "cannot be combined with `file`: an environment is either a constant \
                 radiance or an image"
                    .to_owned(),
            ));
        }
        let (file, place) = self.file_ref(f, &k)?;
        let scale = match &e.scale {
            None => 1.0,
            Some(n) => self.number_where(
                n,
                &p.key("scale"),
                |x| x >= 0.0 && x.is_finite(),
                "a finite number ≥ 0",
            )?,
        };
        let tk = p.key("transform");
        let m = self.transform(e.transform.as_deref(), &tk)?;
        let to_world = glam::DMat3::from_mat4(m);
        if !super::description::is_rotation(&to_world) {
            return Err(self.error(
                &tk,
                None,
                "must be a rotation for an environment map (directions only: no scale, \
                 shear or mirroring; a translation is ignored)"
                    .to_owned(),
            ));
        }
        Ok((
            None,
            Some(EnvironmentMapDesc {
                file,
                place,
                scale,
                to_world,
            }),
        ))
    }

    fn render(&self, r: Option<&schema::Render>) -> Result<RenderSettings> {
        let mut out = RenderSettings::default();
        let Some(r) = r else {
            return Ok(out);
        };
        let p = KeyPath::root().key("render");
        let count = |n: &Option<Node>, key: &str, default: u32| match n {
            Some(n) => self.count(n, &p.key(key), 1),
            None => Ok(default),
        };
        out.width = count(&r.width, "width", out.width)?;
        out.height = count(&r.height, "height", out.height)?;
        out.spp = count(&r.spp, "spp", out.spp)?;
        out.rr_depth = count(&r.rr_depth, "rr_depth", out.rr_depth)?;
        if let Some(n) = &r.max_depth {
            let k = p.key("max_depth");
            let d = self.integer(n, &k)?;
            out.max_depth = match i32::try_from(d) {
                Ok(d) if d == -1 || d >= 1 => d,
                _ => {
                    return Err(self.error_at(
                        n,
                        &k,
                        format!(
                            "must be -1 (unbounded) or an integer from 1 to {}, got {}",
                            i32::MAX,
                            self.show(n)
                        ),
                    ))
                }
            };
        }
        if let Some(n) = &r.seed {
            let k = p.key("seed");
            let s = self.integer(n, &k)?;
            out.seed = u64::try_from(s)
                .map_err(|_| self.error_at(n, &k, format!("must be >= 0, got {}", self.show(n))))?;
        }
        out.filter = self.optional_choice(
            &r.filter,
            &p.key("filter"),
            &[
                ("box", FilterKind::Box),
                ("gaussian", FilterKind::Gaussian),
                ("tent", FilterKind::Tent),
            ],
            out.filter,
        )?;
        out.integrator = self.optional_choice(
            &r.integrator,
            &p.key("integrator"),
            &[
                ("path", IntegratorKind::Path),
                ("normals", IntegratorKind::Normals),
                ("albedo", IntegratorKind::Albedo),
                ("depth", IntegratorKind::Depth),
                ("uv", IntegratorKind::Uv),
                ("footprint", IntegratorKind::Footprint),
            ],
            out.integrator,
        )?;
        out.sphere_sampling = self.optional_choice(
            &r.sphere_sampling,
            &p.key("sphere_sampling"),
            &[
                ("solid_angle", SphereSampling::SolidAngle),
                ("area", SphereSampling::Area),
            ],
            out.sphere_sampling,
        )?;
        out.light_selection = self.optional_choice(
            &r.light_selection,
            &p.key("light_selection"),
            &[
                ("spatial", LightSelection::Spatial),
                ("power", LightSelection::Power),
                ("uniform", LightSelection::Uniform),
            ],
            out.light_selection,
        )?;
        out.texture_filter = self.optional_choice(
            &r.texture_filter,
            &p.key("texture_filter"),
            &[
                ("none", TextureFilter::None),
                ("bilinear", TextureFilter::Bilinear),
                ("trilinear", TextureFilter::Trilinear),
                ("ewa", TextureFilter::Ewa),
            ],
            out.texture_filter,
        )?;
        out.sampler = self.optional_choice(
            &r.sampler,
            &p.key("sampler"),
            &[
                ("sobol", SamplerKind::Sobol),
                ("independent", SamplerKind::Independent),
            ],
            out.sampler,
        )?;
        if let Some(n) = &r.footprint_spp {
            out.footprint_spp = Some(self.count(n, &p.key("footprint_spp"), 1)?);
        }
        if let Some(n) = &r.hide_emitters {
            out.hide_emitters = self.boolean(n, &p.key("hide_emitters"))?;
        }
        if let Some(n) = &r.light_paths {
            out.light_paths = self.number_where(
                n,
                &p.key("light_paths"),
                |x| (0.0..=MAX_LIGHT_PATHS).contains(&x),
                &format!("a number from 0 to {MAX_LIGHT_PATHS}"),
            )?;
        }
        Ok(out)
    }

    fn camera(&self, c: Option<&schema::Camera>) -> Result<CameraDesc> {
        let p = KeyPath::root().key("camera");
        let Some(c) = c else {
            return Err(self.error(
                &p,
                None,
                "missing required table [camera] (with eye, look_at and fov)".to_owned(),
            ));
        };
        self.optional_choice(&c.kind, &p.key("type"), &[("perspective", ())], ())?;
        let eye_key = p.key("eye");
        let eye = self.vec3(self.required(&c.eye, &eye_key, VECTOR)?, &eye_key)?;
        let look_key = p.key("look_at");
        let look_node = self.required(&c.look_at, &look_key, VECTOR)?;
        let look_at = self.vec3(look_node, &look_key)?;
        let up_key = p.key("up");
        let up = match &c.up {
            Some(n) => self.vec3(n, &up_key)?,
            None => DVec3::Y,
        };
        let fov_key = p.key("fov");
        let fov = self.number_where(
            self.required(&c.fov, &fov_key, "a number in (0, 180)")?,
            &fov_key,
            |f| f > 0.0 && f < 180.0,
            "in (0, 180)",
        )?;
        let fov_axis = self.optional_choice(
            &c.fov_axis,
            &p.key("fov_axis"),
            &[
                ("x", FovAxis::X),
                ("y", FovAxis::Y),
                ("diagonal", FovAxis::Diagonal),
                ("smaller", FovAxis::Smaller),
                ("larger", FovAxis::Larger),
            ],
            FovAxis::X,
        )?;
        let clip = match (&c.near_clip, &c.far_clip) {
            (None, None) => None,
            (near, far) => {
                let near = match near {
                    Some(n) => self.number_where(n, &p.key("near_clip"), |x| x >= 0.0, ">= 0")?,
                    None => 0.0,
                };
                let far = match far {
                    Some(n) => self.number_where(
                        n,
                        &p.key("far_clip"),
                        |x| x > near,
                        "greater than near_clip",
                    )?,
                    None => f64::INFINITY,
                };
                Some((near, far))
            }
        };

        if eye == look_at {
            return Err(self.error_at(
                look_node,
                &look_key,
                format!(
                    "must differ from camera.eye, got the same point {}",
                    self.show(look_node)
                ),
            ));
        }
        let Some(view) = direction(look_at - eye) else {
            return Err(self.error_at(
                look_node,
                &look_key,
                "is too far from camera.eye: look_at - eye overflows".to_owned(),
            ));
        };
        let up_span = c.up.as_ref().and_then(|n| n.span.as_ref());
        let up_shown =
            c.up.as_ref()
                .map_or("[0, 1, 0] (the default)".to_owned(), |n| self.show(n));
        let Some(up_dir) = direction(up) else {
            return Err(self.error(
                &up_key,
                up_span,
                format!("must not be the zero vector, got {up_shown}"),
            ));
        };
        if view.cross(up_dir).length() < 1e-9 {
            return Err(self.error(
                &up_key,
                up_span,
                format!(
                    "must not be parallel to the viewing direction look_at - eye, got {up_shown}"
                ),
            ));
        }
        Ok(CameraDesc {
            eye,
            look_at,
            up,
            fov,
            fov_axis,
            clip,
        })
    }

    fn materials(&self, m: Option<&schema::Materials>) -> Result<(Vec<MaterialDesc>, Vec<String>)> {
        let mut descs = Vec::new();
        let mut names = Vec::new();
        for (name, mat) in m.map(|m| m.0.as_slice()).unwrap_or(&[]) {
            let p = KeyPath::root().key("materials").key(name);
            descs.push(self.material(mat, &p)?);
            names.push(name.clone());
        }
        Ok((descs, names))
    }

    fn material(&self, m: &schema::Material, p: &KeyPath) -> Result<MaterialDesc> {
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
            Some(n) => self.choice(
                n,
                &p.key("distribution"),
                &[
                    ("ggx", Distribution::Ggx),
                    ("beckmann", Distribution::Beckmann),
                ],
            )?,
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
    fn conductor_alphas(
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

    fn reflectance(&self, r: Option<&schema::Reflectance>, p: &KeyPath) -> Result<TextureDesc> {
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

    fn texture(&self, t: &schema::Texture, p: &KeyPath) -> Result<TextureDesc> {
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
                    Some(n) => self.choice(
                        n,
                        &p.key("wrap"),
                        &[
                            ("repeat", WrapMode::Repeat),
                            ("mirror", WrapMode::Mirror),
                            ("clamp", WrapMode::Clamp),
                        ],
                    )?,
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

    fn shape(&self, s: &schema::Shape, i: usize, materials: &[String]) -> Result<ShapeDesc> {
        #[derive(Clone, Copy)]
        enum Kind {
            Sphere,
            Rectangle,
            Disk,
            Mesh,
        }
        let p = KeyPath::root().key("shapes").index(i);
        let type_key = p.key("type");
        let kind = self.choice(
            self.required(
                &s.kind,
                &type_key,
                "\"sphere\", \"rectangle\", \"disk\" or \"mesh\"",
            )?,
            &type_key,
            &[
                ("sphere", Kind::Sphere),
                ("rectangle", Kind::Rectangle),
                ("disk", Kind::Disk),
                ("mesh", Kind::Mesh),
            ],
        )?;
        const COMMON: [&str; 4] = ["type", "material", "emission", "name"];
        let (what, own): (&str, &[&str]) = match kind {
            Kind::Sphere => ("a sphere", &["center", "radius"]),
            Kind::Rectangle => ("a rectangle", &["transform"]),
            Kind::Disk => ("a disk", &["transform"]),
            Kind::Mesh => (
                "a mesh",
                &[
                    "file",
                    "positions",
                    "indices",
                    "uvs",
                    "vertex_normals",
                    "transform",
                    "normals",
                    "subdivision",
                ],
            ),
        };
        let allowed: Vec<&str> = COMMON.iter().chain(own).copied().collect();
        self.only_keys(&p, what, &allowed)?;

        let name = match &s.name {
            Some(n) => self.string(n, &p.key("name"))?.to_owned(),
            None => format!("shapes[{i}]"),
        };
        let mat_key = p.key("material");
        let mat_node = self.required(&s.material, &mat_key, "the name of a material")?;
        let mat_name = self.string(mat_node, &mat_key)?;
        let material = materials
            .iter()
            .position(|m| m == mat_name)
            .ok_or_else(|| {
                let known = if materials.is_empty() {
                    "the scene defines no materials".to_owned()
                } else {
                    format!("the scene's materials are: {}", listed(materials))
                };
                self.error_at(
                    mat_node,
                    &mat_key,
                    format!(
                        "shape `{}` uses the unknown material {:?}; {known}",
                        clip(&name, MAX_QUOTED),
                        clip(mat_name, MAX_QUOTED)
                    ),
                )
            })?;
        let emission = s
            .emission
            .as_ref()
            .map(|n| self.colour(n, &p.key("emission"), Bound::NonNegative))
            .transpose()?;

        let geometry = match kind {
            Kind::Sphere => {
                let ck = p.key("center");
                let rk = p.key("radius");
                GeometryDesc::Sphere {
                    center: self.vec3(self.required(&s.center, &ck, VECTOR)?, &ck)?,
                    radius: self.number_where(
                        self.required(&s.radius, &rk, "a number > 0")?,
                        &rk,
                        |r| r > 0.0,
                        "> 0",
                    )?,
                }
            }
            Kind::Rectangle => GeometryDesc::Rectangle {
                transform: self.transform(s.transform.as_deref(), &p.key("transform"))?,
            },
            Kind::Disk => GeometryDesc::Disk {
                transform: self.transform(s.transform.as_deref(), &p.key("transform"))?,
            },
            Kind::Mesh => self.mesh(s, &p)?,
        };
        Ok(ShapeDesc {
            name,
            material,
            emission,
            geometry,
        })
    }

    fn transform(&self, t: Option<&schema::Transform>, p: &KeyPath) -> Result<DMat4> {
        let Some(t) = t else {
            return Ok(DMat4::IDENTITY);
        };
        if let Some(m) = &t.matrix {
            let k = p.key("matrix");
            if t.scale.is_some() || t.rotate.is_some() || t.translate.is_some() {
                return Err(self.error_at(
                    m,
                    &k,
                    "cannot be combined with scale, rotate or translate: give either \
                     { matrix } alone or { scale, rotate, translate }"
                        .to_owned(),
                ));
            }
            let rows = self.numbers::<16>(m, &k, "16 numbers (a 4x4 matrix in row-major order)")?;
            // glam is column-major: reading the rows as columns transposes.
            let matrix = DMat4::from_cols_array(&rows).transpose();
            if !invertible(&matrix) {
                return Err(self.error_at(
                    m,
                    &k,
                    format!(
                        "must be invertible, got the singular matrix {}",
                        self.show(m)
                    ),
                ));
            }
            return Ok(matrix);
        }
        let scale = match &t.scale {
            None => DVec3::ONE,
            Some(n) => {
                let k = p.key("scale");
                let s = match n.value {
                    Value::Int(_) | Value::Float(_) => DVec3::splat(self.number(n, &k)?),
                    Value::Array(_) => self.vec3(n, &k)?,
                    _ => {
                        return Err(self.error_at(
                            n,
                            &k,
                            format!(
                                "expected a number or a vector [sx, sy, sz], got {}",
                                self.show(n)
                            ),
                        ))
                    }
                };
                if s.x == 0.0 || s.y == 0.0 || s.z == 0.0 {
                    return Err(self.error_at(
                        n,
                        &k,
                        format!("must not be zero in any axis, got {}", self.show(n)),
                    ));
                }
                s
            }
        };
        let rotation = match &t.rotate {
            None => DQuat::IDENTITY,
            Some(r) => {
                let rp = p.key("rotate");
                let ak = rp.key("axis");
                let axis_node = self.required(&r.axis, &ak, VECTOR)?;
                let axis = self.vec3(axis_node, &ak)?;
                let Some(axis) = direction(axis) else {
                    return Err(self.error_at(
                        axis_node,
                        &ak,
                        format!("must not be the zero vector, got {}", self.show(axis_node)),
                    ));
                };
                let gk = rp.key("angle");
                let angle =
                    self.number(self.required(&r.angle, &gk, "an angle in degrees")?, &gk)?;
                DQuat::from_axis_angle(axis, angle.to_radians())
            }
        };
        let translation = match &t.translate {
            None => DVec3::ZERO,
            Some(n) => self.vec3(n, &p.key("translate"))?,
        };
        // T * R * S: scale first, then rotate, then translate.
        Ok(DMat4::from_scale_rotation_translation(
            scale,
            rotation,
            translation,
        ))
    }

    fn mesh(&self, s: &schema::Shape, p: &KeyPath) -> Result<GeometryDesc> {
        let inline = [
            ("positions", &s.positions),
            ("indices", &s.indices),
            ("uvs", &s.uvs),
            ("vertex_normals", &s.vertex_normals),
        ];
        let has_inline = inline.iter().any(|(_, n)| n.is_some());
        let source = match (&s.file, has_inline) {
            (Some(f), true) => {
                return Err(self.error_at(
                    f,
                    &p.key("file"),
                    "a mesh takes either `file` or inline data (positions, indices, uvs, \
                     vertex_normals), not both"
                        .to_owned(),
                ))
            }
            (None, false) => {
                return Err(self.error(
                    p,
                    None,
                    "a mesh needs either `file` or inline `positions` and `indices`".to_owned(),
                ))
            }
            (Some(f), false) => {
                let k = p.key("file");
                let (path, place) = self.file_ref(f, &k)?;
                let ext = path
                    .extension()
                    .and_then(|e| e.to_str())
                    .map(|e| e.to_ascii_lowercase());
                if !matches!(ext.as_deref(), Some("obj" | "gltf" | "glb")) {
                    return Err(self.error_at(
                        f,
                        &k,
                        format!(
                            "unsupported mesh file type: expected a .obj, .gltf or .glb file, got {}",
                            self.show(f)
                        ),
                    ));
                }
                MeshSource::File { path, place }
            }
            (None, true) => MeshSource::Inline(self.inline_mesh(s, p)?),
        };
        let normals = self.optional_choice(
            &s.normals,
            &p.key("normals"),
            &[
                ("auto", NormalsMode::Auto),
                ("flat", NormalsMode::Flat),
                ("smooth", NormalsMode::Smooth),
                ("file-or-angle-weighted", NormalsMode::FileElseAngleWeighted),
            ],
            NormalsMode::Auto,
        )?;
        let subdivision = s
            .subdivision
            .as_ref()
            .map(|d| self.subdivision(d, &p.key("subdivision")))
            .transpose()?;
        Ok(GeometryDesc::Mesh {
            source,
            transform: self.transform(s.transform.as_deref(), &p.key("transform"))?,
            normals,
            subdivision,
        })
    }

    fn inline_mesh(&self, s: &schema::Shape, p: &KeyPath) -> Result<MeshData> {
        let pk = p.key("positions");
        let pnode = self.required(&s.positions, &pk, "an array of positions [[x, y, z], ...]")?;
        let positions = self
            .array(pnode, &pk, "an array of positions [[x, y, z], ...]")?
            .iter()
            .enumerate()
            .map(|(j, n)| self.vec3(n, &pk.index(j)))
            .collect::<Result<Vec<_>>>()?;

        let ik = p.key("indices");
        let what = "an array of triangles [[i, j, k], ...]";
        let inode = self.required(&s.indices, &ik, what)?;
        let items = self.array(inode, &ik, what)?;
        if items.is_empty() {
            return Err(self.error_at(
                inode,
                &ik,
                "must hold at least one triangle, got []".to_owned(),
            ));
        }
        let mut triangles = Vec::with_capacity(items.len());
        for (j, tri) in items.iter().enumerate() {
            let tk = ik.index(j);
            let corners = match &tri.value {
                Value::Array(c) if c.len() == 3 => c,
                _ => {
                    return Err(self.error_at(
                        tri,
                        &tk,
                        format!(
                            "expected a triangle [i, j, k] of 3 zero-based indices, got {}",
                            self.show(tri)
                        ),
                    ))
                }
            };
            let mut t = [0u32; 3];
            for (c, (slot, node)) in t.iter_mut().zip(corners).enumerate() {
                let ck = tk.index(c);
                let idx = self.integer(node, &ck)?;
                let in_range = usize::try_from(idx).is_ok_and(|i| i < positions.len());
                *slot = match u32::try_from(idx) {
                    Ok(v) if in_range => v,
                    _ => {
                        return Err(self.error_at(
                            node,
                            &ck,
                            format!(
                                "index {} is out of range: the mesh has {} positions \
                                 (indices are zero-based)",
                                self.show(node),
                                positions.len()
                            ),
                        ))
                    }
                };
            }
            triangles.push(t);
        }

        let per_position =
            |field: &Option<Node>, key: &str, what: &str| -> Result<Option<Vec<[f64; 3]>>> {
                let Some(node) = field else {
                    return Ok(None);
                };
                let k = p.key(key);
                let items = self.array(node, &k, what)?;
                if items.len() != positions.len() {
                    return Err(self.error_at(
                        node,
                        &k,
                        format!(
                            "must have one entry per position ({}), got {}",
                            positions.len(),
                            items.len()
                        ),
                    ));
                }
                items
                    .iter()
                    .enumerate()
                    .map(|(j, n)| {
                        if key == "uvs" {
                            self.numbers::<2>(n, &k.index(j), "a uv pair [u, v]")
                                .map(|[u, v]| [u, v, 0.0])
                        } else {
                            self.numbers::<3>(n, &k.index(j), VECTOR)
                        }
                    })
                    .collect::<Result<Vec<_>>>()
                    .map(Some)
            };
        let uvs = per_position(&s.uvs, "uvs", "an array of uv pairs [[u, v], ...]")?;
        let normals = per_position(
            &s.vertex_normals,
            "vertex_normals",
            "an array of normals [[x, y, z], ...]",
        )?;

        let corners: Vec<Option<[u32; 3]>> = triangles.iter().copied().map(Some).collect();
        let mut mesh = MeshData {
            positions,
            triangles,
            uvs: Vec::new(),
            uv_triangles: Vec::new(),
            normals: Vec::new(),
            normal_triangles: Vec::new(),
        };
        if let Some(uvs) = uvs {
            mesh.uvs = uvs.iter().map(|[u, v, _]| DVec2::new(*u, *v)).collect();
            mesh.uv_triangles = corners.clone();
        }
        if let Some(normals) = normals {
            mesh.normals = normals.into_iter().map(DVec3::from_array).collect();
            mesh.normal_triangles = corners;
        }
        crate::io::meshfile::weld_positions(&mut mesh);
        Ok(mesh)
    }

    fn subdivision(&self, d: &schema::Subdivision, p: &KeyPath) -> Result<SubdivisionDesc> {
        let lk = p.key("levels");
        let lnode = self.required(&d.levels, &lk, "an integer from 0 to 8")?;
        let levels = self.integer(lnode, &lk)?;
        let levels = match u32::try_from(levels) {
            Ok(l) if l <= 8 => l,
            _ => {
                return Err(self.error_at(
                    lnode,
                    &lk,
                    format!("must be an integer from 0 to 8, got {}", self.show(lnode)),
                ))
            }
        };
        let beta = self.optional_choice(
            &d.beta,
            &p.key("beta"),
            &[("loop", BetaRule::Loop), ("warren", BetaRule::Warren)],
            BetaRule::Loop,
        )?;
        let limit = match &d.limit {
            Some(n) => self.boolean(n, &p.key("limit"))?,
            None => true,
        };
        let creases = match &d.creases {
            Some(n) => self.creases(n, &p.key("creases"))?,
            None => Vec::new(),
        };
        Ok(SubdivisionDesc {
            levels,
            beta,
            limit,
            creases,
        })
    }

    /// `creases = [[i, j], ...]`: pairs of distinct position indices. Whether
    /// they are edges of the mesh is checked when the mesh is loaded.
    fn creases(&self, node: &Node, ck: &KeyPath) -> Result<Vec<Crease>> {
        let what = "an array of edges [[i, j], ...] of zero-based position indices";
        let items = self.array(node, ck, what)?;
        let mut out = Vec::with_capacity(items.len());
        for (j, item) in items.iter().enumerate() {
            let ek = ck.index(j);
            let pair = match &item.value {
                Value::Array(c) if c.len() == 2 => c,
                _ => {
                    return Err(self.error_at(
                        item,
                        &ek,
                        format!(
                            "expected an edge [i, j] of two zero-based position indices, got {}",
                            self.show(item)
                        ),
                    ))
                }
            };
            let mut edge = [0u32; 2];
            for (c, (slot, n)) in edge.iter_mut().zip(pair).enumerate() {
                let ik = ek.index(c);
                let i = self.integer(n, &ik)?;
                *slot = u32::try_from(i).map_err(|_| {
                    self.error_at(
                        n,
                        &ik,
                        format!("must be a zero-based position index, got {}", self.show(n)),
                    )
                })?;
            }
            if edge[0] == edge[1] {
                return Err(self.error_at(
                    item,
                    &ek,
                    format!(
                        "an edge joins two different positions, got {}",
                        self.show(item)
                    ),
                ));
            }
            out.push(Crease {
                edge,
                place: self.place(&ek, item.span.as_ref()),
            });
        }
        Ok(out)
    }

    fn light(&self, l: &schema::Light, i: usize) -> Result<PointLightDesc> {
        let p = KeyPath::root().key("lights").index(i);
        let tk = p.key("type");
        self.choice(
            self.required(&l.kind, &tk, "\"point\"")?,
            &tk,
            &[("point", ())],
        )?;
        let pk = p.key("position");
        let ik = p.key("intensity");
        Ok(PointLightDesc {
            position: self.vec3(self.required(&l.position, &pk, VECTOR)?, &pk)?,
            intensity: self.colour(
                self.required(&l.intensity, &ik, COLOUR)?,
                &ik,
                Bound::NonNegative,
            )?,
        })
    }
}

// ------------------------------------------------------------- helpers ----

/// The first few of `names`, quoted and clipped, and how many more.
fn listed(names: &[String]) -> String {
    const SHOWN: usize = 10;
    let mut s: Vec<String> = names
        .iter()
        .take(SHOWN)
        .map(|n| format!("{:?}", clip(n, MAX_QUOTED)))
        .collect();
    if names.len() > SHOWN {
        s.push(format!("and {} more", names.len() - SHOWN));
    }
    s.join(", ")
}

/// `"a"`, `"a" or "b"`, `one of "a", "b", "c"`.
fn one_of<'a>(names: impl Iterator<Item = &'a str>) -> String {
    let quoted: Vec<String> = names.map(|n| format!("{n:?}")).collect();
    match quoted.as_slice() {
        [one] => one.clone(),
        [a, b] => format!("{a} or {b}"),
        _ => format!("one of {}", quoted.join(", ")),
    }
}

/// One line, at most about 60 characters.
fn shorten(src: &str) -> String {
    let one_line = src.split_whitespace().collect::<Vec<_>>().join(" ");
    if one_line.chars().count() > 60 {
        let head: String = one_line.chars().take(57).collect();
        format!("{head}...")
    } else {
        one_line
    }
}

/// Serde's wording, in the scene format's terms.
fn rewrite_serde_message(m: &str) -> String {
    let m = m.trim();
    if m.contains(tree::DATETIME_FIELD) {
        return "expected a number, string, array or table, got a date-time".to_owned();
    }
    if let Some(rest) = m.strip_prefix("unknown field `") {
        let (name, expected) = rest.split_once("`, ").unwrap_or((rest, ""));
        let name = clip(name.trim_end_matches('`'), MAX_QUOTED);
        return format!("unknown key `{name}`, {expected}")
            .trim_end_matches(", ")
            .to_owned();
    }
    if let Some(rest) = m.strip_prefix("invalid type: ") {
        if let Some(i) = rest.rfind(", expected ") {
            let got = match &rest[..i] {
                "sequence" => "an array",
                "map" => "a table",
                other => other,
            };
            let expected = rest[i + ", expected ".len()..].replace("a sequence", "an array");
            return format!("expected {expected}, got {got}");
        }
    }
    m.to_owned()
}

/// The unit vector along `v`, computed without overflow or underflow;
/// `None` for the zero vector or a non-finite one.
pub(crate) fn direction(v: DVec3) -> Option<DVec3> {
    let m = v.abs().max_element();
    if !(m > 0.0 && m.is_finite()) {
        return None;
    }
    let w = v / m;
    Some(w / w.length())
}

/// Whether `m` can be inverted, independently of the scale of its rows
/// and columns (so a legitimately tiny or huge scale is not "singular").
fn invertible(m: &DMat4) -> bool {
    let mut cols = m.to_cols_array_2d();
    for col in cols.iter_mut() {
        let s = col.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        if !(s > 0.0 && s.is_finite()) {
            return false;
        }
        col.iter_mut().for_each(|x| *x /= s);
    }
    for r in 0..4 {
        let s = cols.iter().fold(0.0f64, |a, c| a.max(c[r].abs()));
        // Entries are finite here, so `s` is a number >= 0.
        if s == 0.0 {
            return false;
        }
        cols.iter_mut().for_each(|c| c[r] /= s);
    }
    let det = DMat4::from_cols_array_2d(&cols).determinant();
    det.is_finite() && det.abs() > 1e-12
}
