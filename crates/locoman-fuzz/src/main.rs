//! `locoman-fuzz [--cases N] [--target NAME]… [--seed S]`: runs N generated inputs (default
//! 1,000,000) against each target (default: all), prints a table, writes the inputs of failures
//! to `target/fuzz-crashes/`, and exits non-zero if there were any. `cargo xtask fuzz` runs it.

use locoman_fuzz::{run, Target};
use std::process::ExitCode;
use std::time::Instant;

fn main() -> ExitCode {
    let mut cases: u64 = 1_000_000;
    let mut seed: u64 = 1;
    let mut targets = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let value = args.next();
        let parsed = match (a.as_str(), value.as_deref()) {
            ("--cases", Some(v)) => v.parse().map(|n| cases = n).is_ok(),
            ("--seed", Some(v)) => v.parse().map(|n| seed = n).is_ok(),
            ("--target", Some(v)) => match Target::from_name(v) {
                Some(t) => {
                    targets.push(t);
                    true
                }
                None => false,
            },
            _ => false,
        };
        if !parsed {
            let names: Vec<&str> = Target::ALL.iter().map(|t| t.name()).collect();
            eprintln!(
                "usage: locoman-fuzz [--cases N] [--target {}]… [--seed S]",
                names.join("|")
            );
            return ExitCode::from(2);
        }
    }
    if targets.is_empty() {
        targets = Target::ALL.to_vec();
    }
    // The targets' own panics are caught and counted; the default hook would print each one.
    std::panic::set_hook(Box::new(|_| {}));
    let crashes =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/fuzz-crashes");
    let mut failed = 0;
    println!("target        cases     parsed    refused  failures     s");
    for t in targets {
        let start = Instant::now();
        let report = run(t, cases, seed, &|n| {
            if n % 100_000 == 0 {
                eprint!("\r{} {n}/{cases}   ", t.name());
            }
        });
        eprint!("\r\x1b[2K");
        println!(
            "{:<12} {:>8} {:>10} {:>10} {:>9} {:>5.0}",
            t.name(),
            report.cases,
            report.accepted,
            report.refused,
            report.failed,
            start.elapsed().as_secs_f64()
        );
        for (k, (why, input)) in report.failures.iter().enumerate() {
            let _ = std::fs::create_dir_all(&crashes);
            let file = crashes.join(format!("{}-{k}.bin", t.name()));
            let _ = std::fs::write(&file, input);
            println!("  {why} (input in {})", file.display());
        }
        failed += report.failed;
    }
    if failed > 0 {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}
