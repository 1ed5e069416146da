//! Where a file's relative paths resolve, and how large what they name may be (the reading
//! itself is `tandemlift_env::file::read_bounded`, shared with the World's files).

use std::path::{Path, PathBuf};

/// Where a file's relative paths are read from.
pub enum Source<'a> {
    /// A file on disk: relative paths resolve against this folder.
    Disk(&'a Path),
    /// A file compiled into the crate: relative paths name other compiled-in files.
    Embedded(&'a [(&'static str, &'static [u8])]),
}

/// Largest map file read [bytes].
pub(super) const MAX_MAP_BYTES: u64 = 16 << 20;

impl Source<'_> {
    pub(super) fn read(&self, rel: &str) -> Result<(Vec<u8>, PathBuf), String> {
        match self {
            Source::Disk(dir) => {
                let p = dir.join(rel);
                tandemlift_env::file::read_bounded(&p, MAX_MAP_BYTES).map(|b| (b, p))
            }
            Source::Embedded(files) => files
                .iter()
                .find(|(name, _)| *name == rel)
                .map(|(name, bytes)| (bytes.to_vec(), PathBuf::from(name)))
                .ok_or_else(|| format!("`{rel}` is not a compiled-in file")),
        }
    }
}
