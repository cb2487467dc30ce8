//! The mechanism behind the slowdown of runs with WDL off (docs/training.md, "Why training with
//! WDL off slowed down"): whatever a minibatch step leaves behind in the process must not grow
//! from one step to the next. The autodiff graph's bookkeeping is private to burn, so this test
//! watches what it lives in, the heap: a counting global allocator measures the bytes still
//! allocated after the 5th and after the 50th step. Before the fix, every step left about a
//! dozen graph nodes behind on the parameters that get no gradient (with the target head off:
//! the target MDN's six tensors, once per thread), a few hundred kilobytes over 45 steps. The
//! hand-written step (`net_kernel`) run on autodiff parameters kept the values of every
//! parameter that gets no gradient once per step instead (937 kB over 45 steps with WDL off;
//! burn frees them only after a backward pass, and none runs any more): the learner's
//! parameters are plain tensors since.
//!
//! One test per binary and process: the allocator counts every thread, so nothing else may run
//! beside it.

use std::alloc::System;

use activepose_train::fixtures::{reference_coefficients, synthetic_minibatch};
use activepose_train::learner::{AdamSettings, Learner, Network};
use activepose_train::shape::NetShape;
use cap::Cap;

/// The system allocator, counting the bytes currently allocated (no limit).
#[global_allocator]
static ALLOCATOR: Cap<System> = Cap::new(System, usize::MAX);

/// Bytes still allocated after the 5th and after the 50th minibatch step of a tiny network with
/// the WDL coefficients `wdl` (two threads, as training runs).
fn live_bytes_after_steps(wdl: [f32; 5]) -> (isize, isize) {
    let shape = NetShape { observation: 11, state: 7, components: 3, hidden: 8 };
    let batch = synthetic_minibatch(&shape, 4, 5, 3);
    let coefficients = activepose_train::minibatch::LossCoefficients {
        wdl: activepose_train::wdl_head::PerHead(wdl),
        ..reference_coefficients()
    };
    let mut learner = Learner::new(shape, 0, AdamSettings::default());
    let mut after = Vec::new();
    for step in 1..=50 {
        learner.step(&batch, &coefficients, 1e-3, 0.5, 2).expect("finite losses");
        if step == 5 || step == 50 {
            after.push(ALLOCATOR.allocated() as isize);
        }
    }
    (after[0], after[1])
}

#[test]
fn a_minibatch_step_leaves_nothing_behind_with_any_head_switched_off() {
    let settings = [
        ("WDL off", [0.0; 5]),
        ("target head off", [1.0, 1.0, 1.0, 0.0, 0.1]),
        ("only the target head", [0.0, 0.0, 0.0, 1.0, 0.0]),
        ("all heads", [1.0, 1.0, 1.0, 1.0, 0.1]),
    ];
    for (name, wdl) in settings {
        let (fifth, fiftieth) = live_bytes_after_steps(wdl);
        let growth = fiftieth - fifth;
        // Allocator noise (a hash table or a thread-local cache resizing) is a few kilobytes
        // at most; the leak was about 12 graph nodes per step, some 5 kB a step.
        assert!(
            growth < 16 * 1024,
            "{name}: {growth} bytes more allocated after 50 steps than after 5"
        );
    }
}
