//! The integration tests of `locoman-experiments`, one binary: each file is a module (one link
//! instead of one per file, which was most of their build time in CI).

#[path = "robustness.rs"]
mod robustness;
#[path = "scenarios.rs"]
mod scenarios;
#[path = "seated_bimanual.rs"]
mod seated_bimanual;
#[path = "standup_plan.rs"]
mod standup_plan;
#[path = "tracking.rs"]
mod tracking;
#[path = "workspace.rs"]
mod workspace;
