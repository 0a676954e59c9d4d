//! The integration tests of `locoman-model`, one binary: each file is a module (one link
//! instead of one per file, which was most of their build time in CI).

#[path = "spatial.rs"]
mod spatial;
#[path = "urdf.rs"]
mod urdf;
