//! The integration tests of `locoman-control`, one binary: each file is a module (one link
//! instead of one per file, which was most of their build time in CI).
//! `no_alloc.rs`, `no_alloc_seated.rs` build on their own: a global allocator counts every thread's allocations.

mod common;
#[path = "joint_limits.rs"]
mod joint_limits;
#[path = "modes.rs"]
mod modes;
#[path = "qp.rs"]
mod qp;
#[path = "recorded_states.rs"]
mod recorded_states;
#[path = "stance_in_sim.rs"]
mod stance_in_sim;
#[path = "wbc_modes_in_sim.rs"]
mod wbc_modes_in_sim;
