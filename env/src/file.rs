//! Reading the files a task names (World and Task files, the maps and ranges they point at):
//! bounded in size, never blocking, and with parse errors that name a place but never quote it.
//!
//! A task file can name any path (`extends`, `map`, a symbolic link), so whatever the reader
//! reports may come from a file the user did not mean to show: a TOML error therefore says the
//! file, line and column and what was wrong, and not the line's text.

use std::path::Path;

/// What a non-regular path is, for the error message.
fn kind(t: std::fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "a FIFO";
        }
        if t.is_char_device() {
            return "a character device";
        }
        if t.is_block_device() {
            return "a block device";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    if t.is_dir() {
        "a directory"
    } else {
        "not a regular file"
    }
}

/// `cap` bytes as the errors write it: `1048576 bytes (1 MiB)`.
fn describe_cap(cap: u64) -> String {
    const MIB: u64 = 1 << 20;
    if cap >= MIB && cap.is_multiple_of(MIB) {
        format!("{cap} bytes ({} MiB)", cap / MIB)
    } else {
        format!("{cap} bytes")
    }
}

/// The bytes of the regular file `path` (or of the regular file a symbolic link names), at most
/// `cap` of them; the error is one line naming the path.
///
/// The type is checked before opening (opening a FIFO for reading blocks until a writer
/// appears, and `/dev/zero` never ends) and again on the opened file (the path may have been
/// replaced in between), and the read stops one byte past `cap`, so a file that grows while it
/// is read is refused rather than read whole.
pub fn read_bounded(path: &Path, cap: u64) -> Result<Vec<u8>, String> {
    let name = path.display();
    let fail = |e: std::io::Error| format!("cannot read {name}: {e}");
    let not_regular =
        |t: std::fs::FileType| format!("{name} is {}; only a regular file is read", kind(t));
    let meta = std::fs::metadata(path).map_err(fail)?;
    if !meta.is_file() {
        return Err(not_regular(meta.file_type()));
    }
    let file = std::fs::File::open(path).map_err(fail)?;
    let meta = file.metadata().map_err(fail)?;
    if !meta.is_file() {
        return Err(not_regular(meta.file_type()));
    }
    read_capped(file, cap).map_err(|e| format!("{name}: {e}"))
}

/// At most `cap` bytes of `source`: no more than `cap + 1` are ever read or held, whatever the
/// source does.
pub fn read_capped(source: impl std::io::Read, cap: u64) -> Result<Vec<u8>, String> {
    use std::io::Read;
    let mut bytes = Vec::new();
    source
        .take(cap.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(|e| format!("cannot read: {e}"))?;
    if bytes.len() as u64 > cap {
        return Err(format!("larger than the limit of {}", describe_cap(cap)));
    }
    Ok(bytes)
}

/// [`read_bounded`] of a text file: the bytes as UTF-8.
pub fn read_bounded_text(path: &Path, cap: u64) -> Result<String, String> {
    let bytes = read_bounded(path, cap)?;
    String::from_utf8(bytes).map_err(|e| format!("{} is not UTF-8 text: {e}", path.display()))
}

/// A TOML error of `text` as one line: `line L, column C: what` (toml's own message without
/// the quoted source line, which may belong to a file nobody meant to show).
pub fn toml_error(e: &toml::de::Error, text: &str) -> String {
    // Without its input, toml's own text is the message and the key path it was under.
    let mut bare = e.clone();
    bare.set_input(None);
    let what = bare.to_string();
    let what = what.trim().replace('\n', " ");
    match e.span() {
        Some(span) => {
            let (line, column) = line_column(text, span.start);
            format!("TOML error at line {line}, column {column}: {what}")
        }
        None => format!("TOML error: {what}"),
    }
}

/// The 1-based line and column (in characters) of byte `offset` of `text`.
pub fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let mut at = offset.min(text.len());
    while !text.is_char_boundary(at) {
        at -= 1;
    }
    let before = &text[..at];
    let line = before.matches('\n').count() + 1;
    let start = before.rfind('\n').map_or(0, |k| k + 1);
    (line, before[start..].chars().count() + 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_endless_source_is_read_only_to_the_limit() {
        let e = read_capped(std::io::repeat(b'#'), 1 << 20).unwrap_err();
        assert!(e.contains("1 MiB"), "{e}");
        assert_eq!(read_capped(&b"abc"[..], 3).unwrap(), b"abc");
        assert!(read_capped(&b"abcd"[..], 3)
            .unwrap_err()
            .contains("3 bytes"));
    }

    #[test]
    fn a_toml_error_names_the_place_and_not_the_text() {
        let text = "a = 1\nsecret = hunter2\n";
        let e = text.parse::<toml::Table>().unwrap_err();
        let m = toml_error(&e, text);
        assert!(m.starts_with("TOML error at line 2, column 10: "), "{m}");
        assert!(!m.contains("hunter2") && !m.contains('\n'), "{m}");
        let text = "[[disturbance.dropouts]]\nsensor = \"bogus\"\nstart = 1.0\nend = 2.0\n";
        let e = toml::from_str::<crate::world::World>(text).unwrap_err();
        let m = toml_error(&e, text);
        assert!(m.contains("sensor"), "{m}");
    }

    #[test]
    fn columns_count_characters() {
        assert_eq!(line_column("ab\ncé=x", 6), (2, 3));
        assert_eq!(line_column("", 5), (1, 1));
    }
}
