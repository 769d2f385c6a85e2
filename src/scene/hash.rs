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
    let d = without_places(desc);
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    fnv1a(&mut h, format!("{d:?}").as_bytes());
    for f in &desc.input_files() {
        fnv1a(&mut h, &read(f)?);
    }
    Ok(h)
}

/// A hash of what the built geometry depends on (`build::geometry_cache`):
/// the shapes, the materials (which decide where hits need partial
/// derivatives), the integrator, the camera's eye (the render frame is
/// centred between it and the shapes), and the bytes of every mesh file;
/// not the spp, the image size or any other setting, so that every render
/// of one scene's geometry shares it.
pub fn geometry_hash(desc: &SceneDescription) -> Result<u64> {
    let d = without_places(desc);
    let mut h = WordHash::default();
    let text = format!(
        "{:?}{:?}{:?}{:?}",
        d.shapes, d.materials, d.render.integrator, d.camera.eye
    );
    h.update(text.as_bytes());
    for s in &desc.shapes {
        if let GeometryDesc::Mesh {
            source: MeshSource::File { path, .. },
            ..
        } = &s.geometry
        {
            h.update(&read(path)?);
        }
    }
    Ok(h.finish())
}

fn read(f: &Path) -> Result<Vec<u8>> {
    std::fs::read(f)
        .map_err(|e| Error::input(format!("cannot read {}: {e}", f.display())).in_file(f))
}

/// `desc` without what may differ between pieces of one render: where its
/// files lie, the spp asked for (except under multijitter, whose grid is
/// laid out for it, so that samples of two spp are two point sets), the
/// size budget.
fn without_places(desc: &SceneDescription) -> SceneDescription {
    let mut d = desc.clone();
    d.file = PathBuf::new();
    if desc.render.sampler != crate::settings::SamplerKind::Multijitter {
        d.render.spp = 0;
    }
    d.render.footprint_spp = desc.footprint_spp();
    d.render.allow_huge = false;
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
    d
}

/// A 64-bit hash over a byte stream, eight bytes at a time (FNV-1a's byte
/// loop takes a tenth of a second over a hundred megabytes). Not
/// cryptographic: it tells files and versions apart and catches damage.
#[derive(Default)]
pub struct WordHash {
    state: u64,
    pending: [u8; 8],
    len: usize,
    total: u64,
}

impl WordHash {
    fn word(&mut self, w: u64) {
        self.state = (self.state ^ w)
            .wrapping_mul(0x9e37_79b9_7f4a_7c15)
            .rotate_left(29);
    }

    pub fn update(&mut self, mut b: &[u8]) {
        self.total += b.len() as u64;
        if self.len > 0 {
            let take = (8 - self.len).min(b.len());
            self.pending[self.len..self.len + take].copy_from_slice(&b[..take]);
            self.len += take;
            b = &b[take..];
            if self.len < 8 {
                return;
            }
            self.word(u64::from_le_bytes(self.pending));
            self.len = 0;
        }
        let mut chunks = b.chunks_exact(8);
        for c in &mut chunks {
            self.word(u64::from_le_bytes(c.try_into().expect("eight bytes")));
        }
        let rest = chunks.remainder();
        self.pending[..rest.len()].copy_from_slice(rest);
        self.len = rest.len();
    }

    /// The hash of everything so far (the stream may go on after).
    pub fn finish(&self) -> u64 {
        let mut s = WordHash {
            state: self.state,
            ..Default::default()
        };
        let mut last = [0u8; 8];
        last[..self.len].copy_from_slice(&self.pending[..self.len]);
        s.word(u64::from_le_bytes(last));
        s.word(self.total);
        s.state ^ (s.state >> 31)
    }

    pub fn of(b: &[u8]) -> u64 {
        let mut s = WordHash::default();
        s.update(b);
        s.finish()
    }
}

/// The hash of a scene file as the CLI sees it (for tests and tools).
pub fn scene_file_hash(path: &Path) -> Result<u64> {
    scene_hash(&crate::scene::load_scene(path)?)
}

#[cfg(test)]
mod tests {
    use super::WordHash;

    #[test]
    fn the_word_hash_does_not_depend_on_how_the_stream_is_cut_and_sees_one_bit() {
        let data: Vec<u8> = (0..1000u32).map(|i| (i * 37 % 251) as u8).collect();
        let whole = WordHash::of(&data);
        for cut in [1, 3, 7, 8, 9, 500] {
            let mut s = WordHash::default();
            for part in data.chunks(cut) {
                s.update(part);
            }
            assert_eq!(s.finish(), whole, "cut into {cut}-byte parts");
        }
        let mut flipped = data.clone();
        flipped[517] ^= 4;
        assert_ne!(WordHash::of(&flipped), whole);
        assert_ne!(WordHash::of(&data[..999]), whole);
        let mut zero_padded = data[..999].to_vec();
        zero_padded.push(0);
        assert_ne!(WordHash::of(&zero_padded), WordHash::of(&data[..999]));
    }
}
