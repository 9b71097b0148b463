//! The full plausibility sweep (ignored: minutes).

use super::*;

/// Every pair × all 8 subjects × 2 seeds (about 16× the survey's time): prints each failing
/// pair-run and the count that pass.
#[test]
#[ignore = "the full sweep (minutes); run with --ignored --nocapture"]
fn sweep_all_subjects_and_seeds() {
    let pairs = all_pairs();
    let mut ok = 0;
    let mut n = 0;
    let mut failed = Vec::new();
    // The worst value of each check over every run: penetration (most negative), joint and
    // object step, holding hand off, slip; for the object: fastest rotation, gap under it
    // unheld, depth below the floor, a ball's roll slip, least turn of a handled object.
    let mut worst = (f32::MAX, 0.0f64, 0.0f64, 0.0f32, 0.0f64);
    let mut turns = (0.0f64, f64::MIN, f64::MIN, 0.0f64, f64::MAX);
    // Least final turn of a box turned over, least turn of the tipped stool.
    let mut over = (f64::MAX, f64::MAX);
    for sub in 1..=8u32 {
        for seed in [3u64, 101] {
            for r in survey(&pairs, person(sub, seed + sub as u64)) {
                n += 1;
                worst.0 = worst.0.min(r.penetration.0);
                worst.1 = worst.1.max(r.joint_jump.0);
                worst.2 = worst.2.max(r.object_jump.0);
                worst.3 = worst.3.max(r.hand_off.0);
                worst.4 = worst.4.max(r.slip.0);
                turns.0 = turns.0.max(r.spin.0);
                turns.1 = turns.1.max(r.unsupported.0);
                turns.2 = turns.2.max(r.sunk.0);
                turns.3 = turns.3.max(r.roll_slip.0);
                if r.needs_hands {
                    turns.4 = turns.4.min(r.turned.0);
                }
                if r.flips {
                    over.0 = over.0.min(r.end_turn);
                }
                if r.tips {
                    over.1 = over.1.min(r.turned.0);
                }
                let f = r.failures();
                if f.is_empty() {
                    ok += 1;
                } else {
                    println!("SWEEP sub {sub} seed {}: {}", seed + sub as u64, r.line());
                    failed.extend(f.into_iter().map(|l| format!("sub {sub} seed {seed}: {l}")));
                }
            }
        }
    }
    println!("SWEEP {ok} of {n} pair-runs pass");
    let (pen, jump, obj, hand, slip) = worst;
    println!("SWEEP worst: pen {pen:.4} jump {jump:.3} obj {obj:.3} hand {hand:.3} slip {slip:.3}");
    let (spin, gap, sunk, roll, turned) = turns;
    println!(
        "SWEEP worst: spin {spin:.1} deg/s, unheld gap {gap:.4}, sunk {sunk:.4}, roll slip \
         {roll:.4}, least turn of a handled object {turned:.1} deg"
    );
    println!(
        "SWEEP least: a box turned over ends {:.1} deg from its first orientation, the stool \
         tips {:.1} deg",
        over.0, over.1
    );
    assert!(failed.is_empty(), "{} checks fail:\n{}", failed.len(), failed.join("\n"));
}
