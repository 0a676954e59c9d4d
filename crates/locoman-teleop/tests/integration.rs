//! The integration tests of `locoman-teleop`, one binary: each file is a module (one link
//! instead of one per file, which was most of their build time in CI).

#[path = "estop.rs"]
mod estop;
#[path = "inputs.rs"]
mod inputs;
#[path = "net.rs"]
mod net;
#[path = "path.rs"]
mod path;
