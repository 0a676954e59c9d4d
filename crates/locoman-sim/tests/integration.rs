//! The simulator's integration tests, one binary (each file is a module: one link instead of
//! seven, which is most of their build time in CI).

#[path = "backend.rs"]
mod backend;
#[path = "dynamics_vs_mujoco.rs"]
mod dynamics_vs_mujoco;
#[path = "faults.rs"]
mod faults;
#[path = "physics.rs"]
mod physics;
#[path = "physics_shortcuts.rs"]
mod physics_shortcuts;
#[path = "scenes.rs"]
mod scenes;
#[path = "self_collision.rs"]
mod self_collision;
#[path = "stand.rs"]
mod stand;
