//! The integration tests of `locoman-dynamics`, one binary: each file is a module (one link
//! instead of one per file, which was most of their build time in CI).
//! `no_alloc.rs` build on their own: a global allocator counts every thread's allocations.

#[path = "pinocchio.rs"]
mod pinocchio;
#[path = "properties.rs"]
mod properties;
#[path = "reference_poses.rs"]
mod reference_poses;
