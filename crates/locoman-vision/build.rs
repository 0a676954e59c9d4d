//! Lets `locoman` and its test binaries find libmujoco at run time without LD_LIBRARY_PATH: an rpath
//! to the library folder that `cargo xtask` sets up (`target/mujoco/lib`), both relative to the
//! binary (`$ORIGIN`) and absolute.
fn main() {
    println!("cargo::rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    println!("cargo::rustc-link-arg=-Wl,-rpath,$ORIGIN/../mujoco/lib:$ORIGIN/../../mujoco/lib");
    if let Ok(dir) = std::env::var("MUJOCO_DYNAMIC_LINK_DIR") {
        println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
    }
}
