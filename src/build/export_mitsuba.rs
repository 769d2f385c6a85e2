//! `render export-mitsuba`: a Mitsuba 3 XML scene (and binary PLY meshes)
//! that means exactly what our scene means.
//!
//! Mitsuba's defaults differ from ours in places, so every one of ours is
//! stated: diffuse and conductors are wrapped in `twosided` (Mitsuba's are
//! one-sided); the film's `rfilter` is given (Mitsuba defaults to
//! gaussian); the dielectric's `ext_ior` is given (Mitsuba's default is
//! not vacuum); meshes are written as PLY with our uvs as they are (no OBJ
//! v-flip) and `face_normals` where we shade flat (Mitsuba would otherwise
//! compute smooth normals); image textures get a `to_uv` that flips v,
//! because Mitsuba addresses bitmaps from the top row; the checkerboard's
//! `to_uv` maps our `scale` onto Mitsuba's half-period squares. Mitsuba has
//! no ray differentials: our `texture_filter` becomes the bitmap's
//! `filter_type` (`nearest` for `none`, else `bilinear`) and the checkerboard
//! is point-sampled there; filtered and unfiltered renders converge to the
//! same image, so the references stay valid.
//!
//! The geometry is what limn renders: shapes come from
//! [`crate::build::shapes::shape_geometry`], in scene coordinates.

use crate::build::shapes::{shape_geometry, WorldGeometry};
use crate::error::{Error, Result};
use crate::geometry::mesh::MeshData;
use crate::io::output::write_atomically;
use crate::scene::description::*;
use crate::settings::Named;
use glam::{DVec2, DVec3};
use std::collections::HashMap;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

fn rgb(c: DVec3) -> String {
    format!("{}, {}, {}", c.x, c.y, c.z)
}

fn vec3(c: DVec3) -> String {
    format!("{}, {}, {}", c.x, c.y, c.z)
}

/// Write `DIR/scene.xml` and `DIR/meshes/*.ply` (and copies of image
/// textures into `DIR/textures/`). Returns the XML's path.
pub fn export_mitsuba(desc: &SceneDescription, dir: &Path) -> Result<PathBuf> {
    let fail =
        |e: std::io::Error, p: &Path| Error::runtime(format!("cannot write {}: {e}", p.display()));
    std::fs::create_dir_all(dir.join("meshes")).map_err(|e| fail(e, dir))?;
    let mut xml = String::new();
    let _ = writeln!(xml, "<?xml version=\"1.0\" encoding=\"utf-8\"?>");
    let _ = writeln!(
        xml,
        "<!-- Exported by limn from {}: the same scene for Mitsuba 3. -->",
        desc.file.display()
    );
    let _ = writeln!(xml, "<scene version=\"3.0.0\">");
    integrator_xml(&mut xml, &desc.render)?;
    sensor_xml(&mut xml, desc)?;
    let mut textures: HashMap<PathBuf, String> = HashMap::new();
    for (i, m) in desc.materials.iter().enumerate() {
        let _ = writeln!(
            xml,
            "{}",
            material_xml(i, m, desc.render.texture_filter, dir, &mut textures)?
        );
    }
    let room = crate::scene::limits::max_triangles(desc.render.allow_huge);
    for (i, sd) in desc.shapes.iter().enumerate() {
        shape_xml(&mut xml, i, sd, room, dir)?;
    }
    emitters_xml(&mut xml, desc, dir, &mut textures)?;
    let _ = writeln!(xml, "</scene>");
    let path = dir.join("scene.xml");
    write_atomically(&path, |w| {
        w.write_all(xml.as_bytes()).map_err(|e| e.to_string())
    })?;
    Ok(path)
}

/// The `<integrator>`: `path`, or the `aov` of an AOV integrator Mitsuba
/// has.
fn integrator_xml(xml: &mut String, r: &RenderSettings) -> Result<()> {
    match r.integrator {
        IntegratorKind::Path => {
            let _ = writeln!(xml, "    <integrator type=\"path\">");
            let _ = writeln!(
                xml,
                "        <integer name=\"max_depth\" value=\"{}\"/>",
                r.max_depth
            );
            let _ = writeln!(
                xml,
                "        <integer name=\"rr_depth\" value=\"{}\"/>",
                r.rr_depth
            );
            if r.hide_emitters {
                let _ = writeln!(
                    xml,
                    "        <boolean name=\"hide_emitters\" value=\"true\"/>"
                );
            }
            let _ = writeln!(xml, "    </integrator>");
        }
        IntegratorKind::Depth => {
            let _ = writeln!(xml, "    <integrator type=\"aov\"><string name=\"aovs\" value=\"d:depth\"/></integrator>");
        }
        IntegratorKind::Normals => {
            let _ = writeln!(xml, "    <integrator type=\"aov\"><string name=\"aovs\" value=\"n:sh_normal\"/></integrator>");
        }
        IntegratorKind::Uv => {
            let _ = writeln!(
                xml,
                "    <integrator type=\"aov\"><string name=\"aovs\" value=\"uv:uv\"/></integrator>"
            );
        }
        IntegratorKind::Footprint => {
            return Err(
                Error::input("Mitsuba 3 has no ray differentials, so no `footprint` AOV")
                    .at_key("render.integrator"),
            );
        }
        IntegratorKind::Albedo => {
            return Err(Error::input(
                "Mitsuba 3 has no AOV with our `albedo` meaning (white for conductors and dielectrics)",
            )
            .at_key("render.integrator"));
        }
    }
    Ok(())
}

/// The `<sensor>`: the camera, its sampler and its film.
fn sensor_xml(xml: &mut String, desc: &SceneDescription) -> Result<()> {
    let r = &desc.render;
    let c = &desc.camera;
    // Without clipping planes of its own, the camera gets ones outside
    // the scene: Mitsuba's near_clip defaults to 0.01, which would cut
    // into a small scene.
    let (lo, hi) = bounds(desc)?;
    let extent = (hi - lo)
        .max_element()
        .max((c.look_at - c.eye).length())
        .max(1e-300);
    let far = ((hi - c.eye).abs().max(lo - c.eye).abs()).length() * 4.0 + extent;
    let _ = writeln!(xml, "    <sensor type=\"perspective\">");
    let _ = writeln!(xml, "        <float name=\"fov\" value=\"{}\"/>", c.fov);
    // Mitsuba's fov_axis names are the scene format's.
    let axis = c.fov_axis.name();
    let _ = writeln!(xml, "        <string name=\"fov_axis\" value=\"{axis}\"/>");
    let _ = writeln!(
        xml,
        "        <float name=\"near_clip\" value=\"{}\"/>",
        c.clip
            .map_or(extent * 1e-6, |(near, _)| near.max(extent * 1e-6))
    );
    let _ = writeln!(
        xml,
        "        <float name=\"far_clip\" value=\"{}\"/>",
        c.clip
            .map(|(_, f)| f)
            .filter(|f| f.is_finite())
            .unwrap_or(far.max(extent * 10.0))
    );
    let _ = writeln!(xml, "        <transform name=\"to_world\">");
    let _ = writeln!(
        xml,
        "            <lookat origin=\"{}\" target=\"{}\" up=\"{}\"/>",
        vec3(c.eye),
        vec3(c.look_at),
        vec3(c.up)
    );
    let _ = writeln!(xml, "        </transform>");
    // The sampler changes only the noise, never the image. limn's
    // multijitter is Mitsuba's; Mitsuba has no Owen-scrambled Sobol'
    // sampler, and its stratified ones round some sample counts, so a
    // Sobol' or independent scene keeps Mitsuba's default, which renders
    // exactly r.spp samples.
    let mitsuba_sampler = match r.sampler {
        SamplerKind::Multijitter => {
            let (m, n) = crate::sampling::multijitter::strata(r.spp);
            if m * n != r.spp {
                let _ = writeln!(
                    xml,
                    "        <!-- multijitter: Mitsuba renders its whole grid, {n}x{m}, {} samples; \
                     limn renders {} of its cells. The image is the same, only the noise differs. -->",
                    m * n,
                    r.spp
                );
            }
            "multijitter"
        }
        SamplerKind::Sobol => {
            let _ = writeln!(
                xml,
                "        <!-- limn's render.sampler is \"sobol\"; Mitsuba's nearest is \"multijitter\" \
                 (it rounds some counts, e.g. 128 to 132). Either way the image is the same, only the noise differs. -->"
            );
            "independent"
        }
        SamplerKind::Independent => "independent",
    };
    let _ = writeln!(xml, "        <sampler type=\"{mitsuba_sampler}\">");
    let _ = writeln!(
        xml,
        "            <integer name=\"sample_count\" value=\"{}\"/>",
        r.spp
    );
    let _ = writeln!(
        xml,
        "            <integer name=\"seed\" value=\"{}\"/>",
        r.seed.min(i32::MAX as u64)
    );
    let _ = writeln!(xml, "        </sampler>");
    let _ = writeln!(xml, "        <film type=\"hdrfilm\">");
    let _ = writeln!(
        xml,
        "            <integer name=\"width\" value=\"{}\"/>",
        r.width
    );
    let _ = writeln!(
        xml,
        "            <integer name=\"height\" value=\"{}\"/>",
        r.height
    );
    let _ = writeln!(
        xml,
        "            <string name=\"pixel_format\" value=\"rgb\"/>"
    );
    match r.filter {
        FilterKind::Box => {
            let _ = writeln!(xml, "            <rfilter type=\"box\"/>");
        }
        FilterKind::Gaussian => {
            let _ = writeln!(xml, "            <rfilter type=\"gaussian\"><float name=\"stddev\" value=\"0.5\"/></rfilter>");
        }
        FilterKind::Tent => {
            let _ = writeln!(
                xml,
                "            <rfilter type=\"tent\"><float name=\"radius\" value=\"1\"/></rfilter>"
            );
        }
    }
    let _ = writeln!(xml, "        </film>");
    let _ = writeln!(xml, "    </sensor>");
    Ok(())
}

/// One `<shape>`, its mesh written to `meshes/shapeI.ply` under `dir`.
fn shape_xml(xml: &mut String, i: usize, sd: &ShapeDesc, room: u64, dir: &Path) -> Result<()> {
    let geometry = shape_geometry(sd, room)?;
    let emitter = sd
        .emission
        .filter(|e| e.max_element() > 0.0)
        .map(|e| {
            format!(
                "        <emitter type=\"area\"><rgb name=\"radiance\" value=\"{}\"/></emitter>\n",
                rgb(e)
            )
        })
        .unwrap_or_default();
    let _ = writeln!(xml, "    <!-- {} -->", sd.name.replace("--", "- -"));
    match geometry {
        WorldGeometry::Sphere { center, radius } => {
            let _ = writeln!(xml, "    <shape type=\"sphere\">");
            let _ = writeln!(
                xml,
                "        <point name=\"center\" x=\"{}\" y=\"{}\" z=\"{}\"/>",
                center.x, center.y, center.z
            );
            let _ = writeln!(xml, "        <float name=\"radius\" value=\"{radius}\"/>");
        }
        WorldGeometry::Disk { center, u, v, flip } => {
            // Local z goes to the front normal (unit), so the matrix's
            // determinant has the sign that puts Mitsuba's normal
            // (the inverse transpose of +z) on the same side.
            let n = u.cross(v).normalize() * if flip { -1.0 } else { 1.0 };
            let cols = [u, v, n, center];
            let value: Vec<String> = (0..3)
                .flat_map(|r| (0..4).map(move |c| cols[c][r].to_string()))
                .chain(["0", "0", "0", "1"].map(String::from))
                .collect();
            let _ = writeln!(xml, "    <shape type=\"disk\">");
            let _ = writeln!(
                xml,
                "        <transform name=\"to_world\"><matrix value=\"{}\"/></transform>",
                value.join(" ")
            );
        }
        WorldGeometry::Mesh(md) => {
            let file = format!("meshes/shape{i}.ply");
            let flat = md.normals.is_empty();
            write_ply(&dir.join(&file), &md)?;
            let _ = writeln!(xml, "    <shape type=\"ply\">");
            let _ = writeln!(xml, "        <string name=\"filename\" value=\"{file}\"/>");
            if flat {
                let _ = writeln!(
                    xml,
                    "        <boolean name=\"face_normals\" value=\"true\"/>"
                );
            }
        }
    }
    let _ = writeln!(xml, "        <ref id=\"mat{}\"/>", sd.material);
    xml.push_str(&emitter);
    let _ = writeln!(xml, "    </shape>");
    Ok(())
}

/// The point lights, the constant environment and the environment map.
fn emitters_xml(
    xml: &mut String,
    desc: &SceneDescription,
    dir: &Path,
    textures: &mut HashMap<PathBuf, String>,
) -> Result<()> {
    for pl in &desc.point_lights {
        let _ = writeln!(xml, "    <emitter type=\"point\">");
        let _ = writeln!(
            xml,
            "        <point name=\"position\" x=\"{}\" y=\"{}\" z=\"{}\"/>",
            pl.position.x, pl.position.y, pl.position.z
        );
        let _ = writeln!(
            xml,
            "        <rgb name=\"intensity\" value=\"{}\"/>",
            rgb(pl.intensity)
        );
        let _ = writeln!(xml, "    </emitter>");
    }
    if let Some(env) = desc.environment {
        let _ = writeln!(
            xml,
            "    <emitter type=\"constant\"><rgb name=\"radiance\" value=\"{}\"/></emitter>",
            rgb(env)
        );
    }
    if let Some(e) = &desc.environment_map {
        let name = copy_texture(&e.file, dir, textures)?;
        let m = e.to_world;
        let rows: Vec<String> = (0..4)
            .flat_map(|r| {
                (0..4).map(move |c| match (r, c) {
                    (3, 3) => "1".to_string(),
                    (3, _) | (_, 3) => "0".to_string(),
                    _ => m.col(c)[r].to_string(),
                })
            })
            .collect();
        let _ = writeln!(
            xml,
            "    <emitter type=\"envmap\"><string name=\"filename\" value=\"{name}\"/>\
             <float name=\"scale\" value=\"{}\"/>\
             <transform name=\"to_world\"><matrix value=\"{}\"/></transform></emitter>",
            e.scale,
            rows.join(" ")
        );
    }
    Ok(())
}

fn material_xml(
    i: usize,
    m: &MaterialDesc,
    filter: TextureFilter,
    dir: &Path,
    textures: &mut HashMap<PathBuf, String>,
) -> Result<String> {
    let inner = match m {
        MaterialDesc::Diffuse {
            reflectance,
            one_sided,
        } => {
            let refl = texture_xml("reflectance", reflectance, filter, dir, textures)?;
            sided(i, *one_sided, &format!("type=\"diffuse\">{refl}"))
        }
        MaterialDesc::Conductor {
            eta,
            k,
            alpha_u,
            alpha_v,
            distribution,
            specular_reflectance,
            one_sided,
        } => {
            let tint = format!(
                "<rgb name=\"specular_reflectance\" value=\"{}\"/>",
                rgb(*specular_reflectance)
            );
            // An isotropic surface is written with `alpha`, the form
            // Mitsuba documents for it.
            let alpha = if alpha_u == alpha_v {
                format!("<float name=\"alpha\" value=\"{alpha_u}\"/>")
            } else {
                format!(
                    "<float name=\"alpha_u\" value=\"{alpha_u}\"/><float name=\"alpha_v\" value=\"{alpha_v}\"/>"
                )
            };
            let body = if *alpha_u == 0.0 && *alpha_v == 0.0 {
                format!(
                    "type=\"conductor\">\
                     <rgb name=\"eta\" value=\"{}\"/><rgb name=\"k\" value=\"{}\"/>{tint}",
                    rgb(*eta),
                    rgb(*k)
                )
            } else {
                format!(
                    "type=\"roughconductor\">\
                     <string name=\"distribution\" value=\"{}\"/>{alpha}\
                     <boolean name=\"sample_visible\" value=\"true\"/>\
                     <rgb name=\"eta\" value=\"{}\"/><rgb name=\"k\" value=\"{}\"/>{tint}",
                    distribution.name(),
                    rgb(*eta),
                    rgb(*k)
                )
            };
            sided(i, *one_sided, &body)
        }
        MaterialDesc::Dielectric { ior, ext_ior } => format!(
            "<bsdf type=\"dielectric\" id=\"mat{i}\"><float name=\"int_ior\" value=\"{ior}\"/>\
             <float name=\"ext_ior\" value=\"{ext_ior}\"/></bsdf>"
        ),
        MaterialDesc::Plastic {
            reflectance,
            ior,
            ext_ior,
            roughness,
            distribution,
            specular_reflectance,
            nonlinear,
            one_sided,
        } => {
            let refl = texture_xml("diffuse_reflectance", reflectance, filter, dir, textures)?;
            let rough = if *roughness > 0.0 {
                format!(
                    "<string name=\"distribution\" value=\"{}\"/>\
                     <float name=\"alpha\" value=\"{roughness}\"/>",
                    distribution.name()
                )
            } else {
                String::new()
            };
            let body = format!(
                "type=\"{}\">{refl}{rough}\
                 <rgb name=\"specular_reflectance\" value=\"{}\"/>\
                 <float name=\"int_ior\" value=\"{ior}\"/><float name=\"ext_ior\" value=\"{ext_ior}\"/>\
                 <boolean name=\"nonlinear\" value=\"{nonlinear}\"/>",
                if *roughness > 0.0 { "roughplastic" } else { "plastic" },
                rgb(*specular_reflectance),
            );
            sided(i, *one_sided, &body)
        }
    };
    Ok(format!("    {inner}"))
}

/// A colour or texture as the Mitsuba parameter `param`.
fn texture_xml(
    param: &str,
    t: &TextureDesc,
    filter: TextureFilter,
    dir: &Path,
    textures: &mut HashMap<PathBuf, String>,
) -> Result<String> {
    Ok(match t {
        TextureDesc::Constant(c) => {
            format!("<rgb name=\"{param}\" value=\"{}\"/>", rgb(*c))
        }
        TextureDesc::Checkerboard {
            color0,
            color1,
            scale,
            offset,
        } => {
            // Mitsuba: color0 where (frac(u') > ½) == (frac(v') > ½),
            // squares of side ½ in u'. With u' = (u·su + ou)/2 its square
            // index is floor(u·su + ou), and equal parities mean an even
            // sum: our color0.
            format!(
                "<texture type=\"checkerboard\" name=\"{param}\">\
                 <rgb name=\"color0\" value=\"{}\"/><rgb name=\"color1\" value=\"{}\"/>\
                 <transform name=\"to_uv\"><scale x=\"{}\" y=\"{}\"/><translate x=\"{}\" y=\"{}\"/></transform></texture>",
                rgb(*color0),
                rgb(*color1),
                scale.x / 2.0,
                scale.y / 2.0,
                offset.x / 2.0,
                offset.y / 2.0
            )
        }
        TextureDesc::Image {
            file,
            scale,
            offset,
            wrap,
            raw,
            ..
        } => {
            let name = copy_texture(file, dir, textures)?;
            // Mitsuba's bitmap has no mip-maps: `none` (our nearest
            // texel) is its `nearest`; every other filter of ours is
            // exported as `bilinear`, its best, which converges to
            // the same pixel integral (docs/mitsuba.md).
            let ft = match filter {
                TextureFilter::None => "nearest",
                _ => "bilinear",
            };
            // v' = 1 − (sv·v + ov): Mitsuba's v = 0 is the image's top row.
            format!(
                "<texture type=\"bitmap\" name=\"{param}\">\
                 <string name=\"filename\" value=\"{name}\"/>\
                 <string name=\"filter_type\" value=\"{ft}\"/>\
                 <string name=\"wrap_mode\" value=\"{}\"/>\
                 <boolean name=\"raw\" value=\"{raw}\"/>\
                 <transform name=\"to_uv\"><scale x=\"{}\" y=\"{}\"/><translate x=\"{}\" y=\"{}\"/></transform></texture>",
                wrap.name(),
                scale.x,
                -scale.y,
                offset.x,
                1.0 - offset.y
            )
        }
    })
}

/// BSDF `body` (its type attribute, `>` and children) as material `i`:
/// bare where it is one-sided, as Mitsuba's BSDFs are, else in `twosided`.
fn sided(i: usize, one_sided: bool, body: &str) -> String {
    if one_sided {
        format!("<bsdf id=\"mat{i}\" {body}</bsdf>")
    } else {
        format!("<bsdf type=\"twosided\" id=\"mat{i}\"><bsdf {body}</bsdf></bsdf>")
    }
}

fn copy_texture(
    file: &Path,
    dir: &Path,
    textures: &mut HashMap<PathBuf, String>,
) -> Result<String> {
    if let Some(name) = textures.get(file) {
        return Ok(name.clone());
    }
    let ext = file.extension().and_then(|e| e.to_str()).unwrap_or("png");
    let name = format!("textures/texture{}.{ext}", textures.len());
    std::fs::create_dir_all(dir.join("textures"))
        .and_then(|_| std::fs::copy(file, dir.join(&name)))
        .map_err(|e| {
            Error::input(format!("cannot copy texture {}: {e}", file.display())).in_file(file)
        })?;
    textures.insert(file.to_path_buf(), name.clone());
    Ok(name)
}

/// Bounds of the scene's geometry (for the camera's clipping range).
fn bounds(desc: &SceneDescription) -> Result<(DVec3, DVec3)> {
    let mut lo = DVec3::splat(f64::INFINITY);
    let mut hi = DVec3::splat(f64::NEG_INFINITY);
    let room = crate::scene::limits::max_triangles(desc.render.allow_huge);
    for sd in &desc.shapes {
        match &sd.geometry {
            GeometryDesc::Sphere { center, radius } => {
                lo = lo.min(*center - *radius);
                hi = hi.max(*center + *radius);
            }
            _ => match shape_geometry(sd, room)? {
                WorldGeometry::Mesh(md) => {
                    for p in &md.positions {
                        lo = lo.min(*p);
                        hi = hi.max(*p);
                    }
                }
                WorldGeometry::Disk { center, u, v, .. } => {
                    let e = (u * u + v * v).powf(0.5);
                    lo = lo.min(center - e);
                    hi = hi.max(center + e);
                }
                WorldGeometry::Sphere { .. } => {}
            },
        }
    }
    if !(lo.x <= hi.x) {
        lo = desc.camera.eye;
        hi = desc.camera.look_at;
    }
    Ok((lo.min(hi), hi.max(lo)))
}

/// A binary PLY with one vertex per distinct (position, uv, normal) corner.
/// Every vertex gets a uv: triangles without uvs get ours by default,
/// (0,0), (1,0), (0,1) at their corners. Normals are written when the mesh
/// has shading normals; a triangle without them gets its face normal.
fn write_ply(path: &Path, md: &MeshData) -> Result<()> {
    let smooth = !md.normals.is_empty();
    let mut index: HashMap<(u32, u32, u32, u32), u32> = HashMap::new();
    let mut verts: Vec<(DVec3, DVec2, DVec3)> = Vec::new();
    let mut faces: Vec<[u32; 3]> = Vec::with_capacity(md.triangles.len());
    let default_uv = [DVec2::ZERO, DVec2::X, DVec2::Y];
    for (f, t) in md.triangles.iter().enumerate() {
        let uvt = md.uv_triangles.get(f).copied().flatten();
        let nt = md.normal_triangles.get(f).copied().flatten();
        let p = t.map(|i| md.positions[i as usize]);
        let face_n = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
        let mut face = [0u32; 3];
        for c in 0..3 {
            // Corners keyed by what they carry; default uvs and face normals
            // are per triangle, so key them by the face.
            let uv_key = uvt.map_or(u32::MAX - c as u32, |u| u[c]);
            let n_key = if smooth {
                nt.map_or(u32::MAX, |n| n[c])
            } else {
                0
            };
            let face_key = if uvt.is_none() || (smooth && nt.is_none()) {
                f as u32
            } else {
                u32::MAX
            };
            let key = (t[c], uv_key, n_key, face_key);
            let next = verts.len() as u32;
            let id = *index.entry(key).or_insert_with(|| {
                let uv = uvt.map_or(default_uv[c], |u| md.uvs[u[c] as usize]);
                let n = match nt {
                    Some(n) if smooth => md.normals[n[c] as usize].normalize_or_zero(),
                    _ => face_n,
                };
                verts.push((md.positions[t[c] as usize], uv, n));
                next
            });
            face[c] = id;
        }
        faces.push(face);
    }
    let mut header =
        String::from("ply\nformat binary_little_endian 1.0\ncomment exported by limn\n");
    let _ = writeln!(header, "element vertex {}", verts.len());
    header.push_str("property float x\nproperty float y\nproperty float z\n");
    if smooth {
        header.push_str("property float nx\nproperty float ny\nproperty float nz\n");
    }
    header.push_str("property float u\nproperty float v\n");
    let _ = writeln!(header, "element face {}", faces.len());
    header.push_str("property list uchar int vertex_indices\nend_header\n");
    let mut bytes = header.into_bytes();
    for (p, uv, n) in &verts {
        let mut vals = vec![p.x as f32, p.y as f32, p.z as f32];
        if smooth {
            vals.extend([n.x as f32, n.y as f32, n.z as f32]);
        }
        vals.extend([uv.x as f32, uv.y as f32]);
        for v in vals {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
    }
    for f in &faces {
        bytes.push(3);
        for i in f {
            bytes.extend_from_slice(&(*i as i32).to_le_bytes());
        }
    }
    write_atomically(path, |w| w.write_all(&bytes).map_err(|e| e.to_string()))
}
