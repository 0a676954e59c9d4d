//! The integration tests of `locoman-log`, one binary: each file is a module (one link
//! instead of one per file, which was most of their build time in CI).

#[path = "layout.rs"]
mod layout;
#[path = "live.rs"]
mod live;
#[path = "mcap_file.rs"]
mod mcap_file;
#[path = "read_roundtrip.rs"]
mod read_roundtrip;
