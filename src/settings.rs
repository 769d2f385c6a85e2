//! The settings a scene chooses among: the kinds of filter, integrator,
//! sampler, texture filter and light sampling, the camera's fov axis, the
//! microfacet distribution and the subdivision rule. Plain data at the
//! bottom of the pipeline, read by every layer above; `scene::description`
//! holds them in a scene, `scene::parse` reads them from a file.

use crate::error::Place;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FilterKind {
    Box,
    Gaussian,
    /// Mitsuba's `tent` (limn extension `filter = "tent"`).
    Tent,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum IntegratorKind {
    Path,
    Normals,
    Albedo,
    Depth,
    Uv,
    /// log₂ of the texel footprint at the first hit (limn extension).
    Footprint,
}

/// How textures are filtered over a sample's footprint (extension
/// `render.texture_filter`). docs/textures.md defines each.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TextureFilter {
    /// The nearest texel; checkerboards point-sampled.
    None,
    /// Bilinear between the four nearest texels of the full-resolution
    /// image (limn's lookup before filtering existed); checkerboards
    /// point-sampled. No ray differentials.
    Bilinear,
    /// Bilinear in the two mip-map levels bracketing the footprint's
    /// width, blended; checkerboards box-filtered analytically.
    Trilinear,
    /// An elliptical Gaussian over the footprint's ellipse at the level of
    /// its minor axis; checkerboards box-filtered analytically.
    Ewa,
    /// The average over the sample's film cell (its exact projective map
    /// at a camera ray's first hit): images by a grid of bilinear lookups
    /// over it, checkerboards in closed form over its pieces.
    Box,
}

/// The filter a scene gets when it names none (docs/textures.md has the
/// measurements that chose it: on grazing planes it is below `none`,
/// `bilinear` and `ewa` at every spp).
pub const DEFAULT_TEXTURE_FILTER: TextureFilter = TextureFilter::Box;

impl TextureFilter {
    /// Whether the filter reads a footprint, so rays carry differentials.
    pub fn uses_footprint(self) -> bool {
        matches!(
            self,
            TextureFilter::Trilinear | TextureFilter::Ewa | TextureFilter::Box
        )
    }
}

/// How a sphere area light is sampled (extension `render.sphere_sampling`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SphereSampling {
    /// Uniform over the sphere's area.
    Area,
    /// Uniform over the cone of directions the sphere subtends.
    SolidAngle,
}

/// How emitter sampling picks a light (extension `render.light_selection`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LightSelection {
    /// In proportion to emitted power (an environment, when there are
    /// finite lights too, gets a fixed half).
    Power,
    /// Every light equally often, as Mitsuba 3's path tracer does.
    Uniform,
    /// At each shading point, in proportion to an estimate of the
    /// irradiance each light gives it (`light::importance`); by power
    /// beyond `light::MAX_SPATIAL_LIGHTS` lights.
    Spatial,
}

/// How a pixel's samples are placed (extension `render.sampler`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SamplerKind {
    /// Every number an independent hash: white noise, error ∝ 1/spp.
    Independent,
    /// Owen-scrambled Sobol' points, padded: each 1D or 2D draw of a path
    /// is its own randomly scrambled (0,2)-sequence over the pixel's
    /// samples, in its own randomly shuffled order.
    Sobol,
    /// Correlated multi-jittered points (Mitsuba's `multijitter`): each 2D
    /// draw one sample in each cell of a near-square grid of the pixel's
    /// spp and in each of its fine rows and columns, padded.
    Multijitter,
}

/// `render.light_paths` unless a scene says otherwise (docs/scene-format.md
/// gives the measurements behind it).
pub const DEFAULT_LIGHT_PATHS: f64 = 0.0625;

/// The largest `render.light_paths` a scene may ask for.
pub const MAX_LIGHT_PATHS: f64 = 64.0;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FovAxis {
    X,
    Y,
    Diagonal,
    Smaller,
    Larger,
}

/// How an image texture reads texels beyond its edges (Mitsuba's
/// `wrap_mode`): texel i of an n-wide image, for any integer i.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum WrapMode {
    /// i mod n: the image tiles the plane.
    #[default]
    Repeat,
    /// Every other tile reflected: … 1, 0 | 0, 1, …, n − 1 | n − 1, ….
    Mirror,
    /// The edge texel: i clamped to [0, n − 1].
    Clamp,
}

impl WrapMode {
    /// The texel index within [0, n) that index `i` reads (n ≥ 1).
    #[inline]
    pub fn index(self, i: i64, n: u32) -> usize {
        let n = n as i64;
        (match self {
            WrapMode::Repeat => i.rem_euclid(n),
            WrapMode::Mirror => {
                let m = i.rem_euclid(2 * n);
                if m < n {
                    m
                } else {
                    2 * n - 1 - m
                }
            }
            WrapMode::Clamp => i.clamp(0, n - 1),
        }) as usize
    }
}

/// A rough surface's microfacet distribution.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Distribution {
    Ggx,
    Beckmann,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BetaRule {
    Loop,
    Warren,
}

#[derive(Clone, Debug, PartialEq)]
pub struct SubdivisionDesc {
    pub levels: u32,
    pub beta: BetaRule,
    pub limit: bool,
    /// limn extension: edges tagged sharp.
    pub creases: Vec<Crease>,
}

/// A crease edge (limn extension `subdivision.creases`).
#[derive(Clone, Debug, PartialEq)]
pub struct Crease {
    /// Position indices of the mesh as loaded (welded, unused dropped).
    pub edge: [u32; 2],
    /// Where the pair is in the scene file, for errors found on loading.
    pub place: Place,
}

/// The names a scene file (and the command line) gives each kind, in the
/// order messages list them.
pub trait Named: Copy + 'static {
    const NAMES: &'static [(&'static str, Self)];

    /// The name of this kind.
    fn name(self) -> &'static str
    where
        Self: PartialEq,
    {
        Self::NAMES
            .iter()
            .find(|(_, k)| *k == self)
            .map_or("", |(n, _)| n)
    }
}

impl Named for FilterKind {
    const NAMES: &'static [(&'static str, Self)] = &[
        ("box", FilterKind::Box),
        ("gaussian", FilterKind::Gaussian),
        ("tent", FilterKind::Tent),
    ];
}

impl Named for IntegratorKind {
    const NAMES: &'static [(&'static str, Self)] = &[
        ("path", IntegratorKind::Path),
        ("normals", IntegratorKind::Normals),
        ("albedo", IntegratorKind::Albedo),
        ("depth", IntegratorKind::Depth),
        ("uv", IntegratorKind::Uv),
        ("footprint", IntegratorKind::Footprint),
    ];
}

impl Named for SphereSampling {
    const NAMES: &'static [(&'static str, Self)] = &[
        ("solid_angle", SphereSampling::SolidAngle),
        ("area", SphereSampling::Area),
    ];
}

impl Named for LightSelection {
    const NAMES: &'static [(&'static str, Self)] = &[
        ("spatial", LightSelection::Spatial),
        ("power", LightSelection::Power),
        ("uniform", LightSelection::Uniform),
    ];
}

impl Named for TextureFilter {
    const NAMES: &'static [(&'static str, Self)] = &[
        ("none", TextureFilter::None),
        ("bilinear", TextureFilter::Bilinear),
        ("trilinear", TextureFilter::Trilinear),
        ("ewa", TextureFilter::Ewa),
        ("box", TextureFilter::Box),
    ];
}

impl Named for SamplerKind {
    const NAMES: &'static [(&'static str, Self)] = &[
        ("sobol", SamplerKind::Sobol),
        ("independent", SamplerKind::Independent),
        ("multijitter", SamplerKind::Multijitter),
    ];
}

impl Named for FovAxis {
    const NAMES: &'static [(&'static str, Self)] = &[
        ("x", FovAxis::X),
        ("y", FovAxis::Y),
        ("diagonal", FovAxis::Diagonal),
        ("smaller", FovAxis::Smaller),
        ("larger", FovAxis::Larger),
    ];
}

/// The same names as Mitsuba's `wrap_mode`.
impl Named for WrapMode {
    const NAMES: &'static [(&'static str, Self)] = &[
        ("repeat", WrapMode::Repeat),
        ("mirror", WrapMode::Mirror),
        ("clamp", WrapMode::Clamp),
    ];
}

impl Named for Distribution {
    const NAMES: &'static [(&'static str, Self)] = &[
        ("ggx", Distribution::Ggx),
        ("beckmann", Distribution::Beckmann),
    ];
}

impl Named for BetaRule {
    const NAMES: &'static [(&'static str, Self)] =
        &[("loop", BetaRule::Loop), ("warren", BetaRule::Warren)];
}

/// The deepest `subdivision.levels` a scene (or `--subdiv-levels`) may ask
/// for.
pub const MAX_SUBDIVISION_LEVELS: u32 = 8;

/// The ranges of the numeric settings that both the scene file and the
/// command line's typed flags set, one rule each so that both say the
/// same. Each gives the value or what is wrong with it, to be followed by
/// ", got VALUE" (the value as the user wrote it).
pub mod ranges {
    use super::MAX_SUBDIVISION_LEVELS;

    /// A count of at least `min` (`render.spp`, `render.width`, ...).
    pub fn count(v: i64, min: i64) -> Result<u32, String> {
        if v < min {
            return Err(format!("must be >= {min}"));
        }
        u32::try_from(v).map_err(|_| format!("must be at most {}", u32::MAX))
    }

    /// `render.max_depth`: −1 for unbounded, or a length of one or more.
    pub fn max_depth(v: i64) -> Result<i32, String> {
        match i32::try_from(v) {
            Ok(d) if d == -1 || d >= 1 => Ok(d),
            _ => Err(format!(
                "must be -1 (unbounded) or an integer from 1 to {}",
                i32::MAX
            )),
        }
    }

    /// `subdivision.levels`.
    pub fn subdivision_levels(v: i64) -> Result<u32, String> {
        match u32::try_from(v) {
            Ok(l) if l <= MAX_SUBDIVISION_LEVELS => Ok(l),
            _ => Err(format!(
                "must be an integer from 0 to {MAX_SUBDIVISION_LEVELS}"
            )),
        }
    }
}
