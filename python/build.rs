//! The extension finds MuJoCo at run time in the PyPI wheel `mujoco==3.17.0`,
//! a dependency of the package: both are installed side by side in
//! `site-packages/`, so an rpath relative to the extension's own folder
//! (`site-packages/mgail/`) reaches `site-packages/mujoco/libmujoco.so.3.17.0`
//! with no LD_LIBRARY_PATH. (The library is the same file that the CLI links
//! from `.deps/`, unpacked from the same wheel.)

fn main() {
    println!("cargo::rustc-link-arg-cdylib=-Wl,-rpath,$ORIGIN/../mujoco");
    println!("cargo::rerun-if-changed=build.rs");
}
