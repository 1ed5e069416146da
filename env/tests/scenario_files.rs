//! Reading scenario files: only regular files of at most `MAX_FILE_BYTES` are read. A FIFO used
//! to block `World::from_file` forever and `/dev/zero` to exhaust memory.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::mpsc;
use std::time::Duration;
use tandemlift_env::world::{World, MAX_FILE_BYTES};
use tandemlift_env::EnvError;

/// A fresh directory under the system's temp dir, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> Self {
        let p = std::env::temp_dir().join(format!(
            "tandemlift-env-{tag}-{}-{:?}",
            std::process::id(),
            std::thread::current().id()
        ));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).unwrap();
        Self(p)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// `World::from_file(path)` on another thread, failing the test instead of hanging it.
fn read_with_timeout(path: &Path) -> tandemlift_env::Result<World> {
    let (tx, rx) = mpsc::channel();
    let p = path.to_path_buf();
    std::thread::spawn(move || {
        let _ = tx.send(World::from_file(&p));
    });
    rx.recv_timeout(Duration::from_secs(10))
        .unwrap_or_else(|_| panic!("World::from_file({}) blocked", path.display()))
}

fn scenario_message(r: tandemlift_env::Result<World>) -> String {
    match r {
        Err(EnvError::WorldFile(m)) => m,
        other => panic!("expected a scenario error, got {other:?}"),
    }
}

#[test]
fn a_fifo_is_refused_without_blocking() {
    let dir = TempDir::new("fifo");
    let fifo = dir.0.join("scenario.toml");
    let status = Command::new("mkfifo").arg(&fifo).status().unwrap();
    assert!(status.success(), "mkfifo failed");
    let m = scenario_message(read_with_timeout(&fifo));
    assert!(
        m.contains(&fifo.display().to_string()) && m.contains("FIFO") && m.contains("regular file"),
        "{m}"
    );
}

#[test]
fn dev_zero_and_directories_are_refused() {
    let zero = Path::new("/dev/zero");
    if zero.exists() {
        let m = scenario_message(read_with_timeout(zero));
        assert!(
            m.contains("/dev/zero") && m.contains("character device"),
            "{m}"
        );
    }
    let dir = TempDir::new("dir");
    let m = scenario_message(read_with_timeout(&dir.0));
    assert!(m.contains("directory"), "{m}");
}

#[test]
fn files_over_the_limit_are_refused_and_at_the_limit_read() {
    let dir = TempDir::new("size");
    let path = dir.0.join("big.toml");
    // A valid document padded with a comment to exactly the limit: read and parsed.
    let head = "[plant]\ndt = 0.001\n#";
    let pad = MAX_FILE_BYTES as usize - head.len() - 1;
    std::fs::write(&path, format!("{head}{}\n", "x".repeat(pad))).unwrap();
    assert_eq!(std::fs::metadata(&path).unwrap().len(), MAX_FILE_BYTES);
    read_with_timeout(&path).unwrap();
    // One byte more is refused, naming the path and the limit.
    std::fs::write(&path, format!("{head}{}\n", "x".repeat(pad + 1))).unwrap();
    let m = scenario_message(read_with_timeout(&path));
    assert!(
        m.contains(&path.display().to_string()) && m.contains("1 MiB"),
        "{m}"
    );
    // A symbolic link to a regular file is a regular file.
    let ok = dir.0.join("ok.toml");
    std::fs::write(&ok, "[sensors]\npreset = \"none\"\n").unwrap();
    let link = dir.0.join("link.toml");
    std::os::unix::fs::symlink(&ok, &link).unwrap();
    read_with_timeout(&link).unwrap();
}

#[test]
fn missing_and_non_utf8_files_name_the_path() {
    let dir = TempDir::new("misc");
    let missing = dir.0.join("nonexistent.toml");
    let m = scenario_message(read_with_timeout(&missing));
    assert!(m.contains("nonexistent.toml"), "{m}");
    let bin = dir.0.join("bin.toml");
    std::fs::write(&bin, [0xff, 0xfe, 0x00]).unwrap();
    let m = scenario_message(read_with_timeout(&bin));
    assert!(m.contains("bin.toml") && m.contains("UTF-8"), "{m}");
}
