//! Writes the built-in LocoMan's self-collision exclusions
//! (`assets/locoman/self_collision_exclusions.toml`): the body pairs that never penetrate in
//! 1 000 000 configurations sampled uniformly over the joint ranges
//! ([`locoman_sim::self_collision`]).
//!
//! ```text
//! cargo run --release -p locoman-sim --example self_collision_exclusions > assets/locoman/self_collision_exclusions.toml
//! ```

use locoman_sim::self_collision::{never_touching_pairs, ExclusionFile};

const SAMPLES: usize = 1_000_000;
const SEED: u64 = 1;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let model = locoman_model::assets::locoman();
    let pairs = never_touching_pairs(&model, SAMPLES, SEED)?;
    // One pair per line (what `toml` writes is one long line).
    let mut text = format!(
        "about = \"LocoMan body pairs that never penetrate in {SAMPLES} configurations sampled uniformly over the joint ranges (seed {SEED}); written by crates/locoman-sim/examples/self_collision_exclusions.rs, checked by crates/locoman-sim/tests/self_collision.rs\"\nexclude = [\n"
    );
    for (a, b) in &pairs {
        text.push_str(&format!("  [\"{a}\", \"{b}\"],\n"));
    }
    text.push_str("]\n");
    // What is written parses as what the simulator reads.
    let _: ExclusionFile = toml::from_str(&text)?;
    print!("{text}");
    Ok(())
}
