//! The integration tests of `locoman-commander`, one binary: each file is a module (one link
//! instead of one per file, which was most of their build time in CI).

#[path = "fsm.rs"]
mod fsm;
#[path = "manipulation_in_sim.rs"]
mod manipulation_in_sim;
#[path = "mission.rs"]
mod mission;
#[path = "narrow_space_in_sim.rs"]
mod narrow_space_in_sim;
#[path = "trot_in_sim.rs"]
mod trot_in_sim;
#[path = "velocity_steps_in_sim.rs"]
mod velocity_steps_in_sim;
