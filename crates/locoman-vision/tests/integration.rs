//! The integration tests of `locoman-vision`, one binary: each file is a module (one link
//! instead of one per file, which was most of their build time in CI).

#[path = "calibration.rs"]
mod calibration;
#[path = "pipeline.rs"]
mod pipeline;
#[path = "streams.rs"]
mod streams;
#[path = "teleop_in_sim.rs"]
mod teleop_in_sim;
