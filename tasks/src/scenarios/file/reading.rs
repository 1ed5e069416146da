//! Reading a file without blocking or exhausting memory, and where a file's relative paths
//! resolve.

use std::path::{Path, PathBuf};

/// Where a file's relative paths are read from.
pub enum Source<'a> {
    /// A file on disk: relative paths resolve against this folder.
    Disk(&'a Path),
    /// A file compiled into the crate: relative paths name other compiled-in files.
    Embedded(&'a [(&'static str, &'static [u8])]),
}

/// Largest scenario file read \[bytes\].
pub const MAX_SCENARIO_BYTES: u64 = 1 << 20;

/// Largest map file read [bytes].
pub(super) const MAX_MAP_BYTES: u64 = 16 << 20;

impl Source<'_> {
    pub(super) fn read(&self, rel: &str) -> Result<(Vec<u8>, PathBuf), String> {
        match self {
            Source::Disk(dir) => {
                let p = dir.join(rel);
                read_regular_file(&p, MAX_MAP_BYTES).map(|b| (b, p))
            }
            Source::Embedded(files) => files
                .iter()
                .find(|(name, _)| *name == rel)
                .map(|(name, bytes)| (bytes.to_vec(), PathBuf::from(name)))
                .ok_or_else(|| format!("`{rel}` is not a compiled-in file")),
        }
    }
}

/// The bytes of a regular file of at most `cap` bytes (a FIFO or a device is refused, so that
/// reading cannot block or exhaust memory).
pub fn read_regular_file(path: &Path, cap: u64) -> Result<Vec<u8>, String> {
    use std::io::Read;
    let name = path.display();
    let meta = std::fs::metadata(path).map_err(|e| format!("cannot read {name}: {e}"))?;
    if !meta.is_file() {
        return Err(format!("{name} is not a regular file"));
    }
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|f| f.take(cap + 1).read_to_end(&mut bytes))
        .map_err(|e| format!("cannot read {name}: {e}"))?;
    if bytes.len() as u64 > cap {
        return Err(format!("{name} is larger than {cap} bytes"));
    }
    Ok(bytes)
}
