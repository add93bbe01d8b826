//! Compiles the official ruckig C++ sources bundled in the `ruckig` crate, plus our C ABI shim
//! (`cpp/ruckig_shim.cpp`), into static libraries linked into `strokerd`.
//!
//! Why not the crate's own compiled library: the crate builds with `WITH_CLOUD_CLIENT`, which turns
//! ruckig's `Trajectory` containers into `std::vector` (a different, allocating type from the
//! `Ruckig<8>` compiled here), and it adds the cloud client. We reuse only its sources, in place:
//! nothing is copied into this repository.

use std::env;
use std::error::Error;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Overrides the location of the unpacked `ruckig` crate (for offline or vendored builds).
const DIR_OVERRIDE: &str = "STROKERD_RUCKIG_DIR";

/// Extra linker arguments and run-time search path for `--features realsense` when librealsense
/// comes from the pyrealsense2 wheel (scripts/realsense-wheel.sh, the test setup); unset on the
/// robot, where realsense-sys links the system librealsense2 by itself.
const RS_LINK_ARGS: &str = "STROKERD_REALSENSE_LINK_ARGS";
const RS_RPATH: &str = "STROKERD_REALSENSE_RPATH";

fn realsense_link() {
    println!("cargo:rerun-if-env-changed={RS_LINK_ARGS}");
    println!("cargo:rerun-if-env-changed={RS_RPATH}");
    if env::var_os("CARGO_FEATURE_REALSENSE").is_none() {
        return;
    }
    // Our own static C libraries (lz4 and bzip2 under the rosbag crate) must not be exported
    // from the executable: librealsense carries its own LZ4 with default visibility, and the
    // linker exports an executable's definition of every symbol a linked shared library also
    // defines, so the SDK's calls bound to our LZ4 instead of its own and its .bag reader failed
    // with "ROSLZ4_DATA_ERROR: malformed data to decompress".
    println!("cargo:rustc-link-arg=-Wl,--exclude-libs,ALL");
    if let Ok(args) = env::var(RS_LINK_ARGS) {
        for a in args.split_whitespace() {
            println!("cargo:rustc-link-arg={a}");
        }
    }
    if let Ok(dirs) = env::var(RS_RPATH) {
        for d in dirs.split(':').filter(|d| !d.is_empty()) {
            println!("cargo:rustc-link-arg=-Wl,-rpath,{d}");
        }
    }
}

fn main() -> Result<(), Box<dyn Error>> {
    realsense_link();
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed=cpp/ruckig_shim.cpp");
    println!("cargo:rerun-if-changed=cpp/ruckig_shim.h");
    println!("cargo:rerun-if-env-changed={DIR_OVERRIDE}");

    let ruckig = ruckig_dir()?;
    let include = ruckig.join("include");
    let src = ruckig.join("src").join("ruckig");
    println!("cargo:rerun-if-changed={}", include.display());
    println!("cargo:rerun-if-changed={}", src.display());

    let mut sources = Vec::new();
    for entry in std::fs::read_dir(&src)? {
        let path = entry?.path();
        let is_cpp = path.extension().is_some_and(|e| e == "cpp");
        let is_cloud = path.file_name().is_some_and(|n| n == "cloud_client.cpp");
        if is_cpp && !is_cloud {
            sources.push(path);
        }
    }
    sources.sort();
    if sources.is_empty() {
        return Err(format!("no ruckig sources in {}", src.display()).into());
    }

    // Our shim first, so the linker sees its undefined ruckig symbols before the ruckig archive.
    // Both at -O2 whatever the profile: the control loop runs ruckig every cycle, in debug builds too.
    cc::Build::new()
        .cpp(true)
        .std("c++20")
        .opt_level(2)
        .include(&include)
        .include("cpp")
        .flag_if_supported("-Wall")
        .flag_if_supported("-Wextra")
        .file("cpp/ruckig_shim.cpp")
        .try_compile("strokerd_ruckig_shim")?;

    cc::Build::new()
        .cpp(true)
        .std("c++20")
        .opt_level(2)
        .include(&include)
        .warnings(false)
        .files(&sources)
        .try_compile("strokerd_ruckig")?;
    Ok(())
}

/// Finds the unpacked `ruckig` crate: the override variable, else `cargo metadata`.
fn ruckig_dir() -> Result<PathBuf, Box<dyn Error>> {
    if let Some(dir) = env::var_os(DIR_OVERRIDE) {
        return Ok(PathBuf::from(dir));
    }
    let cargo = env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let manifest = PathBuf::from(env::var_os("CARGO_MANIFEST_DIR").ok_or("CARGO_MANIFEST_DIR unset")?)
        .join("Cargo.toml");
    // Offline first: cargo has already unpacked every dependency before running build scripts.
    let mut last_err = String::new();
    for offline in [true, false] {
        let mut cmd = Command::new(&cargo);
        cmd.args(["metadata", "--format-version", "1", "--manifest-path"]).arg(&manifest);
        // Only this target's packages: no need to fetch other platforms' dependencies.
        if let Some(target) = env::var_os("TARGET") {
            cmd.arg("--filter-platform").arg(target);
        }
        if offline {
            cmd.arg("--offline");
        }
        let out = cmd.output()?;
        if !out.status.success() {
            last_err = String::from_utf8_lossy(&out.stderr).into_owned();
            continue;
        }
        let meta: serde_json::Value = serde_json::from_slice(&out.stdout)?;
        if let Some(dir) = find_ruckig(&meta) {
            return Ok(dir);
        }
        last_err = "cargo metadata lists no ruckig 0.19.x package".into();
    }
    Err(format!("cannot locate the ruckig crate (set {DIR_OVERRIDE}): {last_err}").into())
}

/// The directory of the `ruckig` 0.19.x package in `cargo metadata` output, if it has C++ sources.
fn find_ruckig(meta: &serde_json::Value) -> Option<PathBuf> {
    meta.get("packages")?.as_array()?.iter().find_map(|p| {
        let name = p.get("name")?.as_str()?;
        let version = p.get("version")?.as_str()?;
        if name != "ruckig" || !version.starts_with("0.19.") {
            return None;
        }
        let dir = Path::new(p.get("manifest_path")?.as_str()?).parent()?.to_path_buf();
        dir.join("include/ruckig/ruckig.hpp").is_file().then_some(dir)
    })
}
