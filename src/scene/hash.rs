//! A hash of what a scene renders, so that pieces rendered apart (sample
//! ranges, crops, resumed renders) can be checked to belong together.
//! It ignores what may differ between pieces (the spp asked for, where the
//! files lie) and includes what may not (every other setting, the spp a
//! texture footprint is sized for where textures are filtered over one,
//! and the bytes of every mesh and texture file).

use crate::error::{Error, Result};
use crate::scene::description::*;
use std::path::{Path, PathBuf};

fn fnv1a(h: &mut u64, bytes: &[u8]) {
    for b in bytes {
        *h ^= *b as u64;
        *h = h.wrapping_mul(0x100_0000_01b3);
    }
}

pub fn scene_hash(desc: &SceneDescription) -> Result<u64> {
    let mut d = desc.clone();
    d.file = PathBuf::new();
    d.render.spp = 0;
    d.render.footprint_spp = desc.footprint_spp();
    d.render.allow_huge = false;
    let files = desc.input_files();
    let strip = |p: &mut PathBuf, place: &mut crate::error::Place| {
        *p = PathBuf::from(p.file_name().unwrap_or_default());
        *place = Default::default();
    };
    for m in &mut d.materials {
        if let Some(TextureDesc::Image { file, place, .. }) = m.texture_mut() {
            strip(file, place);
        }
    }
    if let Some(e) = &mut d.environment_map {
        strip(&mut e.file, &mut e.place);
    }
    for s in &mut d.shapes {
        if let GeometryDesc::Mesh {
            source,
            subdivision,
            ..
        } = &mut s.geometry
        {
            if let MeshSource::File { path, place } = source {
                strip(path, place);
            }
            // Where a crease is written in the file (which `--set`
            // rewrites) is not what it means.
            for c in subdivision.iter_mut().flat_map(|s| s.creases.iter_mut()) {
                c.place = Default::default();
            }
        }
    }
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    fnv1a(&mut h, format!("{d:?}").as_bytes());
    for f in &files {
        let bytes = std::fs::read(f)
            .map_err(|e| Error::input(format!("cannot read {}: {e}", f.display())).in_file(f))?;
        fnv1a(&mut h, &bytes);
    }
    Ok(h)
}

/// The hash of a scene file as the CLI sees it (for tests and tools).
pub fn scene_file_hash(path: &Path) -> Result<u64> {
    scene_hash(&crate::scene::load_scene(path)?)
}
