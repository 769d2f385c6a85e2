//! Knobs for measuring limn against itself: which node test, BVH build
//! preset, BSDF lane kernel, path engine and tile size a process uses.
//! None of them changes an image (the preset changes the tree, not what
//! it holds); the defaults are what limn uses. The `render` binary fills
//! them from `LIMN_*` environment variables ([`Tuning::from_env`]), a
//! bench or test may set them with [`set`]; the library reads them through
//! [`get`], never from the environment.

use std::sync::OnceLock;

/// The ray–node test: the best this CPU runs, or the baseline (SSE2) one.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum NodeTestChoice {
    #[default]
    Best,
    Baseline,
}

/// obvhs's build preset for the tree.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BvhPreset {
    VeryFast,
    Fast,
    Medium,
    Slow,
}

impl BvhPreset {
    /// Every preset, cheapest build first; a preset's place here is its
    /// number in a geometry cache file.
    pub const ALL: [BvhPreset; 4] = [
        BvhPreset::VeryFast,
        BvhPreset::Fast,
        BvhPreset::Medium,
        BvhPreset::Slow,
    ];

    /// Its place in [`ALL`](Self::ALL) (the declaration order).
    pub fn code(self) -> u64 {
        self as u64
    }

    /// The preset `LIMN_BVH_BUILD` names `name`.
    pub fn named(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|p| p.name() == name)
    }

    /// Its name as `LIMN_BVH_BUILD` spells it.
    pub fn name(self) -> &'static str {
        match self {
            BvhPreset::VeryFast => "very-fast",
            BvhPreset::Fast => "fast",
            BvhPreset::Medium => "medium",
            BvhPreset::Slow => "slow",
        }
    }
}

/// Which code finishes diffuse and GGX conductor vertices eight at a
/// time: the best this CPU runs, the portable lanes, or none (one vertex
/// at a time).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LaneChoice {
    #[default]
    Best,
    Generic,
    Off,
}

/// How paths are traced: a wavefront of paths at once, or each camera
/// sample's path to its end before the next.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum EngineChoice {
    #[default]
    Wavefront,
    OneAtATime,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Tuning {
    pub node_test: NodeTestChoice,
    /// None: chosen per scene (`accel::bvh::preset_for`).
    pub bvh_preset: Option<BvhPreset>,
    pub lanes: LaneChoice,
    pub engine: EngineChoice,
    /// Image tiles of this many pixels a side (4–256); None: chosen by the
    /// pixel filter.
    pub tile_size: Option<u32>,
}

impl Tuning {
    /// The knobs from the environment: `LIMN_NODE_TEST=baseline`,
    /// `LIMN_BVH_BUILD=very-fast|fast|medium|slow`, `LIMN_LANES=generic|off`,
    /// `LIMN_PATH_ENGINE=one-at-a-time`, `LIMN_TILE_SIZE=N`. Other values
    /// leave the default.
    pub fn from_env() -> Self {
        Self::from_vars(|name| std::env::var(name).ok())
    }

    /// [`from_env`](Self::from_env) with the variables looked up by `var`.
    pub fn from_vars(var: impl Fn(&str) -> Option<String>) -> Self {
        let is = |name: &str, value: &str| var(name).is_some_and(|v| v == value);
        Tuning {
            node_test: if is("LIMN_NODE_TEST", "baseline") {
                NodeTestChoice::Baseline
            } else {
                NodeTestChoice::Best
            },
            bvh_preset: var("LIMN_BVH_BUILD").as_deref().and_then(BvhPreset::named),
            lanes: match var("LIMN_LANES").as_deref() {
                Some("generic") => LaneChoice::Generic,
                Some("off") => LaneChoice::Off,
                _ => LaneChoice::Best,
            },
            engine: if is("LIMN_PATH_ENGINE", "one-at-a-time") {
                EngineChoice::OneAtATime
            } else {
                EngineChoice::Wavefront
            },
            tile_size: var("LIMN_TILE_SIZE")
                .and_then(|v| v.parse::<u32>().ok())
                .filter(|n| (4..=256).contains(n)),
        }
    }
}

static TUNING: OnceLock<Tuning> = OnceLock::new();

/// Use `t` for the rest of the process. Only the first call, made before
/// anything has read the knobs, takes effect: it returns false when they
/// were already fixed (to another value).
pub fn set(t: Tuning) -> bool {
    *TUNING.get_or_init(|| t) == t
}

/// The process's knobs: what [`set`] fixed, else the defaults.
pub fn get() -> Tuning {
    *TUNING.get_or_init(Tuning::default)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn variables_set_the_knobs_and_anything_else_leaves_the_defaults() {
        let vars = |pairs: &'static [(&'static str, &'static str)]| {
            move |name: &str| {
                pairs
                    .iter()
                    .find(|(n, _)| *n == name)
                    .map(|(_, v)| v.to_string())
            }
        };
        assert_eq!(Tuning::from_vars(vars(&[])), Tuning::default());
        let t = Tuning::from_vars(vars(&[
            ("LIMN_NODE_TEST", "baseline"),
            ("LIMN_BVH_BUILD", "slow"),
            ("LIMN_LANES", "off"),
            ("LIMN_PATH_ENGINE", "one-at-a-time"),
            ("LIMN_TILE_SIZE", "64"),
        ]));
        assert_eq!(
            t,
            Tuning {
                node_test: NodeTestChoice::Baseline,
                bvh_preset: Some(BvhPreset::Slow),
                lanes: LaneChoice::Off,
                engine: EngineChoice::OneAtATime,
                tile_size: Some(64),
            }
        );
        let odd = Tuning::from_vars(vars(&[
            ("LIMN_NODE_TEST", "avx9"),
            ("LIMN_BVH_BUILD", "quick"),
            ("LIMN_LANES", "on"),
            ("LIMN_PATH_ENGINE", "wavefront"),
            ("LIMN_TILE_SIZE", "2"),
        ]));
        assert_eq!(odd, Tuning::default());
        for (i, p) in BvhPreset::ALL.into_iter().enumerate() {
            assert_eq!(p.code(), i as u64);
            assert_eq!(BvhPreset::named(p.name()), Some(p));
        }
        assert_eq!(
            Tuning::from_vars(vars(&[
                ("LIMN_LANES", "generic"),
                ("LIMN_BVH_BUILD", "fast")
            ])),
            Tuning {
                lanes: LaneChoice::Generic,
                bvh_preset: Some(BvhPreset::Fast),
                ..Tuning::default()
            }
        );
    }
}
