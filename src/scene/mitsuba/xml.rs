//! Mitsuba 3's XML scene format, as a tree of plugin objects: the file
//! layer of the importer, which knows the tags and not the plugins.
//!
//! What the format does, in Mitsuba 3's order: every attribute has its
//! `$name` parameters substituted first (the command line's `--define`
//! values, then `<default>`s in document order; a `\$` stays a literal
//! `$`); `<include>` splices another file's top-level elements in place;
//! `<transform>` children compose left to right, each applied after the
//! ones before it (`M = op_n · … · op_1`); `<rgb>` takes one value or three;
//! `<point>`/`<vector>` take `value` or `x`/`y`/`z`. Unknown elements and
//! attributes are errors, as they are in Mitsuba.

use crate::error::{clip, Error, Place, Result, MAX_QUOTED};
use glam::{DMat3, DMat4, DVec3};
use std::path::{Path, PathBuf};

/// Includes nested deeper than this are refused (Mitsuba's limit too).
const MAX_INCLUDE_DEPTH: usize = 15;

/// The most elements a scene may have, counting its included files: a
/// bound on the work and memory a file can ask for.
const MAX_ELEMENTS: usize = 1 << 20;

/// A plugin instance: `<shape type="obj" id="..." name="...">`.
#[derive(Clone, Debug, PartialEq)]
pub struct Object {
    /// The element: `scene`, `shape`, `bsdf`, `emitter`, `sensor`, ...
    pub tag: String,
    /// The `type` attribute (`scene` for the root).
    pub plugin: String,
    pub id: Option<String>,
    /// The `name` attribute: the parameter this object is for its parent.
    pub name: Option<String>,
    pub props: Vec<Property>,
    /// Nested objects and references, in document order.
    pub children: Vec<Child>,
    pub place: Place,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Property {
    pub name: String,
    pub value: Value,
    pub place: Place,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Float(f64),
    Integer(i64),
    Boolean(bool),
    String(String),
    Rgb(DVec3),
    /// `<point>` and `<vector>`.
    Vector(DVec3),
    Transform(DMat4),
    /// `<spectrum>` without a type: kept as written, for the plugin layer
    /// to accept (a single value) or refuse.
    Spectrum(String),
}

#[derive(Clone, Debug, PartialEq)]
pub enum Child {
    Object(Object),
    /// `<ref id="..."/>`, with its `name` if it has one.
    Ref {
        id: String,
        name: Option<String>,
        place: Place,
    },
}

impl Child {
    /// The `name` attribute: the parameter the child is for its parent.
    pub fn name(&self) -> Option<&str> {
        match self {
            Child::Object(o) => o.name.as_deref(),
            Child::Ref { name, .. } => name.as_deref(),
        }
    }

    pub fn place(&self) -> &Place {
        match self {
            Child::Object(o) => &o.place,
            Child::Ref { place, .. } => place,
        }
    }
}

impl Object {
    /// The last value given for property `name` (Mitsuba keeps the last).
    pub fn prop(&self, name: &str) -> Option<&Property> {
        self.props.iter().rev().find(|p| p.name == name)
    }
}

/// A `--define NAME=VALUE` (or `<default>`) parameter.
#[derive(Clone, Debug)]
struct Parameter {
    /// `$NAME`.
    key: String,
    value: String,
    from_command_line: bool,
    used: bool,
}

/// What reading a scene gives: the root object and the warnings it had
/// (defines the scene never used).
pub struct Parsed {
    pub root: Object,
    pub warnings: Vec<String>,
    /// Folders `<path>` added, the last first: file names are looked up
    /// in them before the scene's own folder.
    pub search: Vec<PathBuf>,
}

/// Read `path` and the files it includes, with `defines` (NAME, VALUE)
/// taking the place of the scene's `<default>`s.
pub fn parse_file(path: &Path, defines: &[(String, String)]) -> Result<Parsed> {
    let mut params: Vec<Parameter> = Vec::new();
    for (k, v) in defines {
        if k.is_empty() || !k.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(Error::input(format!(
                "--define {}: a parameter name is letters, digits and `_`",
                clip(k, MAX_QUOTED)
            )));
        }
        params.retain(|p| p.key[1..] != *k);
        params.push(Parameter {
            key: format!("${k}"),
            value: v.clone(),
            from_command_line: true,
            used: false,
        });
    }
    let mut state = State {
        params,
        elements: 0,
        stack: Vec::new(),
        search: Vec::new(),
    };
    let root = state.file(path, 0)?;
    let warnings = state
        .params
        .iter()
        .filter(|p| p.from_command_line && !p.used)
        .map(|p| {
            format!(
                "--define {}: the scene has no ${} to substitute",
                clip(&p.key[1..], MAX_QUOTED),
                clip(&p.key[1..], MAX_QUOTED)
            )
        })
        .collect();
    Ok(Parsed {
        root,
        warnings,
        search: state.search,
    })
}

struct State {
    /// Sorted longest key first, so that `$spp` never eats `$spp_max`.
    params: Vec<Parameter>,
    elements: usize,
    /// The files being read, for include cycles.
    stack: Vec<PathBuf>,
    search: Vec<PathBuf>,
}

/// One file's text and name, for places.
struct Source<'a> {
    file: &'a Path,
    doc: &'a roxmltree::Document<'a>,
}

impl Source<'_> {
    fn place(&self, node: roxmltree::Node) -> Place {
        let pos = self.doc.text_pos_at(node.range().start);
        Place {
            file: Some(self.file.to_path_buf()),
            key: None,
            line: Some(pos.row as usize),
            column: Some(pos.col as usize),
        }
    }

    fn error(&self, node: roxmltree::Node, message: impl Into<String>) -> Error {
        Error::input(message).with_place(&self.place(node))
    }
}

/// An element's kind, by its tag.
enum Tag {
    Object,
    Float,
    Integer,
    Boolean,
    String,
    Rgb,
    Spectrum,
    Vector,
    Transform,
    Ref,
    Default,
    Include,
    Alias,
    Path,
}

const OBJECT_TAGS: &[&str] = &[
    "scene",
    "shape",
    "bsdf",
    "emitter",
    "sensor",
    "film",
    "sampler",
    "rfilter",
    "integrator",
    "texture",
    "medium",
    "phase",
    "volume",
];

fn tag_of(name: &str, has_type: bool) -> Option<Tag> {
    Some(match name {
        n if OBJECT_TAGS.contains(&n) => Tag::Object,
        "spectrum" if has_type => Tag::Object,
        "float" => Tag::Float,
        "integer" => Tag::Integer,
        "boolean" => Tag::Boolean,
        "string" => Tag::String,
        "rgb" => Tag::Rgb,
        "spectrum" => Tag::Spectrum,
        "vector" | "point" => Tag::Vector,
        "transform" => Tag::Transform,
        "ref" => Tag::Ref,
        "default" => Tag::Default,
        "include" => Tag::Include,
        "alias" => Tag::Alias,
        "path" => Tag::Path,
        _ => return None,
    })
}

/// A number as Mitsuba reads one (decimal, optional exponent; `inf` and
/// `nan` are refused, since no parameter of a scene means them).
fn number(s: &str) -> Option<f64> {
    let t = s.trim();
    let ok = !t.is_empty()
        && t.chars()
            .all(|c| c.is_ascii_digit() || matches!(c, '+' | '-' | '.' | 'e' | 'E'));
    t.parse::<f64>().ok().filter(|x| ok && x.is_finite())
}

/// Values separated by commas and/or whitespace, as Mitsuba tokenizes them.
fn tokens(s: &str) -> Vec<&str> {
    s.split(|c: char| c == ',' || c.is_whitespace())
        .filter(|t| !t.is_empty())
        .collect()
}

impl State {
    fn file(&mut self, path: &Path, depth: usize) -> Result<Object> {
        if depth > MAX_INCLUDE_DEPTH {
            return Err(Error::input(format!(
                "includes are nested more than {MAX_INCLUDE_DEPTH} deep"
            ))
            .in_file(path));
        }
        let canonical = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
        if self.stack.contains(&canonical) {
            return Err(Error::input("the file includes itself (through <include>)").in_file(path));
        }
        let text = super::super::parse::read_scene_text(path)?;
        let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
        let opts = roxmltree::ParsingOptions {
            allow_dtd: false,
            nodes_limit: MAX_ELEMENTS as u32,
            ..Default::default()
        };
        let doc = roxmltree::Document::parse_with_options(text, opts).map_err(|e| {
            let pos = e.pos();
            Error::input(format!("not a valid XML file: {e}"))
                .in_file(path)
                .at_line_col(pos.row as usize, pos.col as usize)
        })?;
        let src = Source {
            file: path,
            doc: &doc,
        };
        let root = doc.root_element();
        if root.tag_name().name() != "scene" {
            return Err(src.error(
                root,
                format!(
                    "a Mitsuba scene's root element is <scene>, not <{}>",
                    clip(root.tag_name().name(), MAX_QUOTED)
                ),
            ));
        }
        let version = root.attribute("version").ok_or_else(|| {
            src.error(
                root,
                "<scene> needs a version attribute (e.g. version=\"3.0.0\")",
            )
        })?;
        let major = version
            .split('.')
            .next()
            .and_then(|m| m.trim().parse::<u32>().ok())
            .ok_or_else(|| {
                src.error(
                    root,
                    format!("invalid version number \"{}\"", clip(version, MAX_QUOTED)),
                )
            })?;
        if !(2..=3).contains(&major) {
            return Err(src.error(
                root,
                format!(
                    "scene version {}: limn reads versions 2.x and 3.x (older files use \
                     Mitsuba 0.6's parameter names; upgrade them with Mitsuba first)",
                    clip(version, MAX_QUOTED)
                ),
            ));
        }
        self.stack.push(canonical);
        let mut scene = Object {
            tag: "scene".into(),
            plugin: "scene".into(),
            id: None,
            name: None,
            props: Vec::new(),
            children: Vec::new(),
            place: src.place(root),
        };
        let attrs = self.attributes(&src, root, &["version", "type", "id", "name"], &[])?;
        scene.id = attrs.get("id");
        for child in root.children().filter(|n| n.is_element()) {
            self.element(&src, child, &mut scene, depth)?;
        }
        self.stack.pop();
        Ok(scene)
    }

    /// The element's attributes after substitution, checked against the
    /// allowed names (`required` among them).
    fn attributes(
        &mut self,
        src: &Source,
        node: roxmltree::Node,
        allowed: &[&str],
        required: &[&str],
    ) -> Result<Attributes> {
        let mut out = Attributes(Vec::new());
        for a in node.attributes() {
            if !allowed.contains(&a.name()) {
                return Err(src.error(
                    node,
                    format!(
                        "<{}> has an unexpected attribute \"{}\" (it takes {})",
                        node.tag_name().name(),
                        clip(a.name(), MAX_QUOTED),
                        allowed.join(", ")
                    ),
                ));
            }
            let v = self.substitute(src, node, a.value())?;
            out.0.push((a.name().to_string(), v));
        }
        for r in required {
            if out.get(r).is_none() {
                return Err(src.error(
                    node,
                    format!("<{}> needs the attribute \"{r}\"", node.tag_name().name()),
                ));
            }
        }
        Ok(out)
    }

    fn substitute(&mut self, src: &Source, node: roxmltree::Node, value: &str) -> Result<String> {
        if !value.contains('$') {
            return Ok(value.to_string());
        }
        let mut v = value.to_string();
        for p in &mut self.params {
            let mut at = 0;
            while let Some(i) = v[at..].find(&p.key).map(|i| i + at) {
                if i > 0 && v.as_bytes()[i - 1] == b'\\' {
                    at = i + p.key.len();
                    continue;
                }
                v.replace_range(i..i + p.key.len(), &p.value);
                p.used = true;
                at = i + p.value.len();
                if v.len() > 1 << 20 {
                    return Err(src.error(node, "parameter substitution makes a value over 1 MiB"));
                }
            }
        }
        let b = v.as_bytes();
        for i in 0..b.len() {
            if b[i] == b'$' && (i == 0 || b[i - 1] != b'\\') {
                let name: String = v[i + 1..]
                    .chars()
                    .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                    .collect();
                return Err(src.error(
                    node,
                    format!(
                        "undefined parameter ${} (give it with --define {}=VALUE or a <default>)",
                        clip(&name, MAX_QUOTED),
                        clip(&name, MAX_QUOTED)
                    ),
                ));
            }
        }
        Ok(v.replace("\\$", "$"))
    }

    fn element(
        &mut self,
        src: &Source,
        node: roxmltree::Node,
        parent: &mut Object,
        depth: usize,
    ) -> Result<()> {
        self.elements += 1;
        if self.elements > MAX_ELEMENTS {
            return Err(src.error(
                node,
                format!("the scene has more than {MAX_ELEMENTS} elements"),
            ));
        }
        let name = node.tag_name().name();
        let has_type = node.attribute("type").is_some();
        let Some(tag) = tag_of(name, has_type) else {
            return Err(src.error(
                node,
                format!("unsupported XML element <{}>", clip(name, MAX_QUOTED)),
            ));
        };
        let place = src.place(node);
        let value_attrs = ["name", "value"];
        let mut prop = |name: String, value: Value| {
            parent.props.push(Property {
                name,
                value,
                place: place.clone(),
            })
        };
        match tag {
            Tag::Object => {
                if name == "scene" {
                    return Err(src.error(node, "a <scene> cannot be nested in another element"));
                }
                let a = self.attributes(src, node, &["type", "id", "name"], &["type"])?;
                let mut obj = Object {
                    tag: name.to_string(),
                    plugin: a.get("type").unwrap_or_default(),
                    id: a.get("id"),
                    name: a.get("name"),
                    props: Vec::new(),
                    children: Vec::new(),
                    place: place.clone(),
                };
                for child in node.children().filter(|n| n.is_element()) {
                    self.element(src, child, &mut obj, depth)?;
                }
                parent.children.push(Child::Object(obj));
            }
            Tag::Float => {
                let a = self.attributes(src, node, &value_attrs, &value_attrs)?;
                let v = a.get("value").unwrap_or_default();
                let x = number(&v).ok_or_else(|| {
                    src.error(
                        node,
                        format!("could not read the number \"{}\"", clip(&v, MAX_QUOTED)),
                    )
                })?;
                prop(a.get("name").unwrap_or_default(), Value::Float(x));
            }
            Tag::Integer => {
                let a = self.attributes(src, node, &value_attrs, &value_attrs)?;
                let v = a.get("value").unwrap_or_default();
                let i = v.trim().parse::<i64>().map_err(|_| {
                    src.error(
                        node,
                        format!("could not read the integer \"{}\"", clip(&v, MAX_QUOTED)),
                    )
                })?;
                prop(a.get("name").unwrap_or_default(), Value::Integer(i));
            }
            Tag::Boolean => {
                let a = self.attributes(src, node, &value_attrs, &value_attrs)?;
                let v = a.get("value").unwrap_or_default();
                let b = match v.trim().to_ascii_lowercase().as_str() {
                    "true" => true,
                    "false" => false,
                    _ => {
                        return Err(src.error(
                            node,
                            format!(
                                "a boolean is \"true\" or \"false\", not \"{}\"",
                                clip(&v, MAX_QUOTED)
                            ),
                        ))
                    }
                };
                prop(a.get("name").unwrap_or_default(), Value::Boolean(b));
            }
            Tag::String => {
                let a = self.attributes(src, node, &value_attrs, &value_attrs)?;
                prop(
                    a.get("name").unwrap_or_default(),
                    Value::String(a.get("value").unwrap_or_default()),
                );
            }
            Tag::Rgb => {
                let a = self.attributes(src, node, &value_attrs, &value_attrs)?;
                let v = a.get("value").unwrap_or_default();
                let xs = self.numbers(src, node, &v)?;
                let c = match xs[..] {
                    [x] => DVec3::splat(x),
                    [r, g, b] => DVec3::new(r, g, b),
                    _ => {
                        return Err(src.error(
                            node,
                            format!("<rgb> takes one or three values, got {}", xs.len()),
                        ))
                    }
                };
                prop(a.get("name").unwrap_or_default(), Value::Rgb(c));
            }
            Tag::Spectrum => {
                let a = self.attributes(src, node, &["name", "value", "filename"], &["name"])?;
                let v = match (a.get("value"), a.get("filename")) {
                    (Some(v), None) => v,
                    _ => {
                        return Err(src.error(
                            node,
                            "limn reads a <spectrum> only as value=\"...\" (no filename)",
                        ))
                    }
                };
                prop(a.get("name").unwrap_or_default(), Value::Spectrum(v));
            }
            Tag::Vector => {
                let a = self.attributes(src, node, &["name", "value", "x", "y", "z"], &["name"])?;
                let v = self.vector(src, node, &a, 0.0, true)?;
                prop(a.get("name").unwrap_or_default(), Value::Vector(v));
            }
            Tag::Transform => {
                let a = self.attributes(src, node, &["name"], &["name"])?;
                let mut m = DMat4::IDENTITY;
                for op in node.children().filter(|n| n.is_element()) {
                    m = self.transform_op(src, op)? * m;
                }
                if !m.is_finite() {
                    return Err(src.error(node, "the transform is not finite"));
                }
                prop(a.get("name").unwrap_or_default(), Value::Transform(m));
            }
            Tag::Ref => {
                let a = self.attributes(src, node, &["id", "name"], &["id"])?;
                parent.children.push(Child::Ref {
                    id: a.get("id").unwrap_or_default(),
                    name: a.get("name"),
                    place,
                });
            }
            Tag::Default => {
                let a = self.attributes(src, node, &value_attrs, &value_attrs)?;
                let k = a.get("name").unwrap_or_default();
                if k.is_empty() {
                    return Err(src.error(node, "<default> needs a non-empty name"));
                }
                let key = format!("${k}");
                if !self.params.iter().any(|p| p.key == key) {
                    let at = self
                        .params
                        .iter()
                        .position(|p| p.key.len() < key.len())
                        .unwrap_or(self.params.len());
                    self.params.insert(
                        at,
                        Parameter {
                            key,
                            value: a.get("value").unwrap_or_default(),
                            from_command_line: false,
                            used: true,
                        },
                    );
                }
            }
            Tag::Include => {
                let a = self.attributes(src, node, &["filename", "name"], &["filename"])?;
                let f = a.get("filename").unwrap_or_default();
                let path = src.file.parent().unwrap_or(Path::new("")).join(&f);
                let included = self.file(&path, depth + 1).map_err(|e| {
                    let here = src.place(node);
                    let mut e = e;
                    e.message = format!(
                        "{} (included at {}:{})",
                        e.message,
                        src.file.display(),
                        here.line.unwrap_or(0)
                    );
                    e
                })?;
                parent.props.extend(included.props);
                parent.children.extend(included.children);
            }
            Tag::Alias => {
                return Err(src.error(node, "<alias> is not supported by limn's importer"));
            }
            Tag::Path => {
                let a = self.attributes(src, node, &["value"], &["value"])?;
                if parent.tag != "scene" {
                    return Err(src.error(node, "<path> belongs directly in <scene>"));
                }
                let v = a.get("value").unwrap_or_default();
                // A folder that does not exist holds nothing to find: a
                // file looked for there is reported where it is named.
                let dir = src.file.parent().unwrap_or(Path::new("")).join(&v);
                self.search.insert(0, dir);
            }
        }
        Ok(())
    }

    fn numbers(&self, src: &Source, node: roxmltree::Node, v: &str) -> Result<Vec<f64>> {
        tokens(v)
            .iter()
            .map(|t| {
                number(t).ok_or_else(|| {
                    src.error(
                        node,
                        format!("could not read the number \"{}\"", clip(t, MAX_QUOTED)),
                    )
                })
            })
            .collect()
    }

    /// `value="x, y, z"` (or one value for all three) or `x`/`y`/`z`,
    /// the missing ones `default`.
    fn vector(
        &self,
        src: &Source,
        node: roxmltree::Node,
        a: &Attributes,
        default: f64,
        all_three: bool,
    ) -> Result<DVec3> {
        if let Some(v) = a.get("value") {
            if ["x", "y", "z"].iter().any(|k| a.get(k).is_some()) {
                return Err(src.error(node, "give either value or x/y/z, not both"));
            }
            let xs = self.numbers(src, node, &v)?;
            return match xs[..] {
                [x] => Ok(DVec3::splat(x)),
                [x, y, z] => Ok(DVec3::new(x, y, z)),
                _ => Err(src.error(
                    node,
                    format!("value takes one or three numbers, got {}", xs.len()),
                )),
            };
        }
        let mut out = [default; 3];
        for (i, k) in ["x", "y", "z"].iter().enumerate() {
            match a.get(k) {
                Some(v) => {
                    out[i] = number(&v).ok_or_else(|| {
                        src.error(
                            node,
                            format!("could not read the number \"{}\"", clip(&v, MAX_QUOTED)),
                        )
                    })?
                }
                None if all_three => {
                    return Err(src.error(
                        node,
                        format!("<{}> needs value or x, y and z", node.tag_name().name()),
                    ))
                }
                None => {}
            }
        }
        Ok(DVec3::from_array(out))
    }

    fn transform_op(&mut self, src: &Source, op: roxmltree::Node) -> Result<DMat4> {
        let name = op.tag_name().name();
        let xyz = ["x", "y", "z", "value"];
        Ok(match name {
            "translate" => {
                let a = self.attributes(src, op, &xyz, &[])?;
                DMat4::from_translation(self.vector(src, op, &a, 0.0, false)?)
            }
            "scale" => {
                let a = self.attributes(src, op, &xyz, &[])?;
                DMat4::from_scale(self.vector(src, op, &a, 1.0, false)?)
            }
            "rotate" => {
                let a = self.attributes(src, op, &["x", "y", "z", "value", "angle"], &["angle"])?;
                let axis = self.vector(src, op, &a, 0.0, false)?;
                if axis == DVec3::ZERO {
                    return Err(src.error(op, "the rotation axis cannot be zero"));
                }
                let ang = a.get("angle").unwrap_or_default();
                let deg = number(&ang).ok_or_else(|| {
                    src.error(
                        op,
                        format!("could not read the angle \"{}\"", clip(&ang, MAX_QUOTED)),
                    )
                })?;
                DMat4::from_axis_angle(axis.normalize(), deg.to_radians())
            }
            "lookat" => {
                let a =
                    self.attributes(src, op, &["origin", "target", "up"], &["origin", "target"])?;
                let v3 = |s: &mut Self, k: &str| -> Result<Option<DVec3>> {
                    let Some(v) = a.get(k) else { return Ok(None) };
                    let xs = s.numbers(src, op, &v)?;
                    match xs[..] {
                        [x, y, z] => Ok(Some(DVec3::new(x, y, z))),
                        _ => {
                            Err(src.error(op, format!("{k} takes three numbers, got {}", xs.len())))
                        }
                    }
                };
                let origin = v3(self, "origin")?.unwrap_or_default();
                let target = v3(self, "target")?.unwrap_or_default();
                let dir = (target - origin).normalize();
                let up = match v3(self, "up")? {
                    Some(u) if u != DVec3::ZERO => u,
                    _ => dir.any_orthonormal_vector(),
                };
                let left = up.normalize().cross(dir).normalize();
                let new_up = dir.cross(left);
                let m = DMat4::from_cols(
                    left.extend(0.0),
                    new_up.extend(0.0),
                    dir.extend(0.0),
                    origin.extend(1.0),
                );
                if !m.is_finite() {
                    return Err(src.error(
                        op,
                        "invalid lookat: origin and target coincide, or up is parallel to the view",
                    ));
                }
                m
            }
            "matrix" => {
                let a = self.attributes(src, op, &["value"], &["value"])?;
                let xs = self.numbers(src, op, &a.get("value").unwrap_or_default())?;
                match xs.len() {
                    // Row-major, as written.
                    16 => DMat4::from_cols_slice(&xs).transpose(),
                    9 => DMat4::from_mat3(DMat3::from_cols_slice(&xs).transpose()),
                    n => return Err(src.error(op, format!("a matrix has 9 or 16 values, got {n}"))),
                }
            }
            other => {
                return Err(src.error(
                    op,
                    format!(
                        "unexpected <{}> in <transform> (limn reads translate, scale, rotate, \
                         lookat and matrix)",
                        clip(other, MAX_QUOTED)
                    ),
                ))
            }
        })
    }
}

/// An element's attributes, substituted.
struct Attributes(Vec<(String, String)>);

impl Attributes {
    fn get(&self, name: &str) -> Option<String> {
        self.0
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.clone())
    }
}
