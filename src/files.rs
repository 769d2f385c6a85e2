//! Input files: only regular files are opened. Opening a FIFO blocks until
//! a writer appears (forever, for a path an attacker chose), and a device
//! such as `/dev/zero` reads without end, so the type is checked before
//! the file is opened, following symlinks, and again on the open file.

use std::io::Read;
use std::path::Path;

/// The largest input file limn reads (a mesh, a glTF buffer): 4 GiB.
pub const MAX_FILE_BYTES: u64 = 4 << 30;

/// The length of `path` if it is (or links to) a regular file; an error
/// naming what it is otherwise. Never opens the file.
pub fn regular_file_len(path: &Path) -> std::io::Result<u64> {
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(std::io::Error::other("not a regular file"));
    }
    Ok(meta.len())
}

/// Read a file that must be a regular file of at most `MAX_FILE_BYTES`.
pub fn read_regular_file(path: &Path) -> std::io::Result<Vec<u8>> {
    regular_file_len(path)?;
    let file = std::fs::File::open(path)?;
    // The path may have been replaced between the two looks.
    let meta = file.metadata()?;
    if !meta.is_file() {
        return Err(std::io::Error::other("not a regular file"));
    }
    if meta.len() > MAX_FILE_BYTES {
        return Err(std::io::Error::other(format!(
            "{} bytes is larger than limn reads ({MAX_FILE_BYTES})",
            meta.len()
        )));
    }
    let mut data = Vec::with_capacity(meta.len() as usize);
    file.take(MAX_FILE_BYTES).read_to_end(&mut data)?;
    Ok(data)
}
