//! Reading a run's log in Rust: the mode timeline, the grippers' largest tracking error, the
//! foot forces and where the estimate ended against the truth, from `run.mcap`.
//!
//! `cargo run --release -p locoman-log --example read_run [runs/demo/run.mcap]`

use locoman_log::read::{Message, RunReader};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "runs/demo/run.mcap".into());
    let bytes = std::fs::read(&path)
        .map_err(|e| format!("{path}: {e} (run `cargo xtask demo` first, or give a run.mcap)"))?;
    let (mut ticks, mut mode, mut worst_mm) = (0u64, String::new(), 0f32);
    let (mut force_sum, mut last_base) = ([0f64; 4], None);
    for message in RunReader::new(&bytes)? {
        match message?.1 {
            Message::Controller(c) => {
                ticks += 1;
                if c.mode != mode {
                    println!("{:7.2} s  {}", c.time, c.mode);
                    mode = c.mode;
                }
                worst_mm = c.gripper_error_mm.iter().fold(worst_mm, |a, &b| a.max(b));
            }
            Message::Sensors(s) => {
                for (sum, f) in force_sum.iter_mut().zip(s.foot_force) {
                    *sum += f as f64;
                }
            }
            Message::Base(b) => last_base = Some(b),
            Message::Joints(_) | Message::Other(..) => {}
        }
    }
    if ticks == 0 {
        return Err(format!("{path} has no controller messages").into());
    }
    let mean = force_sum.map(|f| f / ticks as f64);
    println!("{ticks} ticks; largest gripper error while manipulating {worst_mm:.1} mm");
    println!(
        "mean foot forces FR {:.1} FL {:.1} RR {:.1} RL {:.1} N",
        mean[0], mean[1], mean[2], mean[3]
    );
    if let Some(b) = last_base.filter(|b| b.estimate.valid) {
        let (e, t) = (b.estimate.position, b.truth.position);
        print!(
            "final base estimate ({:.3}, {:.3}, {:.3}) m",
            e[0], e[1], e[2]
        );
        if b.truth.valid {
            print!(", truth ({:.3}, {:.3}, {:.3}) m", t[0], t[1], t[2]);
        }
        println!();
    }
    Ok(())
}
