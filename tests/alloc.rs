//! No heap allocation in the per-step hot path of the closed loop (controller + sensors +
//! motors + disturbances + plant), counted by a global allocator. Recording is not part of the
//! hot path: it runs at the sample rate and buffers by design.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);
static COUNTING: AtomicBool = AtomicBool::new(false);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn count(n: usize, mut f: impl FnMut()) -> usize {
    ALLOCATIONS.store(0, Ordering::Relaxed);
    COUNTING.store(true, Ordering::Relaxed);
    for _ in 0..n {
        f();
    }
    COUNTING.store(false, Ordering::Relaxed);
    ALLOCATIONS.load(Ordering::Relaxed)
}

/// Our side of the loop (controllers, sensors, motors, disturbances, the analytic plant, the
/// rapier plant's own code) allocates nothing per step. rapier 0.36 itself allocates inside
/// `PhysicsPipeline::step` (the modified-bodies list, the joint interaction list, the narrow
/// phase's solver graph and the island solver's setup: 4 per step here); the rapier closed loop
/// must allocate exactly what a bare rapier plant step does, no more.
#[test]
fn closed_loop_steps_do_not_allocate() {
    use uosl::experiment::Stepper;
    use uosl::model::{Params, State, Vector8};
    use uosl::plant::{Plant, PlantInput, RapierOptions, RapierPlant};
    use uosl::scenario::{ControllerKind, PlantKind, Scenario};
    let path = format!(
        "{}/assets/scenarios/gust_step.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let sc = Scenario::load(std::path::Path::new(&path)).unwrap();
    // The bare rapier plant, stepping a trimmed hover.
    let p = Params::paper();
    let s0 = State::new(
        Vector8::from_column_slice(&[0.0, 0.0, -10.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
        Vector8::zeros(),
    );
    let (up, torque) = uosl::sim::hover_trim(&p, &s0);
    let input = PlantInput {
        rotor_thrusts: p.mixer().thrusts(&uosl_controllers::Wrench {
            collective: -up,
            torque,
        }),
        ..Default::default()
    };
    let mut bare = RapierPlant::new(p, s0, RapierOptions::default());
    for _ in 0..2000 {
        bare.step(&input, 1e-3).unwrap();
    }
    let engine = count(2000, || bare.step(&input, 1e-3).unwrap());
    assert!(
        engine <= 4 * 2000,
        "the engine's own allocations grew: {engine}"
    );
    for plant in [PlantKind::Analytic, PlantKind::Rapier] {
        for controller in [
            ControllerKind::Proposed,
            ControllerKind::Backstepping,
            ControllerKind::Geometric,
            ControllerKind::Pid,
        ] {
            let mut s = Stepper::new(&sc, plant, Some(controller)).unwrap();
            // Warm up: buffers (sensor delay queues, the engine's work arrays) reach their size.
            for _ in 0..2000 {
                s.step().unwrap();
            }
            // This is the only test in this binary, so no other thread allocates meanwhile.
            let n = count(2000, || s.step().unwrap());
            let allowed = if plant == PlantKind::Rapier {
                engine
            } else {
                0
            };
            assert_eq!(
                n, allowed,
                "{plant:?} with {controller:?}: {n} allocations in 2000 steps"
            );
        }
    }
}
