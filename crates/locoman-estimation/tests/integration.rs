//! The integration tests of `locoman-estimation`, one binary: each file is a module (one link
//! instead of one per file, which was most of their build time in CI).

#[path = "kalman_in_sim.rs"]
mod kalman_in_sim;
#[path = "kalman_trot_in_sim.rs"]
mod kalman_trot_in_sim;
#[path = "kinematic_errors.rs"]
mod kinematic_errors;
#[path = "kinematic_in_sim.rs"]
mod kinematic_in_sim;
