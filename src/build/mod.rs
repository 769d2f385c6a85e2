//! Building the world: description (f64) → the scene the integrators read
//! ([`crate::world::Scene`]: f32, render frame, the BVH). Shapes are first
//! read, subdivided and placed in scene coordinates by [`shapes`], which
//! the Mitsuba exporter ([`export_mitsuba`]) shares; [`geometry_cache`]
//! keeps that work for the next render of the same geometry.
//!
//! Meshes are loaded and transformed in f64, then everything moves into a
//! frame centred on the scene's bounds and scaled to unit size, so f32
//! keeps its full relative precision wherever the scene sits and whatever
//! its units. The image does not change: lengths scale uniformly, point
//! light intensities by the square of the scale.

pub mod export_mitsuba;
pub mod geometry_cache;
pub mod shapes;

use crate::accel::bvh::preset_for;
use crate::accel::Bvh;
use crate::camera::{image_plane_half_extents, Camera};
use crate::error::{Error, Result};
use crate::geometry::disk::Disk;
use crate::geometry::mesh::MeshData;
use crate::geometry::primitive::Primitive;
use crate::geometry::sphere::Sphere;
use crate::light::{
    Distribution1D, EnvironmentMap, Light, LightSet, LightTracer, Target, NO_PRIMITIVE,
};
use crate::material::microfacet::{Microfacet, MicrofacetKind};
use crate::material::plastic::PlasticCoating;
use crate::material::{ImageTexture, Material, MipMap, Texture};
use crate::sampling::filter::Filter;
use crate::scene::description::*;
use crate::world::{Mesh, RenderFrame, Scene, Shape};
use geometry_cache::{CachedGeometry, CachedShape, GeometryCache, PrimitiveKey};
use glam::{DVec3, Vec2, Vec3};
use shapes::{shape_geometry, WorldGeometry};
use std::collections::HashMap;
use std::convert::Infallible;
use std::path::PathBuf;

pub fn build_scene(desc: &SceneDescription) -> Result<Scene> {
    build_scene_cached(desc, None)
}

/// [`build_scene`], taking the geometry (meshes subdivided and placed,
/// spheres, the BVH's tree) from `cache` where it holds this scene's, and
/// writing it there where not (a failed write is a warning). The scene is
/// the same either way, bit for bit.
pub fn build_scene_cached(desc: &SceneDescription, cache: Option<&GeometryCache>) -> Result<Scene> {
    let mut cached = cache.and_then(|c| {
        let g = c.load()?;
        let fits = g.shapes.len() == desc.shapes.len()
            && g.shapes.iter().zip(&desc.shapes).all(|(cs, sd)| {
                matches!(
                    (cs, &sd.geometry),
                    (CachedShape::Sphere { .. }, GeometryDesc::Sphere { .. })
                        | (CachedShape::Disk { .. }, GeometryDesc::Disk { .. })
                        | (
                            CachedShape::Mesh(_),
                            GeometryDesc::Rectangle { .. } | GeometryDesc::Mesh { .. }
                        )
                )
            });
        if !fits {
            eprintln!(
                "warning: geometry cache {} does not fit the scene's shapes; building the geometry instead",
                c.file.display()
            );
        }
        // The key leaves `allow_huge` out: a file an --allow-huge run wrote
        // is held to this run's budget, and past it the build reports it.
        let triangles: u64 = g
            .shapes
            .iter()
            .map(|s| match s {
                CachedShape::Mesh(m) => m.triangles.len() as u64,
                CachedShape::Sphere { .. } | CachedShape::Disk { .. } => 0,
            })
            .sum();
        let within = triangles <= crate::scene::limits::max_triangles(desc.render.allow_huge);
        // The tree is the one a build would make: its preset depends on
        // the render's samples (which the cache's name leaves out) or on
        // LIMN_BVH_BUILD.
        let preset = preset_for(g.primitives.len(), camera_samples(desc));
        let same_tree = g.preset == preset;
        if fits && !same_tree {
            eprintln!(
                "note: geometry cache {} holds a BVH built with the {} preset; this render's \
                 is {}: building it instead",
                c.file.display(),
                g.preset.name(),
                preset.name()
            );
        }
        (fits && within && same_tree).then_some(g)
    });
    let (frame, (lo, hi), geometries) = match &mut cached {
        Some(g) => (g.frame, g.bounds, None),
        None => {
            let geometries = world_geometries(desc)?;
            let (frame, bounds) = render_frame(&geometries, desc.camera.eye);
            check_shape_sizes(desc, &geometries)?;
            (frame, bounds, Some(geometries))
        }
    };
    let s = frame.scale;
    check_frame(desc, &frame)?;

    let max_texels = crate::scene::limits::max_texels(desc.render.allow_huge);
    let mut images = Vec::new();
    let mut image_index: HashMap<(PathBuf, bool, WrapMode), u32> = HashMap::new();
    let mut materials = Vec::with_capacity(desc.materials.len());
    for m in &desc.materials {
        materials.push(match m {
            MaterialDesc::Diffuse { reflectance, .. } => Material::Diffuse {
                reflectance: texture(reflectance, &mut images, &mut image_index, max_texels)?,
            },
            MaterialDesc::Conductor {
                eta,
                k,
                alpha_u,
                alpha_v,
                distribution,
                specular_reflectance,
                ..
            } => Material::Conductor {
                eta: eta.as_vec3(),
                k: k.as_vec3(),
                alpha_u: *alpha_u as f32,
                alpha_v: *alpha_v as f32,
                distribution: microfacet_kind(*distribution),
                tint: specular_reflectance.as_vec3(),
            },
            MaterialDesc::Plastic {
                reflectance,
                ior,
                ext_ior,
                roughness,
                distribution,
                specular_reflectance,
                nonlinear,
                ..
            } => {
                let reflectance = texture(reflectance, &mut images, &mut image_index, max_texels)?;
                let mean = texture_mean(&reflectance, &images);
                let rough = (*roughness > 0.0)
                    .then(|| Microfacet::new(microfacet_kind(*distribution), *roughness as f32));
                Material::Plastic {
                    reflectance,
                    coating: Box::new(PlasticCoating::new(
                        (*ior / *ext_ior) as f32,
                        specular_reflectance.as_vec3(),
                        *nonlinear,
                        mean,
                        rough,
                    )),
                }
            }
            MaterialDesc::Dielectric { ior, ext_ior } => Material::Dielectric {
                eta: (*ior / *ext_ior) as f32,
            },
        });
    }

    // Each shape's geometry in the render frame (a mesh's f64 data is
    // dropped as it is converted).
    let placed: Vec<CachedShape<Mesh>> = match (geometries, &mut cached) {
        (Some(geometries), _) => geometries
            .into_iter()
            .enumerate()
            .map(|(i, g)| {
                g.map_mesh(|md| {
                    let material = &materials[desc.shapes[i].material];
                    let partials = material.uses_textures()
                        || material.may_sample_delta()
                        || desc.render.integrator == IntegratorKind::Footprint;
                    let tangents = material.is_anisotropic();
                    render_mesh(md, &frame, i as u32, partials, tangents)
                })
            })
            .collect(),
        (None, Some(g)) => std::mem::take(&mut g.shapes),
        (None, None) => unreachable!("the geometry is either built or cached"),
    };
    // The analytic shapes: by shape index, each as it is in scene
    // coordinates (for the cache) and as its primitive in the render frame.
    let mut analytic_placed: Vec<(usize, CachedShape<Infallible>)> = Vec::new();
    let mut analytic: Vec<(u32, Primitive)> = Vec::new();
    let mut meshes = Vec::new();
    let mut shapes = Vec::with_capacity(desc.shapes.len());
    let mut lights = Vec::new();
    for (i, (sd, g)) in desc.shapes.iter().zip(placed).enumerate() {
        let shape_id = i as u32;
        let emission = sd
            .emission
            .filter(|e| e.max_element() > 0.0)
            .map(|e| e.as_vec3());
        let mut light = None;
        match g {
            CachedShape::Sphere { center, radius } => {
                let sphere = Sphere::from_f64(frame.to_render(center), radius * s);
                analytic_placed.push((i, CachedShape::Sphere { center, radius }));
                analytic.push((
                    shape_id,
                    Primitive::Sphere {
                        sphere,
                        shape: shape_id,
                    },
                ));
                if let Some(e) = emission {
                    light = Some(lights.len() as u32);
                    lights.push(Light::Sphere {
                        shape: shape_id,
                        sphere,
                        emission: e,
                        primitive: NO_PRIMITIVE,
                    });
                }
            }
            CachedShape::Disk { center, u, v, flip } => {
                let disk = Disk {
                    center: frame.to_render(center).as_vec3(),
                    u: (u * s).as_vec3(),
                    v: (v * s).as_vec3(),
                    flip,
                };
                analytic_placed.push((i, CachedShape::Disk { center, u, v, flip }));
                analytic.push((
                    shape_id,
                    Primitive::Disk {
                        disk,
                        shape: shape_id,
                    },
                ));
                if let Some(e) = emission.filter(|_| disk.area() > 0.0) {
                    light = Some(lights.len() as u32);
                    lights.push(Light::Disk {
                        shape: shape_id,
                        disk,
                        emission: e,
                    });
                }
            }
            CachedShape::Mesh(mesh) => {
                if let Some(e) = emission {
                    let (emitting, areas): (Vec<_>, Vec<_>) =
                        mesh_triangles(&mesh).map(|(_, p, area)| (p, area)).unzip();
                    if let Some(d) = Distribution1D::new(&areas) {
                        light = Some(lights.len() as u32);
                        lights.push(Light::triangles(shape_id, emitting, d, e));
                    }
                }
                meshes.push(mesh);
            }
        }
        let one_sided = desc.materials[sd.material].one_sided();
        shapes.push(Shape {
            name: sd.name.clone(),
            material: sd.material as u32,
            emission,
            light,
            one_sided,
        });
    }
    for pl in &desc.point_lights {
        if pl.intensity.max_element() > 0.0 {
            lights.push(Light::Point {
                position: frame.to_render(pl.position).as_vec3(),
                intensity: (pl.intensity * (s * s)).as_vec3(),
            });
        }
    }
    let environment_radiance = desc.environment.unwrap_or(DVec3::ZERO).as_vec3();
    let mut environment = None;
    if environment_radiance.max_element() > 0.0 {
        environment = Some(lights.len() as u32);
        lights.push(Light::Environment {
            radiance: environment_radiance,
        });
    }
    if let Some(e) = &desc.environment_map {
        if let Some(map) = environment_map(e, max_texels)? {
            environment = Some(lights.len() as u32);
            lights.push(Light::EnvironmentMap(std::sync::Arc::new(map)));
        }
    }

    let from_cache = cached.take().map(|g| {
        let ordered = cached_primitives(&g.primitives, &meshes, &analytic);
        ordered.and_then(|ordered| Bvh::from_ordered(ordered, g.links, g.preset))
    });
    let built_here = !matches!(from_cache, Some(Some(_)));
    let bvh = match from_cache {
        Some(Some(bvh)) => bvh,
        stale => {
            if let (Some(None), Some(c)) = (stale, cache) {
                eprintln!(
                    "warning: geometry cache {} holds a BVH that is not a tree over the \
                     scene's primitives; building it instead",
                    c.file.display()
                );
            }
            // The tree is built from keys, each primitive made where it is
            // needed: a million triangles' primitives are 48 MB.
            let keys = scene_primitive_keys(&meshes, &analytic, desc.shapes.len());
            let preset = preset_for(keys.len(), camera_samples(desc));
            Bvh::build_from(
                keys.len(),
                |i| primitive(keys[i], &meshes, &analytic),
                preset,
            )
        }
    };
    // Where the BVH put each sphere, for the lights on spheres.
    if lights.iter().any(|l| matches!(l, Light::Sphere { .. })) {
        let sphere_at: HashMap<u32, u32> = bvh
            .primitives
            .iter()
            .enumerate()
            .filter_map(|(i, p)| match p {
                Primitive::Sphere { shape, .. } => Some((*shape, i as u32)),
                _ => None,
            })
            .collect();
        for light in &mut lights {
            if let Light::Sphere {
                shape, primitive, ..
            } = light
            {
                *primitive = sphere_at.get(shape).copied().unwrap_or(NO_PRIMITIVE);
            }
        }
    }
    let lights = LightSet::with_selection(
        lights,
        desc.render.sphere_sampling,
        desc.render.light_selection,
    );

    let cam = &desc.camera;
    let eye = frame.to_render(cam.eye);
    // Scale-free: look_at 1e-200 from the eye, or an up of length 1e-200,
    // would underflow a plain normalize to NaN (a black image).
    let unit = |v: DVec3, key: &str| {
        crate::scene::parse::direction(v).ok_or_else(|| {
            Error::input("gives no direction (zero or not finite)")
                .in_file(&desc.file)
                .at_key(key.to_owned())
        })
    };
    let forward = unit(cam.look_at - cam.eye, "camera.look_at")?;
    let up = unit(cam.up, "camera.up")?;
    let half =
        image_plane_half_extents(cam.fov, cam.fov_axis, desc.render.width, desc.render.height);
    let (rlo, rhi) = (frame.to_render(lo), frame.to_render(hi));
    let camera = Camera::new_f64(
        eye,
        forward,
        up,
        half,
        desc.render.width,
        desc.render.height,
    )
    .with_scene_sphere(0.5 * (rlo + rhi), 0.5 * (rhi - rlo).length() * 1.01 + 1e-9)
    // The render frame scales distances by s.
    .with_clip(cam.clip.map(|(near, far)| (near * s, far * s)));
    let has_textures = materials.iter().any(|m| m.uses_textures());
    let anisotropic = materials.iter().any(|m| m.is_anisotropic());
    // Differentials only where something reads them: a filter over a
    // footprint with a texture to filter, or the footprint AOV.
    let differentials = (has_textures && desc.render.texture_filter.uses_footprint())
        || desc.render.integrator == IntegratorKind::Footprint;
    let images = images
        .into_iter()
        .map(|img| {
            if desc.render.texture_filter.uses_footprint() {
                MipMap::new(img)
            } else {
                MipMap::single(img)
            }
        })
        .collect();
    let mut scene = Scene {
        settings: desc.render.clone(),
        frame,
        camera,
        materials,
        images,
        shapes,
        meshes,
        bvh,
        lights,
        environment,
        has_textures,
        differentials,
        differential_step: differential_step(desc.footprint_spp().unwrap_or(desc.render.spp)),
        parametric: has_textures
            || differentials
            || desc.render.integrator == IntegratorKind::Uv
            || anisotropic,
        light_tracer: None,
        geometry_cached: !built_here,
    };
    scene.light_tracer = light_tracer(&scene);
    if let (Some(c), true) = (cache, built_here) {
        let mut meshes = scene.meshes.iter();
        let mut analytic = analytic_placed.into_iter().peekable();
        let shapes = (0..desc.shapes.len())
            .map(|i| match analytic.next_if(|s| s.0 == i) {
                Some((_, placed)) => Some(placed.map_mesh(|never| match never {})),
                None => meshes.next().map(CachedShape::Mesh),
            })
            .collect::<Option<Vec<_>>>()
            .expect("one analytic shape or mesh per shape");
        let stored = CachedGeometry {
            frame,
            bounds: (lo, hi),
            shapes,
            preset: scene.bvh.preset,
            links: scene.bvh.links(),
            primitives: scene.bvh.primitives.iter().map(PrimitiveKey::of).collect(),
        };
        if let Err(e) = c.store(&stored) {
            eprintln!("warning: {e} (the render goes on without caching its geometry)");
        }
    }
    Ok(scene)
}

/// The camera samples of the whole image, however a render is split into
/// pieces: what the BVH's build preset is chosen by.
fn camera_samples(desc: &SceneDescription) -> u64 {
    u64::from(desc.render.width) * u64::from(desc.render.height) * u64::from(desc.render.spp)
}

/// A mesh's triangles that can be hit (degenerate ones are left out): face
/// index, corners and area.
fn mesh_triangles(mesh: &Mesh) -> impl Iterator<Item = (u32, [Vec3; 3], f64)> + '_ {
    mesh.triangles.iter().enumerate().filter_map(|(f, t)| {
        let p = [
            mesh.positions[t[0] as usize],
            mesh.positions[t[1] as usize],
            mesh.positions[t[2] as usize],
        ];
        let area = 0.5 * crate::geometry::triangle::area_vector(p).length();
        let hittable = area > 0.0 && (p[1] - p[0]).cross(p[2] - p[0]) != Vec3::ZERO;
        hittable.then_some((f as u32, p, area))
    })
}

/// Every primitive's key, shape by shape: the `analytic` ones by shape
/// index, the meshes' hittable triangles in shape order.
fn scene_primitive_keys(
    meshes: &[Mesh],
    analytic: &[(u32, Primitive)],
    shapes: usize,
) -> Vec<PrimitiveKey> {
    let count = analytic.len() + meshes.iter().map(|m| m.triangles.len()).sum::<usize>();
    let mut out = Vec::with_capacity(count);
    let mut mesh = meshes.iter().enumerate().peekable();
    let mut one = analytic.iter().peekable();
    for shape in 0..shapes as u32 {
        if one.next_if(|s| s.0 == shape).is_some() {
            out.push(PrimitiveKey::Analytic { shape });
        } else if let Some((id, m)) = mesh.next_if(|(_, m)| m.shape == shape) {
            out.extend(
                mesh_triangles(m).map(|(face, _, _)| PrimitiveKey::Triangle {
                    mesh: id as u32,
                    face,
                }),
            );
        }
    }
    out
}

/// The primitive `key` (one of [`scene_primitive_keys`]) names.
fn primitive(key: PrimitiveKey, meshes: &[Mesh], analytic: &[(u32, Primitive)]) -> Primitive {
    match key {
        PrimitiveKey::Triangle { mesh, face } => {
            let m = &meshes[mesh as usize];
            let t = m.triangles[face as usize];
            Primitive::Triangle {
                p: t.map(|i| m.positions[i as usize]),
                mesh,
                face,
            }
        }
        PrimitiveKey::Analytic { shape } => analytic[analytic.partition_point(|a| a.0 < shape)].1,
    }
}

/// The primitives a cache lists, in its (BVH) order; None where one names
/// a mesh face or analytic shape the scene does not have, or appears twice.
fn cached_primitives(
    keys: &[PrimitiveKey],
    meshes: &[Mesh],
    analytic: &[(u32, Primitive)],
) -> Option<Vec<Primitive>> {
    let mut seen: Vec<Vec<bool>> = meshes
        .iter()
        .map(|m| vec![false; m.triangles.len()])
        .collect();
    let mut seen_analytic = vec![false; analytic.len()];
    let mut of_shape: HashMap<u32, usize> = HashMap::with_capacity(analytic.len());
    for (k, s) in analytic.iter().enumerate() {
        of_shape.insert(s.0, k);
    }
    keys.iter()
        .map(|k| match *k {
            PrimitiveKey::Triangle { mesh, face } => {
                let m = meshes.get(mesh as usize)?;
                let t = m.triangles.get(face as usize)?;
                let s = &mut seen[mesh as usize][face as usize];
                if std::mem::replace(s, true) {
                    return None;
                }
                let p = t.map(|i| m.positions[i as usize]);
                Some(Primitive::Triangle { p, mesh, face })
            }
            PrimitiveKey::Analytic { shape } => {
                let k = *of_shape.get(&shape)?;
                if std::mem::replace(&mut seen_analytic[k], true) {
                    return None;
                }
                Some(analytic[k].1)
            }
        })
        .collect()
}

/// Every shape's geometry in scene coordinates, each mesh's triangles
/// counted against the memory budget before it is subdivided.
fn world_geometries(desc: &SceneDescription) -> Result<Vec<WorldGeometry>> {
    let mut room = crate::scene::limits::max_triangles(desc.render.allow_huge);
    let mut geometries = Vec::with_capacity(desc.shapes.len());
    for sd in &desc.shapes {
        let g = shape_geometry(sd, room).map_err(|mut e| {
            e.place.file.get_or_insert_with(|| desc.file.clone());
            e
        })?;
        if let WorldGeometry::Mesh(md) = &g {
            room = room.saturating_sub(md.triangles.len() as u64);
        }
        geometries.push(g);
    }
    for (sd, g) in desc.shapes.iter().zip(&geometries) {
        if let WorldGeometry::Mesh(md) = g {
            if let Some(p) = md.positions.iter().find(|p| !p.is_finite()) {
                return Err(Error::input(format!(
                    "shape '{}': the transform takes a vertex out of the range of numbers ({p})",
                    sd.name
                ))
                .in_file(&desc.file)
                .at_key(format!("{}.transform", sd.name)));
            }
        }
    }
    Ok(geometries)
}

/// Light tracing for `scene` (`light::LightTracer`), where it asks for
/// it: the path integrator, `render.light_paths` > 0, `max_depth` −1 or
/// ≥ 3; aimed at the bounding spheres of its delta shapes (spheres as
/// they are, meshes from their triangles' bounds).
fn light_tracer(scene: &Scene) -> Option<LightTracer> {
    let s = &scene.settings;
    if s.integrator != IntegratorKind::Path
        || !(s.light_paths > 0.0)
        || (s.max_depth >= 0 && s.max_depth < 3)
    {
        return None;
    }
    let mut boxes: Vec<Option<(DVec3, DVec3)>> = vec![None; scene.shapes.len()];
    let mut targets = Vec::new();
    for prim in &scene.bvh.primitives {
        let shape = match *prim {
            Primitive::Triangle { mesh, .. } => scene.meshes[mesh as usize].shape,
            Primitive::Sphere { shape, .. } | Primitive::Disk { shape, .. } => shape,
        };
        if !scene.materials[scene.shapes[shape as usize].material as usize].is_delta() {
            continue;
        }
        match prim {
            Primitive::Sphere { sphere, .. } => targets.push(Target {
                center: sphere.center_f64(),
                radius: sphere.radius_f64(),
            }),
            Primitive::Triangle { .. } | Primitive::Disk { .. } => {
                let (lo, hi) = prim.bounds();
                let (lo, hi) = (lo.as_dvec3(), hi.as_dvec3());
                let b = &mut boxes[shape as usize];
                *b = Some(match *b {
                    Some((l, h)) => (l.min(lo), h.max(hi)),
                    None => (lo, hi),
                });
            }
        }
    }
    targets.extend(boxes.into_iter().flatten().map(|(lo, hi)| Target {
        center: 0.5 * (lo + hi),
        radius: 0.5 * (hi - lo).length(),
    }));
    LightTracer::new(
        &scene.lights,
        targets,
        (s.width, s.height),
        Filter::from(s.filter),
        s.light_paths,
        (s.max_depth, s.rr_depth),
    )
}

/// The film steps of the offset rays along x and y, in pixels: the sides
/// of the cells a pixel is cut into for its samples' footprints, 2^m of
/// them for the largest 2^m ≤ spp (squares for even m, twice as wide as
/// tall for odd m). The first 2^m Sobol' points of a pixel (Owen-scrambled,
/// their order shuffled within aligned blocks) lie one in each such cell,
/// so each sample's footprint is its own cell (`Camera::cell_centre`), and
/// a filtered render tends to the unfiltered pixel integral as spp grows.
/// It follows `render.spp` (or `render.footprint_spp`), not the piece
/// rendered, so pieces of one render agree; the scene hash includes it
/// where textures are filtered.
pub fn differential_step(spp: u32) -> Vec2 {
    let m = 31 - spp.max(1).leading_zeros();
    let (a, b) = (m.div_ceil(2), m / 2);
    Vec2::new(0.5f32.powi(a as i32), 0.5f32.powi(b as i32))
}

/// The environment map `e` describes, in the render frame (whose uniform
/// scale leaves directions alone); None where it emits nothing.
fn environment_map(e: &EnvironmentMapDesc, max_texels: u64) -> Result<Option<EnvironmentMap>> {
    let img = crate::io::image::load_image_texture_within(&e.file, &e.place, max_texels)?;
    let texels = img.texels.iter().map(|t| t.max(Vec3::ZERO)).collect();
    let to_world = e.to_world.as_mat3();
    Ok(EnvironmentMap::new(
        img.width as usize,
        img.height as usize,
        texels,
        e.scale as f32,
        to_world,
    ))
}

fn texture(
    t: &TextureDesc,
    images: &mut Vec<ImageTexture>,
    index: &mut HashMap<(PathBuf, bool, WrapMode), u32>,
    max_texels: u64,
) -> Result<Texture> {
    Ok(match t {
        TextureDesc::Constant(c) => Texture::Constant(c.as_vec3()),
        TextureDesc::Checkerboard {
            color0,
            color1,
            scale,
            offset,
        } => Texture::Checkerboard {
            color0: color0.as_vec3(),
            color1: color1.as_vec3(),
            scale: scale.as_vec2(),
            offset: offset.as_vec2(),
        },
        TextureDesc::Image {
            file,
            place,
            scale,
            offset,
            wrap,
            raw,
        } => {
            // One image per file and way of reading it.
            let key = (file.clone(), *raw, *wrap);
            let image = match index.get(&key) {
                Some(&i) => i,
                None => {
                    let mut img =
                        crate::io::image::load_image_texture_as(file, place, max_texels, *raw)?;
                    img.wrap = *wrap;
                    images.push(img);
                    let i = images.len() as u32 - 1;
                    index.insert(key, i);
                    i
                }
            };
            Texture::Image {
                image,
                scale: scale.as_vec2(),
                offset: offset.as_vec2(),
            }
        }
    })
}

/// The render frame: the scale that makes the geometry's bounds unit size,
/// and as origin the point of those bounds nearest the camera (the camera
/// itself when it is inside them). f32 keeps the same relative precision
/// anywhere, but absolute precision near the frame's origin: with the
/// origin at the camera end of the bounds, what the camera sees close by is
/// resolved finely even when one object is huge (unit spheres on a ground
/// sphere of radius 1e6 would otherwise sit 1e6 from the origin, where f32
/// steps are 0.06 units), while a scene far from the camera (a telephoto
/// view) is still resolved relative to its own size.
fn render_frame(geometries: &[WorldGeometry], eye: DVec3) -> (RenderFrame, (DVec3, DVec3)) {
    let (lo, hi) = union(geometries.iter().map(shape_bounds));
    if !(lo.x <= hi.x) {
        return (
            RenderFrame {
                center: DVec3::ZERO,
                scale: 1.0,
            },
            (DVec3::ZERO, DVec3::ZERO),
        );
    }
    let extent = (hi - lo).max_element();
    let scale = if extent > 0.0 && extent.is_finite() {
        1.0 / extent
    } else {
        1.0
    };
    let center = if eye.is_finite() {
        eye.clamp(lo, hi)
    } else {
        0.5 * (lo + hi)
    };
    (RenderFrame { center, scale }, (lo, hi))
}

/// A shape's bounds in scene coordinates (empty for a mesh without
/// positions: lo above hi).
fn shape_bounds(g: &WorldGeometry) -> (DVec3, DVec3) {
    match g {
        WorldGeometry::Sphere { center, radius } => (*center - *radius, *center + *radius),
        WorldGeometry::Disk { center, u, v, .. } => {
            let e = (*u * *u + *v * *v).powf(0.5);
            (*center - e, *center + e)
        }
        WorldGeometry::Mesh(md) => union(md.positions.iter().map(|&p| (p, p))),
    }
}

fn union(boxes: impl Iterator<Item = (DVec3, DVec3)>) -> (DVec3, DVec3) {
    let empty = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    boxes.fold(empty, |(lo, hi), (a, b)| (lo.min(a), hi.max(b)))
}

/// How many times larger than the rest of the scene one shape may be: the
/// render frame scales the whole scene to unit size, and beyond this the
/// rest shrinks towards f32's smallest numbers (beside a unit scene, a
/// sphere of radius 3e38 changes the image, and one of 1e45 blacks it out).
pub const MAX_SHAPE_RATIO: f64 = 1e12;

/// Refuse a scene whose largest shape dwarfs the rest beyond
/// [`MAX_SHAPE_RATIO`], naming its radius (or its transform).
fn check_shape_sizes(desc: &SceneDescription, geometries: &[WorldGeometry]) -> Result<()> {
    let bounds: Vec<(DVec3, DVec3)> = geometries.iter().map(shape_bounds).collect();
    let extent = |b: &(DVec3, DVec3)| (b.1 - b.0).max_element();
    let Some(big) =
        (0..bounds.len()).max_by(|&a, &b| extent(&bounds[a]).total_cmp(&extent(&bounds[b])))
    else {
        return Ok(());
    };
    let rest = union(
        bounds
            .iter()
            .enumerate()
            .filter(|&(i, _)| i != big)
            .map(|(_, b)| *b),
    );
    let ratio = extent(&bounds[big]) / extent(&rest);
    if !(extent(&rest) > 0.0) || ratio <= MAX_SHAPE_RATIO {
        return Ok(());
    }
    let sd = &desc.shapes[big];
    let key = match sd.geometry {
        GeometryDesc::Sphere { .. } => format!("{}.radius", sd.name),
        _ => format!("{}.transform", sd.name),
    };
    Err(Error::input(format!(
        "the shape is {ratio:.3e} times the size of the rest of the scene; the render frame \
         holds shapes at most {MAX_SHAPE_RATIO:e} times the rest's size"
    ))
    .in_file(&desc.file)
    .at_key(key))
}

/// How far (in scene sizes) the eye may be from the scene: camera rays are
/// made in f64 and start near the scene, so f64's 1e-16 then leaves them
/// within 1e-4 of the scene's size.
pub const MAX_CAMERA_DISTANCE: f64 = 1e12;

/// What the render frame cannot hold: an eye too far from the scene, point
/// lights whose position or intensity leave f32's range once the scene is
/// scaled to unit size.
fn check_frame(desc: &SceneDescription, frame: &RenderFrame) -> Result<()> {
    let eye = frame.to_render(desc.camera.eye);
    if !(eye.length() <= MAX_CAMERA_DISTANCE) {
        return Err(Error::input(format!(
            "the eye is {:.3e} times the scene's size away from its geometry; limn renders \
             views from at most {MAX_CAMERA_DISTANCE:e} times the scene's size",
            eye.length()
        ))
        .in_file(&desc.file)
        .at_key("camera.eye"));
    }
    let s2 = frame.scale * frame.scale;
    for (i, l) in desc.point_lights.iter().enumerate() {
        let p = frame.to_render(l.position);
        if !(p.length() <= MAX_CAMERA_DISTANCE) {
            return Err(Error::input(format!(
                "the light is {:.3e} times the scene's size away from its geometry; limn \
                 renders point lights at most {MAX_CAMERA_DISTANCE:e} times the scene's size away",
                p.length()
            ))
            .in_file(&desc.file)
            .at_key(format!("lights[{i}].position")));
        }
        // Intensity scales with the square of the frame's scale; the light
        // reaching the scene must stay within f32.
        if !((l.intensity * s2).max_element() <= f32::MAX as f64 * 1e-8) {
            return Err(Error::input(format!(
                "intensity {} is too large for a scene of this size (it exceeds single \
                 precision once lengths are scaled to the scene)",
                l.intensity.max_element()
            ))
            .in_file(&desc.file)
            .at_key(format!("lights[{i}].intensity")));
        }
    }
    Ok(())
}

/// `md` in the render frame: its positions and normals converted, its
/// index lists moved (not copied: for a mesh of 1.5 M triangles they are
/// 66 MB of fresh pages).
fn render_mesh(
    md: MeshData,
    frame: &RenderFrame,
    shape: u32,
    partials: bool,
    tangents: bool,
) -> Mesh {
    Mesh {
        shape,
        partials,
        tangents,
        positions: md
            .positions
            .iter()
            .map(|p| frame.to_render(*p).as_vec3())
            .collect(),
        triangles: md.triangles,
        uvs: md.uvs.iter().map(|uv| uv.as_vec2()).collect(),
        uv_triangles: md.uv_triangles,
        // A uniform scale and a translation leave directions alone.
        normals: md
            .normals
            .iter()
            .map(|n| n.normalize_or_zero().as_vec3())
            .collect(),
        normal_triangles: md.normal_triangles,
    }
}

fn microfacet_kind(d: Distribution) -> MicrofacetKind {
    match d {
        Distribution::Ggx => MicrofacetKind::Ggx,
        Distribution::Beckmann => MicrofacetKind::Beckmann,
    }
}

/// The mean of a texture's channels over its whole domain (for plastic's
/// lobe choice, which only its noise depends on).
fn texture_mean(t: &Texture, images: &[ImageTexture]) -> f32 {
    let c = match t {
        Texture::Constant(c) => *c,
        Texture::Checkerboard { color0, color1, .. } => 0.5 * (*color0 + *color1),
        Texture::Image { image, .. } => {
            let img = &images[*image as usize];
            img.texels.iter().copied().sum::<Vec3>() / img.texels.len().max(1) as f32
        }
    };
    (c.x + c.y + c.z) / 3.0
}
