//! The integration tests of `locoman-real`, one binary: each file is a module (one link
//! instead of one per file, which was most of their build time in CI).

#[path = "codec.rs"]
mod codec;
#[path = "link.rs"]
mod link;
#[path = "safety.rs"]
mod safety;
#[path = "servos.rs"]
mod servos;
