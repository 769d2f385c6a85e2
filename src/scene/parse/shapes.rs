//! `[[shapes]]` (transforms, meshes, subdivision, creases) and
//! `[[lights]]`.

use super::values::{direction, invertible, listed, Bound, COLOUR, VECTOR};
use super::Ctx;
use crate::error::{clip, Result, MAX_QUOTED};
use crate::geometry::mesh::MeshData;
use crate::scene::description::{
    BetaRule, Crease, GeometryDesc, MeshSource, NormalsMode, PointLightDesc, ShapeDesc,
    SubdivisionDesc,
};
use crate::scene::schema;
use crate::scene::tree::{KeyPath, Node, Value};
use crate::settings::Named;
use glam::{DMat4, DQuat, DVec2, DVec3};

impl Ctx<'_> {
    pub(super) fn shape(
        &self,
        s: &schema::Shape,
        i: usize,
        materials: &[String],
    ) -> Result<ShapeDesc> {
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

    pub(super) fn transform(&self, t: Option<&schema::Transform>, p: &KeyPath) -> Result<DMat4> {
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

    pub(super) fn mesh(&self, s: &schema::Shape, p: &KeyPath) -> Result<GeometryDesc> {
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

    pub(super) fn inline_mesh(&self, s: &schema::Shape, p: &KeyPath) -> Result<MeshData> {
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
        crate::geometry::mesh::weld_positions(&mut mesh);
        Ok(mesh)
    }

    pub(super) fn subdivision(
        &self,
        d: &schema::Subdivision,
        p: &KeyPath,
    ) -> Result<SubdivisionDesc> {
        let lk = p.key("levels");
        let lnode = self.required(&d.levels, &lk, "an integer from 0 to 8")?;
        let levels = self.integer(lnode, &lk)?;
        let levels = crate::settings::ranges::subdivision_levels(levels)
            .map_err(|m| self.error_at(lnode, &lk, format!("{m}, got {}", self.show(lnode))))?;
        let beta =
            self.optional_choice(&d.beta, &p.key("beta"), BetaRule::NAMES, BetaRule::Loop)?;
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
    pub(super) fn creases(&self, node: &Node, ck: &KeyPath) -> Result<Vec<Crease>> {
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

    pub(super) fn light(&self, l: &schema::Light, i: usize) -> Result<PointLightDesc> {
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
