//! The integration tests of `locoman-runtime`, one binary: each file is a module (one link
//! instead of one per file, which was most of their build time in CI).
//! `no_alloc_loop.rs` build on their own: a global allocator counts every thread's allocations.

#[path = "bimanual_mode.rs"]
mod bimanual_mode;
#[path = "estimator_switching.rs"]
mod estimator_switching;
#[path = "sit_down.rs"]
mod sit_down;
