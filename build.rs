//! The studio page embeds three.js from npm (`package-lock.json` pins it): without
//! `node_modules/three` the build stops here with what to run, rather than with a missing
//! file deep in `src/studio/assets.rs`.

fn main() {
    let root = std::path::PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").unwrap_or_default());
    let three = root.join("node_modules/three/package.json");
    println!("cargo:rerun-if-changed={}", three.display());
    if !three.is_file() {
        eprintln!(
            "error: {} is missing. The studio page embeds three.js from npm: run `npm ci` \
             in {} (scripts/setup.sh does it).",
            three.display(),
            root.display()
        );
        std::process::exit(1);
    }
}
