//! The validated scene description: what the TOML file means, in f64, with
//! every default filled in and every name resolved. Parsing and validation
//! (`scene::parse`) produce it; scene building (`build`) consumes it.

use crate::error::Place;
use glam::{DMat3, DMat4, DVec2, DVec3};
use std::path::PathBuf;

pub use crate::settings::{
    BetaRule, Crease, Distribution, FilterKind, FovAxis, IntegratorKind, LightSelection,
    SamplerKind, SphereSampling, SubdivisionDesc, TextureFilter, WrapMode, DEFAULT_LIGHT_PATHS,
    DEFAULT_TEXTURE_FILTER, MAX_LIGHT_PATHS,
};

/// Linear RGB.
pub type Rgb = DVec3;

#[derive(Clone, Debug, PartialEq)]
pub struct SceneDescription {
    /// The scene file, for messages; paths below are already resolved
    /// against its folder.
    pub file: PathBuf,
    pub render: RenderSettings,
    pub camera: CameraDesc,
    /// Indexed by `ShapeDesc::material`.
    pub materials: Vec<MaterialDesc>,
    pub shapes: Vec<ShapeDesc>,
    pub point_lights: Vec<PointLightDesc>,
    /// Constant environment radiance, if the scene has `[environment]`
    /// with `radiance`.
    pub environment: Option<Rgb>,
    /// The environment read from an image, if `[environment]` has `file`
    /// (limn extension; never together with `environment`).
    pub environment_map: Option<EnvironmentMapDesc>,
}

/// Whether `m` is a rotation: orthonormal columns (to the precision of a
/// matrix written with six decimals) and no mirroring.
pub fn is_rotation(m: &DMat3) -> bool {
    let e = m.transpose() * *m - DMat3::IDENTITY;
    e.to_cols_array().iter().all(|x| x.abs() < 1e-4) && m.determinant() > 0.0
}

/// A latitude-longitude environment image (Mitsuba 3's `envmap`).
#[derive(Clone, Debug, PartialEq)]
pub struct EnvironmentMapDesc {
    /// Resolved path; `place` points at the `file` key for load errors.
    pub file: PathBuf,
    pub place: Place,
    pub scale: f64,
    /// The map's own frame (+y up) to the world: a rotation.
    pub to_world: DMat3,
}

impl SceneDescription {
    /// The spp texture footprints are sized for, where the render filters
    /// textures over a footprint (`render.footprint_spp`, else `spp`);
    /// None where it does not, so that spp changes no pixel's filtering.
    pub fn footprint_spp(&self) -> Option<u32> {
        let textured = self.materials.iter().any(|m| {
            m.texture()
                .is_some_and(|t| !matches!(t, TextureDesc::Constant(_)))
        });
        let r = &self.render;
        let used = (textured && r.texture_filter.uses_footprint())
            || r.integrator == IntegratorKind::Footprint;
        used.then(|| r.footprint_spp.unwrap_or(r.spp))
    }

    /// The mesh and image files the scene names: textures, the environment
    /// map, then meshes, each in the order of the file.
    pub fn input_files(&self) -> Vec<PathBuf> {
        let textures = self.materials.iter().filter_map(|m| match m.texture() {
            Some(TextureDesc::Image { file, .. }) => Some(file.clone()),
            _ => None,
        });
        let meshes = self.shapes.iter().filter_map(|s| match &s.geometry {
            GeometryDesc::Mesh {
                source: MeshSource::File { path, .. },
                ..
            } => Some(path.clone()),
            _ => None,
        });
        let environment = self.environment_map.iter().map(|e| e.file.clone());
        textures.chain(environment).chain(meshes).collect()
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct RenderSettings {
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    /// -1 = unbounded, else >= 1.
    pub max_depth: i32,
    pub rr_depth: u32,
    pub seed: u64,
    pub filter: FilterKind,
    pub integrator: IntegratorKind,
    pub sphere_sampling: SphereSampling,
    pub light_selection: LightSelection,
    /// limn extension `render.texture_filter`.
    pub texture_filter: TextureFilter,
    /// limn extension `render.sampler`.
    pub sampler: SamplerKind,
    /// limn extension `render.light_paths`: light paths traced per camera
    /// sample for the light a camera ray's first surface receives through
    /// mirrors and glass (`integrator::light_tracing`); 0 leaves it to the
    /// path tracer.
    pub light_paths: f64,
    /// limn extension `render.footprint_spp`: the spp a texture footprint
    /// is sized for (None: `spp`). A render resumed to more samples, or a
    /// piece rendered with another `--spp`, keeps the footprint of the
    /// render it continues by giving that render's spp here.
    pub footprint_spp: Option<u32>,
    /// limn extension `render.hide_emitters` (Mitsuba's path integrator's
    /// `hide_emitters`): camera rays pass through emitting shapes, and a
    /// camera ray that meets nothing else adds nothing (the environment
    /// is not seen directly). Emitters still light the scene and are seen
    /// in reflections.
    pub hide_emitters: bool,
    /// Not a scene key: `--allow-huge`, which lifts the memory limits of
    /// `scene::limits` (the film, the geometry, textures).
    pub allow_huge: bool,
}

/// The `[render]` defaults of docs/scene-format.md (and limn's extensions).
impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            width: 512,
            height: 512,
            spp: 64,
            max_depth: 8,
            rr_depth: 5,
            seed: 0,
            filter: FilterKind::Box,
            integrator: IntegratorKind::Path,
            sphere_sampling: SphereSampling::SolidAngle,
            light_selection: LightSelection::Spatial,
            texture_filter: DEFAULT_TEXTURE_FILTER,
            sampler: SamplerKind::Sobol,
            light_paths: DEFAULT_LIGHT_PATHS,
            footprint_spp: None,
            hide_emitters: false,
            allow_huge: false,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct CameraDesc {
    pub eye: DVec3,
    pub look_at: DVec3,
    pub up: DVec3,
    /// Degrees, in (0, 180).
    pub fov: f64,
    pub fov_axis: FovAxis,
    /// Clipping planes (limn extension `camera.near_clip`, `camera.far_clip`;
    /// Mitsuba's meaning): nothing nearer than `near` or farther than `far`,
    /// measured along the view direction, is seen. None: no clipping.
    pub clip: Option<(f64, f64)>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum TextureDesc {
    Constant(Rgb),
    /// The texture is read at uv·scale + offset (`offset` and a negative
    /// scale, a mirrored texture, are limn extensions).
    Checkerboard {
        color0: Rgb,
        color1: Rgb,
        scale: DVec2,
        offset: DVec2,
    },
    Image {
        /// Resolved path; `place` points at the `file` key for load errors.
        file: PathBuf,
        place: Place,
        scale: DVec2,
        offset: DVec2,
        /// limn extension: how texels outside the image are read.
        wrap: WrapMode,
        /// limn extension: an 8- or 16-bit image's values as they are,
        /// without sRGB decoding (Mitsuba's `raw`).
        raw: bool,
    },
}

#[derive(Clone, Debug, PartialEq)]
pub enum MaterialDesc {
    Diffuse {
        reflectance: TextureDesc,
        /// Black from behind, as Mitsuba's BSDFs are unless wrapped in
        /// `twosided` (limn extension `two_sided = false`).
        one_sided: bool,
    },
    Conductor {
        eta: Rgb,
        k: Rgb,
        /// The microfacets' alpha along the shading frame's s axis (∂p/∂u)
        /// and along t (limn extension `alpha_u`, `alpha_v`, Mitsuba's;
        /// `roughness` sets both): both 0 is a perfect mirror, else both
        /// are > 0.
        alpha_u: f64,
        alpha_v: f64,
        /// limn extension `distribution` (GGX unless set).
        distribution: Distribution,
        /// limn extension `specular_reflectance` (Mitsuba's): multiplies
        /// the Fresnel reflectance; 1 unless set.
        specular_reflectance: Rgb,
        /// As for `Diffuse`.
        one_sided: bool,
    },
    Dielectric {
        ior: f64,
        ext_ior: f64,
    },
    /// limn extension `type = "plastic"`: a diffuse base under a
    /// dielectric coating, Mitsuba's `plastic` (roughness 0) and
    /// `roughplastic`.
    Plastic {
        /// The base's albedo (Mitsuba's `diffuse_reflectance`).
        reflectance: TextureDesc,
        ior: f64,
        ext_ior: f64,
        /// The coating's microfacet alpha; 0 is smooth.
        roughness: f64,
        distribution: Distribution,
        /// Multiplies the coating's reflection.
        specular_reflectance: Rgb,
        nonlinear: bool,
        one_sided: bool,
    },
}

impl MaterialDesc {
    /// The texture the material reads its colour from, if it has one.
    pub fn texture(&self) -> Option<&TextureDesc> {
        match self {
            MaterialDesc::Diffuse { reflectance, .. }
            | MaterialDesc::Plastic { reflectance, .. } => Some(reflectance),
            _ => None,
        }
    }

    pub fn texture_mut(&mut self) -> Option<&mut TextureDesc> {
        match self {
            MaterialDesc::Diffuse { reflectance, .. }
            | MaterialDesc::Plastic { reflectance, .. } => Some(reflectance),
            _ => None,
        }
    }

    /// A rough conductor with α_u ≠ α_v, whose shading frame follows
    /// the surface's ∂p/∂u.
    pub fn is_anisotropic(&self) -> bool {
        matches!(self, MaterialDesc::Conductor { alpha_u, alpha_v, .. } if alpha_u != alpha_v)
    }

    /// Black from behind (`two_sided = false`).
    pub fn one_sided(&self) -> bool {
        match self {
            MaterialDesc::Diffuse { one_sided, .. }
            | MaterialDesc::Conductor { one_sided, .. }
            | MaterialDesc::Plastic { one_sided, .. } => *one_sided,
            MaterialDesc::Dielectric { .. } => false,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct ShapeDesc {
    /// The shape's `name`, else `shapes[i]`.
    pub name: String,
    /// Index into `SceneDescription::materials`.
    pub material: usize,
    pub emission: Option<Rgb>,
    pub geometry: GeometryDesc,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NormalsMode {
    Auto,
    Flat,
    Smooth,
    /// The file's vertex normals where it has any, else normals computed
    /// per vertex weighted by the corners' angles (what Mitsuba 3 does
    /// for a mesh without `face_normals`; limn extension
    /// `normals = "file-or-angle-weighted"`).
    FileElseAngleWeighted,
}

#[derive(Clone, Debug, PartialEq)]
pub enum MeshSource {
    /// Resolved path; `place` points at the `file` key for load errors.
    File {
        path: PathBuf,
        place: Place,
    },
    Inline(crate::geometry::mesh::MeshData),
}

#[derive(Clone, Debug, PartialEq)]
pub enum GeometryDesc {
    Sphere {
        center: DVec3,
        radius: f64,
    },
    /// Local square [-1,1]^2 at z = 0, normal +z, placed by `transform`.
    Rectangle {
        transform: DMat4,
    },
    /// Local unit disk x² + y² ≤ 1 at z = 0, normal +z, placed by
    /// `transform`.
    Disk {
        transform: DMat4,
    },
    Mesh {
        source: MeshSource,
        transform: DMat4,
        normals: NormalsMode,
        subdivision: Option<SubdivisionDesc>,
    },
}

#[derive(Clone, Debug, PartialEq)]
pub struct PointLightDesc {
    pub position: DVec3,
    /// Radiant intensity, W/sr.
    pub intensity: Rgb,
}
