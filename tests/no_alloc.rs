//! No heap allocation inside the hot steps (the speed targets of the model, controller and
//! engine issues), checked with a counting global allocator: after a warm-up, every step of
//! the loop below must leave the allocation counter where it was.

use parallel_npd::prelude::*;
use nalgebra::Vector2;
use parallel_npd::control::Observation;
use parallel_npd::model::{OpenLoop, Rk4, forward_dynamics};
use parallel_npd::robot::Robot;
use parallel_npd::runner::Simulation;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::Path;

/// Counts allocations made by the current thread (tests run on several threads).
struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|a| a.set(a.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|a| a.set(a.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_in(mut f: impl FnMut()) -> u64 {
    let before = ALLOCATIONS.with(Cell::get);
    f();
    ALLOCATIONS.with(Cell::get) - before
}

fn paper() -> parallel_npd::scene::Prepared {
    parallel_npd::scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper.toml"))
        .unwrap()
}

#[test]
fn forward_dynamics_does_not_allocate() {
    let robot = Robot::paper();
    let (x, v) = (Vector2::new(0.147, 0.218), Vector2::new(0.1, -0.05));
    let tau = [0.1, -0.2, 0.3];
    let n = allocations_in(|| {
        for _ in 0..100 {
            std::hint::black_box(forward_dynamics(&robot, &x, &v, &tau).unwrap());
        }
    });
    assert_eq!(n, 0, "forward dynamics allocated {n} times in 100 calls");
}

#[test]
fn an_rk4_step_of_eq_8_does_not_allocate() {
    let robot = Robot::paper();
    let mut system = OpenLoop::new(&robot, &[0.0; 3]);
    let mut rk = Rk4::new(4);
    let mut y = [0.147, 0.218, 0.0, 0.0];
    rk.step(&mut system, 0.0, &mut y, 1e-3).unwrap();
    let n = allocations_in(|| {
        for k in 0..100 {
            rk.step(&mut system, k as f64 * 1e-3, &mut y, 1e-3).unwrap();
        }
    });
    assert_eq!(n, 0, "100 RK4 steps allocated {n} times");
}

#[test]
fn the_analytic_rk4_step_with_the_neural_pd_does_not_allocate() {
    let mut sim = paper().analytic().unwrap();
    sim.step().unwrap();
    let n = allocations_in(|| {
        for _ in 0..1000 {
            sim.step().unwrap();
        }
    });
    assert_eq!(n, 0, "1000 analytic steps allocated {n} times");
}

#[test]
fn the_neural_pd_evaluation_does_not_allocate() {
    let prepared = paper();
    let mut control = prepared.controller().unwrap();
    let obs = Observation::of(
        prepared.robot(),
        0.0,
        prepared.x0(),
        Vector2::new(0.01, -0.02),
        prepared.target(),
    )
    .unwrap();
    control.sample(&obs).unwrap();
    let n = allocations_in(|| {
        for _ in 0..1000 {
            control.sample(&obs).unwrap();
            control.advance(1e-3);
        }
    });
    assert_eq!(
        n, 0,
        "1000 evaluations of eqs. (18) and (20) allocated {n} times"
    );
}

/// Around a physics step that does nothing (the modification list already allocated), sensing,
/// the control law and applying torques allocate nothing.
#[test]
fn the_engine_plugin_does_not_allocate() {
    let mut engine = paper().engine().unwrap();
    engine.step().unwrap();
    let (world, plugin) = engine.parts_mut();
    let mut no_physics = |plugin: &mut parallel_npd::engine::ControllerPlugin| {
        plugin.before_step(&mut world.bodies, 1e-3).unwrap();
        plugin.after_step(&mut world.bodies).unwrap();
    };
    no_physics(plugin);
    // The plugin's share of a step: sensors, controller, torques on and off.
    let n = allocations_in(|| {
        for _ in 0..1000 {
            no_physics(plugin);
        }
    });
    assert_eq!(n, 0, "1000 plugin calls allocated {n} times");
}

#[test]
fn rapier_allocates_in_its_step_and_the_plugin_only_through_rapier_change_tracking() {
    let mut engine = paper().engine().unwrap();
    for _ in 0..10 {
        engine.step().unwrap();
    }
    let (world, plugin) = engine.parts_mut();
    let (mut all, mut rapier) = (0, 0);
    for _ in 0..1000 {
        // The closed-loop step of `EngineSim::step`, with rapier's own step counted apart.
        all += allocations_in(|| {
            plugin.before_step(&mut world.bodies, 1e-3).unwrap();
            rapier += allocations_in(|| world.step());
            plugin.after_step(&mut world.bodies).unwrap();
        });
    }
    let ours = all - rapier;
    eprintln!("1000 engine steps: {ours} allocations in the plugin, {rapier} inside rapier's step");
    // The plugin's one allocation per step is rapier's: `RigidBodySet` hands its list of
    // modified bodies to the pipeline with `mem::take` at every step, so the first mutable
    // access to any body afterwards (here, taking the torque off) regrows it. Nothing of ours.
    assert!(
        ours <= 1000,
        "the plugin allocated {ours} times in 1000 steps"
    );
    // Recorded for the README's performance section: rapier 0.36 allocates in its step (its
    // solver and island buffers), which this crate does not control.
    assert!(
        rapier > 0,
        "rapier's step stopped allocating: update the README"
    );
}
