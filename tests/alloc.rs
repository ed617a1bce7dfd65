//! No heap allocation in the per-step hot path of the closed loop (controller + sensors +
//! motors + disturbances + plant), counted by a global allocator. Recording is not part of the
//! hot path: it runs at the sample rate and buffers by design.

mod common;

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

/// No allocation per step anywhere in the closed loop: controllers, sensors, motors,
/// disturbances and both plants, rapier's own `PhysicsPipeline::step` included. The engine
/// half of this holds because of our rapier patch (vendor/rapier3d-f64/UOSL-PATCH.md): stock
/// rapier 0.36.1 allocates 3 times per step here (the modified-body list and the joint
/// selection, both because forces went through `get_mut`, and the solver's `StageSync`), 4 with
/// its debug assertions on. The rapier dev profile has those assertions off (Cargo.toml), so
/// this test sees the engine as the release build runs it.
#[test]
fn closed_loop_steps_do_not_allocate() {
    use uosl::assemble::RunOptions;
    use uosl::config::Scenario;
    use uosl::drive::ControllerKind;
    use uosl::plant::{trimmed_hover, Plant, PlantKind, RapierOptions, RapierPlant};
    // The bare rapier plant, stepping a trimmed hover with the offset load.
    let p = common::paper_params();
    let (s0, input) = trimmed_hover(&p, 10.0);
    let mut bare = RapierPlant::new(p, s0, RapierOptions::default());
    for _ in 0..2000 {
        bare.step(&input, 1e-3).unwrap();
    }
    // This is the only test in this binary, so no other thread allocates meanwhile.
    let engine = count(2000, || bare.step(&input, 1e-3).unwrap());
    assert_eq!(
        engine, 0,
        "the rapier plant allocated {engine} times in 2000 steps"
    );
    // gust_step has every per-step stage on: Dryden wind, drag, downwash, sensor rates,
    // delays and noise, motor lag and thrust limits. flight_L012 is the clean paper setting.
    for name in ["gust_step", "flight_L012"] {
        let path = format!(
            "{}/assets/scenarios/{name}.toml",
            env!("CARGO_MANIFEST_DIR")
        );
        let sc = Scenario::load(std::path::Path::new(&path)).unwrap();
        for plant in [PlantKind::Analytic, PlantKind::Rapier] {
            for controller in ControllerKind::all() {
                let o = RunOptions {
                    plant,
                    controller: Some(controller),
                    ..RunOptions::of(&sc)
                };
                let mut s = uosl::assemble::run(&sc, &o).unwrap();
                // Warm up: buffers (sensor delay queues, the engine's work arrays) reach
                // their size. The window below spans gust_step's 4 s velocity step.
                for _ in 0..2000 {
                    s.step().unwrap();
                }
                let n = count(4000, || s.step().unwrap());
                assert_eq!(
                    n, 0,
                    "{name}, {plant:?} with {controller:?}: {n} allocations in 4000 steps"
                );
            }
        }
    }
}
