// The build id of a crate with agent binaries, shared by the build scripts of `agents` and
// `world` (each `include!`s this file). The launcher starts an agent's binary beside it only
// when that binary says the build id the launcher was compiled with: `cargo run --release`
// relinks only `swarmhunt`, and the agents left beside it by an earlier `--workspace` build
// would otherwise fly old code without a word.
//
// The id hashes the sources the binaries are built from (the crate's own, `shared`'s, the
// manifests and the lock file), so it changes exactly when one of them does, and a rebuild of
// the same sources gives the same id. FNV-1a by hand: a dozen lines, and no build-dependency
// for every build of the workspace to compile first.

use std::path::{Path, PathBuf};

/// Hashes `dirs` (relative to the workspace root, the folder above this crate's manifest) and
/// the root's `Cargo.lock`, tells cargo to run again when any of them changes, and sets
/// `SWARMHUNT_BUILD_ID` (16 hex digits) and `SWARMHUNT_VERSION` (`0.1.0 (build <id>)`, what the
/// crate's binaries say in `--version`) for the crate's code.
fn emit_build_id(dirs: &[&str]) {
    let manifest = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").expect("cargo sets it"));
    let root = manifest.parent().expect("a crate inside the workspace").to_path_buf();
    let mut files = Vec::new();
    for dir in dirs {
        let dir = root.join(dir);
        println!("cargo:rerun-if-changed={}", dir.display());
        collect_files(&dir, &mut files);
    }
    let lock = root.join("Cargo.lock");
    println!("cargo:rerun-if-changed={}", lock.display());
    files.push(lock);
    files.sort();
    let mut hash = Fnv1a::default();
    for file in &files {
        let Ok(bytes) = std::fs::read(file) else {
            continue; // no lock file (a crate built from elsewhere): the sources still count
        };
        let name = file.strip_prefix(&root).unwrap_or(file);
        hash.write(name.to_string_lossy().as_bytes());
        hash.write(&(bytes.len() as u64).to_le_bytes());
        hash.write(&bytes);
    }
    let id = format!("{:016x}", hash.0);
    let version = std::env::var("CARGO_PKG_VERSION").expect("cargo sets it");
    println!("cargo:rustc-env=SWARMHUNT_BUILD_ID={id}");
    println!("cargo:rustc-env=SWARMHUNT_VERSION={version} (build {id})");
}

/// Every file under `dir`, in any order (the caller sorts); build output folders left out.
fn collect_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        if dir.is_file() {
            out.push(dir.to_path_buf());
        }
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            if path.file_name().is_some_and(|n| n == "target") {
                continue;
            }
            collect_files(&path, out);
        } else {
            out.push(path);
        }
    }
}

/// 64-bit FNV-1a.
struct Fnv1a(u64);

impl Default for Fnv1a {
    fn default() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv1a {
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
}
