//! How the hard cases' seeds (`anatomy::builtin`'s HARD_SEEDS) were chosen: for each hard
//! case k, the first seed from 1001 on (after the previous case's) whose case generates and
//! whose two siphons both turn ≥ 100° over 10 mm.
//!
//! `cargo run --release --example hard_seeds` prints the list.

use anatomy::*;
/// Print the seeds.
fn main() {
    let mut seeds = vec![];
    let mut next = 1001u64;
    for k in 0..20 {
        loop {
            let seed = next;
            next += 1;
            if let Ok(c) = generate(&hard_params(k), seed) {
                let m = morphometry(&c);
                if Side::BOTH.iter().all(|s| m.side(*s).max_turn_10mm_deg.unwrap() >= 100.0) {
                    seeds.push(seed);
                    break;
                }
            }
        }
    }
    println!("{seeds:?}");
}
