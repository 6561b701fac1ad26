//! The contract: the same seed gives the same run, byte for byte; a
//! different seed gives a different one.

use skyshow::runtime::StopFlag;
use skyshow::sim::thrower::Profile;

use crate::util::{Reacher, run_sim, sky};

fn log_of(seed: u64, dir: &std::path::Path, name: &str) -> Vec<u8> {
    let f = sky();
    let path = dir.join(name);
    let mut c = Reacher::new(f.clone());
    run_sim(
        &f,
        seed,
        Profile::Novice,
        300,
        &mut c,
        Some(&path),
        StopFlag::new(),
    );
    std::fs::read(path).unwrap()
}

#[test]
fn same_seed_same_log_and_other_seed_other_log() {
    let dir = tempfile::tempdir().unwrap();
    let a = log_of(11, dir.path(), "a.jsonl");
    let b = log_of(11, dir.path(), "b.jsonl");
    let c = log_of(12, dir.path(), "c.jsonl");
    // One line per tick: 300, then the ease to rest that ends every run.
    let lines = a.iter().filter(|&&b| b == b'\n').count();
    assert!((300..400).contains(&lines), "{lines} lines");
    assert!(a == b, "two runs with seed 11 differ");
    assert!(
        a != c,
        "seeds 11 and 12 gave the same log: the world does not reach the log"
    );
}
