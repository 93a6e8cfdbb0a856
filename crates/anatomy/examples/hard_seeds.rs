//! How the hard cases' seeds (`anatomy::builtin`'s HARD_SEEDS) were chosen: for each hard
//! case k, the first seed from 1001 on (after the previous case's) whose case generates and
//! whose two siphons both turn ≥ 100° over 10 mm and whose lumens keep 0.5 mm clear of
//! themselves (`anatomy::self_clearance`).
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
                let clear = c
                    .tree
                    .branches
                    .iter()
                    .all(|b| self_clearance(b).is_none_or(|g| g.gap_mm > 0.5));
                if clear
                    && Side::BOTH
                        .iter()
                        .all(|s| m.side(*s).max_turn_10mm_deg.unwrap() >= 100.0)
                {
                    seeds.push(seed);
                    break;
                }
            }
        }
    }
    println!("{seeds:?}");
}
