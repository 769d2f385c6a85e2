//! `[render]`, `[camera]` and `[environment]`.

use super::values::{direction, Bound, COLOUR, VECTOR};
use super::Ctx;
use crate::error::Result;
use crate::scene::description::{
    CameraDesc, EnvironmentMapDesc, FilterKind, FovAxis, IntegratorKind, LightSelection,
    RenderSettings, Rgb, SamplerKind, SphereSampling, TextureFilter, MAX_LIGHT_PATHS,
};
use crate::scene::schema;
use crate::scene::tree::{KeyPath, Node};
use crate::settings::Named;
use glam::DVec3;

impl Ctx<'_> {
    /// `[environment]`: a constant `radiance`, or an image `file` with its
    /// `scale` and a rotation as `transform`.
    pub(super) fn environment(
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
        if !crate::scene::description::is_rotation(&to_world) {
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

    pub(super) fn render(&self, r: Option<&schema::Render>) -> Result<RenderSettings> {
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
            out.max_depth = crate::settings::ranges::max_depth(d)
                .map_err(|m| self.error_at(n, &k, format!("{m}, got {}", self.show(n))))?;
        }
        if let Some(n) = &r.seed {
            let k = p.key("seed");
            let s = self.integer(n, &k)?;
            out.seed = u64::try_from(s)
                .map_err(|_| self.error_at(n, &k, format!("must be >= 0, got {}", self.show(n))))?;
        }
        out.filter =
            self.optional_choice(&r.filter, &p.key("filter"), FilterKind::NAMES, out.filter)?;
        out.integrator = self.optional_choice(
            &r.integrator,
            &p.key("integrator"),
            IntegratorKind::NAMES,
            out.integrator,
        )?;
        out.sphere_sampling = self.optional_choice(
            &r.sphere_sampling,
            &p.key("sphere_sampling"),
            SphereSampling::NAMES,
            out.sphere_sampling,
        )?;
        out.light_selection = self.optional_choice(
            &r.light_selection,
            &p.key("light_selection"),
            LightSelection::NAMES,
            out.light_selection,
        )?;
        out.texture_filter = self.optional_choice(
            &r.texture_filter,
            &p.key("texture_filter"),
            TextureFilter::NAMES,
            out.texture_filter,
        )?;
        out.sampler = self.optional_choice(
            &r.sampler,
            &p.key("sampler"),
            SamplerKind::NAMES,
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

    pub(super) fn camera(&self, c: Option<&schema::Camera>) -> Result<CameraDesc> {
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
        let fov_axis =
            self.optional_choice(&c.fov_axis, &p.key("fov_axis"), FovAxis::NAMES, FovAxis::X)?;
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
}
